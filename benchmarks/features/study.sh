#!/usr/bin/env bash
# The many-features study (docs/models.md#many-features): the threaded TEXPLORE agent at 20 Hz
# real time (TexploreOptions::many_features()) on the planar arm with 3, 5 and 7 joints (6, 10
# and 14 features), 30 episodes per seed, one run at a time, and the heuristic controller; writes
# <joints>_<seed>.tsv (and its stderr, the "approach" lines, in <joints>_<seed>.approach),
# heuristic_<joints>.tsv and summary.md in the output directory
# (benchmarks/features/summary.py, over every run in the directory).
#   benchmarks/features/study.sh [build dir, default build/release] [runs, "J:SEED ...",
#                                 default "3:1 3:2 3:3 5:1 5:2 5:3 7:1 7:2 7:3"]
#                                [output dir, default benchmarks/features/results/learning]
#                                [features_arm_study flags for the threaded runs...]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-build/release}"
runs="${2:-3:1 3:2 3:3 5:1 5:2 5:3 7:1 7:2 7:3}"
out="${3:-$here/results/learning}"
extra=("${@:4}")
mkdir -p "$out"
bin="$build/bench/features_arm_study"
for run in $runs; do
  j="${run%%:*}"
  s="${run##*:}"
  "$bin" --mode heuristic --joints "$j" --episodes 30 >"$out/heuristic_$j.tsv"
  { echo "# uptime before: $(uptime)"
    "$bin" --mode threaded --joints "$j" --seed "$s" --episodes 30 --hz 20 "${extra[@]}" \
      2>"$out/${j}_$s.approach"
    echo "# uptime after: $(uptime)"; } >"$out/${j}_$s.tsv"
done
python3 "$here/summary.py" "$out" >"$out/summary.md"
cat "$out/summary.md"
