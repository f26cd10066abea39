#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Mountain Car with a 2-step observation delay (--delay 2): delayed UCT with --history 2 against
# plain UCT, sequential with an iteration budget (reproducible bit for bit from the seed), then
# the summary with Welch's t-test (summary.py).
#
#   benchmarks/delayed/mcar_delay.sh [RTMBA_BIN] [OUT_DIR]    (defaults build/release/rtmba,
#                                                              benchmarks/delayed/results)
#   TRIALS=10 EPISODES=50 ROLLOUTS=20 MAX_DEPTH=50 SEED=1 environment variables override the
#   protocol; the two agents run side by side (one process each). FAULT=obs-delay runs the
#   readings' delay (--obs-delay 2: the car moves on undelayed, the agent sees it 2 steps late)
#   instead of Mountain Car's own --delay 2 variant, into OUT_DIR/runs_obs and
#   OUT_DIR/mcar_obs_delay.summary.md.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
BIN="${1:-build/release/rtmba}"
OUT="${2:-$HERE/results}"
TRIALS="${TRIALS:-10}"
EPISODES="${EPISODES:-50}"
ROLLOUTS="${ROLLOUTS:-20}"
MAX_DEPTH="${MAX_DEPTH:-50}"
SEED="${SEED:-1}"
FAULT="${FAULT:-delay}"
case "$FAULT" in
  delay) delay=(--delay 2); runs="$OUT/runs"; summary="$OUT/mcar_delay.summary.md" ;;
  obs-delay) delay=(--obs-delay 2); runs="$OUT/runs_obs"; summary="$OUT/mcar_obs_delay.summary.md" ;;
  *) echo "mcar_delay.sh: FAULT must be delay or obs-delay, got '$FAULT'" >&2; exit 2 ;;
esac
mkdir -p "$runs"
common=(run --agent texplore --env mcar "${delay[@]}" --rollouts "$ROLLOUTS" --max-depth "$MAX_DEPTH"
        --episodes "$EPISODES" --trials "$TRIALS" --seed "$SEED")
"$BIN" "${common[@]}" --planner uct --out "$runs/uct.jsonl" &
"$BIN" "${common[@]}" --planner delayed-uct --history 2 --out "$runs/delayed.jsonl" &
wait
/usr/bin/python3 "$HERE/summary.py" --runs "$runs" --out "$summary" --last "$EPISODES"
