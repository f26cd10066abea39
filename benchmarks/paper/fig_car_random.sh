#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "car-rewards" (Hester, Quinlan & Stone, ICRA 2012, section IV-B):
# the simulated car's velocity control between random start and target velocities in 0..11 m/s
# (20 Hz, 10 s episodes), RTMBA learning vs the hand-tuned PID controller. Both see the same
# sequence of start/target velocities (trial k of both uses seed S + k).
# The optimum (research/tools/car_optimum.cpp, rtmba-car-optimum beside RTMBA_BIN: dynamic programming over
# the task's own dynamics, research/docs/car_study.md) is solved for the same episodes, and every series is
# reported as a multiple of it.
# Default: real time (the real-time world at 20 Hz, --speedup 1), 5 trials of 200 episodes, with
# and without the brake's lag (--lag-modes nolag,lag), 50-episode window (2 x 5 x 200 x 10 s =
# 5.6 hours of driving for RTMBA; write the job list with --jobs-file and run it as a sweep).
# --speedup K runs the world K times faster than real time (RTMBA's threads get 1/K of the real-time budget). The PID
# answers at once, so it runs in lockstep (the same returns).
#
# Usage: fig_car_random.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--speedup K]
#          [--window W] [--lag-modes nolag,lag] [--rtmba-args "ARGS"] [--optimum-bin PATH]
#          [--jobs N] [--seed S] [--full]
# --rtmba-args adds options to RTMBA's runs (e.g. "--known-reward"); --full: the paper's length,
# 1500 episodes (its figure shows about 1500; it does not state its trials: 5).
# The summary per window of W episodes (episodes 1..W, W+1..2W, ...): each series' mean return,
# RTMBA and the PID as a multiple of the optimum and RTMBA as a multiple of the PID (trial k
# against trial k: the same episodes; below 1 RTMBA is ahead), and Welch's t-test of RTMBA against
# the PID over the trials' window means with the episode from which RTMBA is ahead with p < 0.05
# (the paper: significantly better after episode 750), and the same by the paired t-test (trial k
# against trial k: the same episodes); a test needs at least 2 trials per series.
# For the last window also each series' cost per kind of episode (speed up, slow down, hold:
# paperstats.py --ratio-by-direction, research/docs/car_study.md).
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing), --checkpoint-every N (RTMBA's trials
# in checkpointed segments of N episodes: a killed trial resumes, --resume with more --episodes
# extends); the cost estimate is printed first.
# Writes OUT_DIR/car_random/<series>.t<k>.jsonl (series pid, optimum, rtmba; with lag pid_lag,
# optimum_lag, rtmba_lag) and OUT_DIR/car_random.png (+ .summary.md, + .episodes.csv); with lag
# also OUT_DIR/car_random_lag.png (+ summary).
DEF_TRIALS=5
DEF_EPISODES=200
FULL_TRIALS=5
FULL_EPISODES=1500
VALUE_OPTS=(--speedup --window --lag-modes --rtmba-args --optimum-bin)
source "$(dirname "$0")/lib.sh"
parse_common "$@"
SPEEDUP=1
WINDOW=50
LAG_MODES="nolag,lag"
RTMBA_ARGS=""
OPT_BIN=""
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --speedup) SPEEDUP="$2"; shift ;;
    --window) WINDOW="$2"; shift ;;
    --lag-modes) LAG_MODES="$2"; shift ;;
    --rtmba-args) RTMBA_ARGS="$2"; shift ;;
    --optimum-bin) OPT_BIN="$2"; shift ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
[[ -n "${OPT_BIN}" ]] || OPT_BIN="$(dirname "${RTMBA_BIN}")/rtmba-car-optimum"
if [[ ${PLOT_ONLY} -eq 0 && ! -x "${OPT_BIN}" ]]; then
  echo "error: '${OPT_BIN}' not found (build it: cmake --build build/paper-rel --target" \
    "rtmba-car-optimum)" >&2
  exit 2
fi
read -r -a EXTRA_RTMBA <<<"${RTMBA_ARGS}"
IFS=, read -r -a MODES <<<"${LAG_MODES}"
for m in "${MODES[@]}"; do
  [[ "${m}" == nolag || "${m}" == lag ]] || {
    echo "error: --lag-modes takes nolag and/or lag, got '${m}'" >&2; exit 2; }
done

# Measured here (research/docs/car_study.md#the-optimum): the optimum takes ~0.13 s per episode without
# lag at its default cells (halving them changes a return by < 0.01 %); with lag these cells and
# a beam of 5,000 states ~0.6-0.8 s on an idle core (halving the cells changes the mean return by
# ~0.1 %, a beam of 20,000 by 0.004 % at four times the cost).
LAG_CELLS=(--velocity-cell 0.005 --brake-cell 0.01 --brake-velocity-cell 0.02 --max-states 5000)
begin_figure car_random
for m in "${MODES[@]}"; do
  if [[ "${m}" == lag ]]; then sfx=_lag; lag=(--lag); cells=("${LAG_CELLS[@]}"); ep_s=0.8
  else sfx=""; lag=(); cells=(); ep_s=0.2; fi
  run_series "pid${sfx}" "${EPISODES}" -- --agent pid --preset paper --clock lockstep --env carrandom \
    "${lag[@]+"${lag[@]}"}"
  run_series "optimum${sfx}" "${EPISODES}" --bin "${OPT_BIN}" --cores 1 --episode-seconds \
    "${ep_s}" -- --env carrandom "${lag[@]+"${lag[@]}"}" "${cells[@]+"${cells[@]}"}"
  run_series "rtmba${sfx}" "${EPISODES}" -- --agent texplore --preset paper --speedup "${SPEEDUP}" \
    --env carrandom "${lag[@]+"${lag[@]}"}" "${EXTRA_RTMBA[@]+"${EXTRA_RTMBA[@]}"}"
done
wait_all
end_figure

D="${FIG_DIR}"
for m in "${MODES[@]}"; do
  if [[ "${m}" == lag ]]; then sfx=_lag; what="with the brake's lag (--lag)"
  else sfx=""; what="no lag"; fi
  R="RTMBA, speedup ${SPEEDUP}"
  P="PID (hand-tuned baseline)"
  O="Optimum (dynamic programming)"
  LAST="$(( EPISODES > WINDOW ? EPISODES - WINDOW + 1 : 1 ))-${EPISODES}"
  "$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/car_random${sfx}.png" \
    --window "${WINDOW}" \
    --title "Simulated car, random velocities 0..11 m/s, ${what}: RTMBA vs PID and the optimum" \
    --note "RTMBA in the real-time world at 20 Hz, speedup ${SPEEDUP} (1 = real time) ${RTMBA_ARGS}" \
    --series "${O}=${D}/optimum${sfx}.t*.jsonl" \
    --series "${P}=${D}/pid${sfx}.t*.jsonl" \
    --series "${R}=${D}/rtmba${sfx}.t*.jsonl" \
    --compare-windows "${R}|${P}|${WINDOW}" \
    --paired-windows "${R}|${P}|${WINDOW}" \
    --ratio-windows "${R}|${O}|${WINDOW}" \
    --ratio-windows "${P}|${O}|${WINDOW}" \
    --ratio-windows "${R}|${P}|${WINDOW}" \
    --ratio-by-direction "${R}|${O}|${O}|${LAST}" \
    --ratio-by-direction "${P}|${O}|${O}|${LAST}" \
    --ratio-by-direction "${R}|${P}|${O}|${LAST}"
done
