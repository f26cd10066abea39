#!/usr/bin/env bash
# Planning memory on the 14-feature arm (7 joints) at 20 Hz real time, 100 episodes with the
# threaded agent (TexploreOptions::many_features()): once with no cap, once with the value table
# capped at MAX_CELLS cells (UCTConfig::max_cells, `--max-cells`). Writes
# benchmarks/features/results/rss/{uncapped,capped}.tsv and rss.md (RSS every 10 episodes, peak).
#   benchmarks/features/rss.sh [build dir, default build/release] [MAX_CELLS, default 20000]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-build/release}"
cap="${2:-20000}"
out="$here/results/rss"
mkdir -p "$out"
bin="$build/bench/features_arm_study"
for run in uncapped capped; do
  extra=()
  if [ "$run" = capped ]; then extra=(--max-cells "$cap"); fi
  { echo "# uptime before: $(uptime)"
    "$bin" --mode threaded --joints 7 --seed 1 --episodes 100 --hz 20 "${extra[@]}"
    echo "# uptime after: $(uptime)"; } >"$out/$run.tsv"
done
python3 - "$out" "$cap" >"$out/rss.md" <<'PY'
import os, sys
d, cap = sys.argv[1], sys.argv[2]
print("# Planning memory at 14 features, 100 episodes at 20 Hz real time\n")
print("Command: `benchmarks/features/rss.sh build/release " + cap + "` (features_arm_study "
      "--mode threaded --joints 7 --seed 1 --episodes 100 --hz 20, and the same with "
      "--max-cells " + cap + "). RSS: VmRSS after the episode; peak: VmHWM at the end.\n")
for run in ("uncapped", "capped"):
    rows, notes = [], []
    for line in open(os.path.join(d, run + ".tsv")):
        if line.startswith("#"):
            notes.append(line[1:].strip())
        else:
            p = line.split("\t")
            rows.append((int(p[3]), int(p[4]), p[5] == "1", float(p[6]), float(p[7])))
    print(f"## {run}\n")
    for n in notes:
        print(f"- {n}")
    print("\n| after episode | cells held | RSS (MB) | goals in the 10 | mean steps in the 10 |")
    print("|---:|---:|---:|---:|---:|")
    for k in range(9, len(rows), 10):
        ten = rows[k - 9:k + 1]
        print(f"| {k + 1} | {rows[k][3]:.0f} | {rows[k][4]:.1f} | {sum(r[2] for r in ten)} "
              f"| {sum(r[1] for r in ten) / len(ten):.1f} |")
    print()
PY
cat "$out/rss.md"
