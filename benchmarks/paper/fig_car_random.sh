#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "car-rewards" (Hester, Quinlan & Stone, ICRA 2012, section IV-B):
# the simulated car's velocity control between random start and target velocities in 0..11 m/s
# (20 Hz, 10 s episodes), RTMBA learning vs the hand-tuned PID controller. Both see the same
# sequence of start/target velocities (trial k of both uses seed S + k).
# The simulation runs faster than real time by default: the real-time world at --speedup 5 ticks
# every 0.01 s of wall time per simulated 0.05 s step (RTMBA's threads get 1/5 of the real-time
# budget). --speedup 1 (and --full) runs in real time, as in the paper. The PID answers at once,
# so it runs in lockstep (the same returns).
#
# Usage: fig_car_random.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--speedup K]
#          [--window W] [--jobs N] [--seed S] [--full]
# Small defaults: 1 trial of 100 episodes at speedup 5 (~4 min here), 10-episode window. The
# paper (--full): 1000+ episodes in real time at 20 Hz (its figure shows about 1500; 10 s each,
# > 4 hours per trial), 50-episode window; it does not state its trials: --full runs 5.
# The summary tests RTMBA against the PID per window of W episodes (Welch's t-test over the
# trials' mean return of episodes 1..W, W+1..2W, ...; the paper: significantly better after
# episode 750); a test needs at least 2 trials per series.
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing); the cost estimate is printed first.
# Writes OUT_DIR/car_random/<series>.t<k>.jsonl and OUT_DIR/car_random.png (+ .summary.md,
# + .episodes.csv).
DEF_TRIALS=1
DEF_EPISODES=100
FULL_TRIALS=5
FULL_EPISODES=1500
VALUE_OPTS=(--speedup --window)
source "$(dirname "$0")/lib.sh"
parse_common "$@"
SPEEDUP=""
WINDOW=""
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --speedup) SPEEDUP="$2"; shift ;;
    --window) WINDOW="$2"; shift ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
if [[ -z "${SPEEDUP}" ]]; then if [[ ${FULL} -eq 1 ]]; then SPEEDUP=1; else SPEEDUP=5; fi; fi
if [[ -z "${WINDOW}" ]]; then if [[ ${FULL} -eq 1 ]]; then WINDOW=50; else WINDOW=10; fi; fi

begin_figure car_random
run_series pid "${EPISODES}" -- --agent pid --clock lockstep --env carrandom
run_series rtmba "${EPISODES}" -- --agent texplore --speedup "${SPEEDUP}" --env carrandom
wait_all
end_figure

D="${FIG_DIR}"
"$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/car_random.png" --window "${WINDOW}" \
  --title "Simulated car, random velocities 0..11 m/s: RTMBA vs PID (paper Fig. car-rewards)" \
  --note "RTMBA in the real-time world at 20 Hz, speedup ${SPEEDUP} (1 = real time)" \
  --series "PID (hand-tuned baseline)=${D}/pid.t*.jsonl" \
  --series "RTMBA, speedup ${SPEEDUP}=${D}/rtmba.t*.jsonl" \
  --compare-windows "RTMBA, speedup ${SPEEDUP}|PID (hand-tuned baseline)|${WINDOW}"
