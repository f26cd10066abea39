#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "mcar-ep" (Hester, Quinlan & Stone, ICRA 2012, section IV-A):
# average reward per episode on Mountain Car (100 x 100 discretization, every agent seeded with one
# experience of reaching the goal, the world waits for the agent) for Q-learning, Dyna (1000
# backups per step), sequential model-based with value iteration, sequential UCT (model update +
# 0.1 s of UCT per step) and RTMBA (threaded random forest + UCT) at 10, 25 and 100 Hz. All
# model-based agents use the random forest. Its data also feeds fig_mcar_time.sh (mcar-time).
#
# Usage: fig_mcar_episodes.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N]
#          [--mf-episodes N] [--jobs N] [--seed S] [--stochastic] [--full] [--no-plot]
#   --episodes     episodes of the model-based agents (default 10)
#   --mf-episodes  episodes of Q-learning and Dyna, which are cheap per episode (default 200)
#   --stochastic   the stochastic task (action noise, random starts) instead of the deterministic
#   --jobs N       run N trials at once (default 1; >1 takes CPU from the time-budgeted agents)
# Small defaults: 2 trials, 10 model-based episodes, 200 model-free episodes (~12 min here).
# The paper's settings (--full): 30 trials of 1000 episodes for every agent (its figure shows the
# first 50): days of wall time (the 10 Hz agents alone spend 0.1 s per step).
# The summary tests the paper's comparison (Welch's t-test over the trials' mean return of episodes
# 1-5): RTMBA at 10, 25 and 100 Hz against sequential VI and sequential UCT.
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing); the cost estimate is printed first.
# Writes OUT_DIR/mcar_episodes/<series>.t<k>.jsonl and OUT_DIR/mcar_episodes.png (+ .summary.md,
# + .episodes.csv).
DEF_TRIALS=2
DEF_EPISODES=10
FULL_TRIALS=30
FULL_EPISODES=1000
VALUE_OPTS=(--mf-episodes)
source "$(dirname "$0")/lib.sh"
parse_common "$@"
MF_EPISODES=""
TASK=--deterministic
PLOT=1
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --mf-episodes) MF_EPISODES="$2"; shift ;;
    --stochastic) TASK=--stochastic ;;
    --no-plot) PLOT=0 ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
if [[ -z "${MF_EPISODES}" ]]; then
  if [[ ${FULL} -eq 1 ]]; then MF_EPISODES=${FULL_EPISODES}; else MF_EPISODES=200; fi
fi

begin_figure mcar_episodes
M=(--preset paper --env mcar "${TASK}")
run_series qlearner "${MF_EPISODES}" -- --agent qlearner "${M[@]}"
run_series dyna "${MF_EPISODES}" -- --agent dyna --k 1000 "${M[@]}"
run_series seq_vi "${EPISODES}" -- --agent modelbased --model forest --planner vi "${M[@]}"
run_series seq_uct_0.1s "${EPISODES}" -- --agent texplore --planner uct --actrate 10 "${M[@]}"
run_series rtmba_10hz "${EPISODES}" -- --agent texplore --actrate 10 "${M[@]}"
run_series rtmba_25hz "${EPISODES}" -- --agent texplore --actrate 25 "${M[@]}"
run_series rtmba_100hz "${EPISODES}" -- --agent texplore --actrate 100 "${M[@]}"
wait_all
end_figure

if [[ ${PLOT} -eq 1 ]]; then
  D="${FIG_DIR}"
  mcar_series "${D}"
  "$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/mcar_episodes.png" --window 4 \
    --xmax 50 --zoom "${EPISODES},-300" \
    --title "Mountain Car (${TASK#--}): reward per episode (paper Fig. mcar-ep)" \
    "${MCAR_SERIES[@]}" "${MCAR_COMPARE[@]}"
fi
