#!/usr/bin/env bash
# The scaling table of bench_features (docs/models.md#many-features): one UCT rollout, one
# model update, act() of ThreadedRTMBA while its threads run, and the value table's bytes per
# cell, at 2, 4, 6, 10 and 14 features. Writes benchmarks/features/results/scaling.md (the
# command, the load average before and after, and the table).
#   benchmarks/features/scaling.sh [build dir, default build/release]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-build/release}"
out="$here/results/scaling.md"
json="$(mktemp)"
trap 'rm -f "$json"' EXIT
before="$(uptime)"
"$build/bench/bench_features" --benchmark_filter='calls:5000/|BM_PlanStep|BM_ModelUpdate' \
  --benchmark_format=json >"$json"
after="$(uptime)"
python3 - "$json" "$before" "$after" >"$out" <<'PY'
import json, re, sys
data = json.load(open(sys.argv[1]))
rows = {}
for b in data["benchmarks"]:
    m = re.match(r"BM_(\w+)/(?:features:)?(\d+)", b["name"])
    kind, f = m.group(1), int(m.group(2))
    rows.setdefault(f, {})[kind] = b
print("# bench_features: costs at 2 to 14 features\n")
print("Command: `benchmarks/features/scaling.sh` (bench_features, Release, "
      "`--benchmark_filter='calls:5000/|BM_PlanStep|BM_ModelUpdate'`), on "
      f"{data['context'].get('num_cpus')} cores shared with other builds.\n")
print(f"- load before: `{sys.argv[2].strip()}`")
print(f"- load after: `{sys.argv[3].strip()}`")
print(f"- commit: {data['context'].get('rtmba_commit', '?')}"
      f" (dirty: {data['context'].get('rtmba_dirty', '?')})\n")
print("The task is benchmarks/features/arm.hpp with F / 2 joints (2 features: one joint), "
      "F + 1 actions, the default grid (default_grid_bins), a forest learned from 2,000 random "
      "transitions. Rollout and update: wall time per call (CPU time in brackets). act(): "
      "next_action of ThreadedRTMBA, 5,000 calls at 1 kHz while its model and planning threads "
      "run. Bytes per cell: UCT's table_bytes less an empty table's, over table_cells, after "
      "2,000 rollouts.\n")
print("| features | bins | actions | one rollout (us) | one model update (us) | act() p50 (us) "
      "| act() p99 (us) | p99 / p99 at 2 | act() max (us) | cells after 2,000 rollouts "
      "| bytes per cell |")
print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
for f in sorted(rows):
    r = rows[f]
    p, u, a = r["PlanStep"], r["ModelUpdate"], r["ThreadedAct"]
    print(f"| {f} | {p['bins']:.0f} | {p['actions']:.0f} | {p['real_time']:.0f} "
          f"({p['cpu_time']:.0f}) | {u['real_time']:.0f} ({u['cpu_time']:.0f}) "
          f"| {a['p50_us']:.2f} | {a['p99_us']:.2f} | {a['p99_vs_2f']:.2f} | {a['max_us']:.0f} "
          f"| {p['table_cells']:.0f} | {p['bytes_per_cell']:.0f} |")
PY
cat "$out"
