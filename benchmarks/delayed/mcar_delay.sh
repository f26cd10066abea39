#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Mountain Car with a 2-step observation delay (--delay 2): delayed UCT with --history 2 against
# plain UCT, sequential with an iteration budget (reproducible bit for bit from the seed), then
# the summary with Welch's t-test (summary.py).
#
#   benchmarks/delayed/mcar_delay.sh [RTMBA_BIN] [OUT_DIR]    (defaults build/release/rtmba,
#                                                              benchmarks/delayed/results)
#   TRIALS=10 EPISODES=50 ROLLOUTS=20 MAX_DEPTH=50 SEED=1 environment variables override the
#   protocol; the two agents run side by side (one process each).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
BIN="${1:-build/release/rtmba}"
OUT="${2:-$HERE/results}"
TRIALS="${TRIALS:-10}"
EPISODES="${EPISODES:-50}"
ROLLOUTS="${ROLLOUTS:-20}"
MAX_DEPTH="${MAX_DEPTH:-50}"
SEED="${SEED:-1}"
mkdir -p "$OUT/runs"
common=(run --agent texplore --env mcar --delay 2 --rollouts "$ROLLOUTS" --max-depth "$MAX_DEPTH"
        --episodes "$EPISODES" --trials "$TRIALS" --seed "$SEED")
"$BIN" "${common[@]}" --planner uct --out "$OUT/runs/uct.jsonl" &
"$BIN" "${common[@]}" --planner delayed-uct --history 2 --out "$OUT/runs/delayed.jsonl" &
wait
/usr/bin/python3 "$HERE/summary.py" --runs "$OUT/runs" --out "$OUT/mcar_delay.summary.md" --last "$EPISODES"
