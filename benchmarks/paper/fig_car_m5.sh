#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The random-velocities car (Hester, Quinlan & Stone, ICRA 2012, section IV-B) at real time with
# RTMBA's model of M5 model trees (--model m5tree, docs/reference.md#m5-model-trees) and the
# learned reward (no --known-reward), beside the PID and the optimum: 5 trials of 200 episodes,
# no lag, 50-episode windows; its figure is the cost over episodes 151-200 as a multiple of the
# optimum's (the summary's ratio table). 5 x 200 episodes of 10 s: 2.8 hours of driving, one
# real-time run at a time (--jobs 1; two share the 2 cores of the build machine).
#
# Usage: fig_car_m5.sh [RTMBA_BIN] [OUT_DIR] [fig_car_random.sh options, e.g. --trials 1]
# Default OUT_DIR: benchmarks/paper/results/car_m5. Writes OUT_DIR/car_random/*.jsonl and
# OUT_DIR/car_random.png (+ .summary.md) as fig_car_random.sh does.
set -euo pipefail
DIR="$(cd "$(dirname "$0")" && pwd)"
BIN="${1:-build/release/rtmba}"
OUT="${2:-${DIR}/results/car_m5}"
shift $(( $# >= 2 ? 2 : $# ))
exec "${DIR}/fig_car_random.sh" "${BIN}" "${OUT}" --lag-modes nolag --trials 5 --episodes 200 \
  --jobs 1 --rtmba-args "--model m5tree --ucb-constant 10" "$@"
