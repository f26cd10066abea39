#!/usr/bin/env bash
# Lockstep at 1,000 rollouts per step, 7 joints (14 features), 30 episodes, seeds 1-5: the
# many-features preset with --root-min-rollouts 0 (the cell's values, the preset's) and 10.
#   benchmarks/features/results/root_values/run.sh [build dir, default build/release]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${1:-build/release}/bench/features_arm_study"
for n in 0 10; do
  for s in 1 2 3 4 5; do
    "$bin" --mode lockstep --joints 7 --seed "$s" --episodes 30 --rollouts 1000 \
      --root-min-rollouts "$n" >"$here/ls7_r1000_root${n}_s$s.tsv" &
    if (( s % 2 == 0 )); then wait; fi
  done
  wait
done
for n in 0 10; do
  for s in 1 2 3 4 5; do
    awk -v n="$n" -v s="$s" '!/^#/ {st[$4 + 1] = $5; g[$4 + 1] = $6}
      END {m = 0; k = 0; for (i = 21; i <= 30; i++) {m += st[i]; k += g[i]}
           printf "root-min-rollouts %s, seed %s: mean steps of episodes 21-30 %.1f, goal %d of 10\n",
             n, s, m / 10, k}' "$here/ls7_r1000_root${n}_s$s.tsv"
  done
done
