#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reruns in simulation the paper's physical-car experiment (Hester, Quinlan & Stone, ICRA 2012,
# section IV-B): RTMBA learning to drive the car from 2 to 5 m/s with the brake actuator's lag,
# at 20 Hz in real time (the world does not wait), for 20 episodes of 10 s; the paper reports that
# it tracks the target velocity after 18 episodes (about 3 minutes of driving). The PID baseline
# on the same task for reference (it answers at once, so it runs in lockstep: the same returns).
# The summary (car_tracking.py) gives, per trial, the first episode whose last 5 s stay within
# 0.5 m/s of the target.
#
# Usage: fig_car_2to5_lag.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N]
#          [--seed S] [--full]
# Defaults: 3 trials of 20 episodes (200 s of driving each, real time: ~10 min of wall time with
# --jobs 1). --full: 10 trials.
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing); the cost estimate is printed first.
# Writes OUT_DIR/car_2to5_lag/<series>.t<k>.jsonl (+ .trace.jsonl) and OUT_DIR/car_2to5_lag.png
# (+ .summary.md, + .tracking.md).
DEF_TRIALS=3
DEF_EPISODES=20
FULL_TRIALS=10
FULL_EPISODES=20
VALUE_OPTS=()
source "$(dirname "$0")/lib.sh"
parse_common "$@"
if [[ ${#EXTRA_ARGS[@]} -gt 0 ]]; then
  echo "error: unknown option '${EXTRA_ARGS[0]}'" >&2; usage >&2; exit 2
fi

TRACE_STEPS=1
begin_figure car_2to5_lag
C=(--preset paper --env car2to7 --start-velocity 2 --target-velocity 5 --lag)
run_series pid "${EPISODES}" -- --agent pid --clock lockstep "${C[@]}"
run_series rtmba_20hz "${EPISODES}" -- --agent texplore "${C[@]}"
wait_all
end_figure

D="${FIG_DIR}"
PY="$(pick_python)"
"${PY}" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/car_2to5_lag.png" --window 1 \
  --title "Simulated car, 2 -> 5 m/s with brake lag (the paper's physical-car run)" \
  --note "real time at 20 Hz; 10-s episodes" \
  --series "PID (hand-tuned baseline)=${D}/pid.t*.jsonl" \
  --series "RTMBA 20 Hz=${D}/rtmba_20hz.t*.jsonl"
# The per-step traces are not committed (benchmarks/paper/README.md): with --plot-only on the
# committed results the tracking table stays as it is.
if compgen -G "${D}/pid.t*.trace.jsonl" >/dev/null; then
  "${PY}" "${PAPER_DIR}/car_tracking.py" --out "${OUT_DIR}/car_2to5_lag.tracking.md" \
    --tolerance 0.5 --last-seconds 5 \
    --series "PID=${D}/pid.t*.trace.jsonl" \
    --series "RTMBA 20 Hz=${D}/rtmba_20hz.t*.trace.jsonl"
else
  echo "== car_2to5_lag: no traces in ${D}; ${OUT_DIR}/car_2to5_lag.tracking.md not rewritten" \
    "(rerun the figure to regenerate it)"
fi
