#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "car-rewards" (Hester, Quinlan & Stone, ICRA 2012, section IV-B):
# the simulated car's velocity control between random start and target velocities in 0..11 m/s
# (20 Hz, 10 s episodes), RTMBA learning vs the hand-tuned PID controller. Both see the same
# sequence of start/target velocities (trial k of both uses seed S + k).
# The simulation runs faster than real time by default: RTMBA acts at --actrate 100 Hz (0.01 s of
# wall time per simulated 0.05 s step; its threads get 1/5 of the real-time budget). --actrate 20
# (and --full) runs in real time, as in the paper.
#
# Usage: fig_car_random.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--actrate HZ]
#          [--window W] [--jobs N] [--seed S] [--full]
# Small defaults: 1 trial of 100 episodes at 100 Hz (~4 min here), 10-episode window. The
# paper (--full): 1000+ episodes in real time at 20 Hz (its figure shows about 1500; 10 s each,
# > 4 hours per trial), 50-episode window; it does not state its trials: --full runs 5.
# Writes OUT_DIR/car_random/<series>.t<k>.jsonl and OUT_DIR/car_random.png (+ .summary.md).
DEF_TRIALS=1
DEF_EPISODES=100
FULL_TRIALS=5
FULL_EPISODES=1500
VALUE_OPTS=(--actrate --window)
source "$(dirname "$0")/lib.sh"
parse_common "$@"
ACTRATE=""
WINDOW=""
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --actrate) ACTRATE="$2"; shift ;;
    --window) WINDOW="$2"; shift ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
if [[ -z "${ACTRATE}" ]]; then if [[ ${FULL} -eq 1 ]]; then ACTRATE=20; else ACTRATE=100; fi; fi
if [[ -z "${WINDOW}" ]]; then if [[ ${FULL} -eq 1 ]]; then WINDOW=50; else WINDOW=10; fi; fi

begin_figure car_random
run_series pid "${EPISODES}" -- --agent pid --env carrandom
run_series rtmba "${EPISODES}" -- --agent texplore --actrate "${ACTRATE}" --env carrandom
wait_all
end_figure

D="${FIG_DIR}"
"$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/car_random.png" --window "${WINDOW}" \
  --title "Simulated car, random velocities 0..11 m/s: RTMBA vs PID (paper Fig. car-rewards)" \
  --note "RTMBA acts at ${ACTRATE} Hz of wall time per 20 Hz simulated step (real time = 20)" \
  --series "PID (hand-tuned baseline)=${D}/pid.t*.jsonl" \
  --series "RTMBA, ${ACTRATE} Hz wall clock=${D}/rtmba.t*.jsonl"
