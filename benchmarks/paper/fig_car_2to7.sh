#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "seqcar" (Hester, Quinlan & Stone, ICRA 2012, section IV-B): the
# simulated car's velocity control from 2 to 7 m/s (20 Hz, 10 s episodes, reward -10 x |velocity
# error|) for Q-learning, Dyna, sequential VI, sequential UCT (model update + 0.05 s of UCT per
# step, the control period) and RTMBA at 20 Hz; the PID controller for reference. As in the paper
# the world does not wait: every agent runs under the real-time clock at 20 Hz (`rtmba run`'s
# default on the car; docs/architecture.md#real-time), so a sequential agent's late answers take
# effect late while the car keeps moving. The PID answers at once, so it runs in lockstep (the
# same returns, without 10 s of wall time per episode).
#
# Usage: fig_car_2to7.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N] [--seed S]
#          [--full]
# Small defaults: 3 trials of 10 episodes (100 s of driving each, real time: ~30 min of wall time
# with --jobs 1; the threaded agent needs 2 cores for its results to mean anything). The paper's
# figure (--full) shows 40 episodes; it does not state its trials: --full runs 10.
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing); the cost estimate is printed first.
# Writes OUT_DIR/car_2to7/<series>.t<k>.jsonl and OUT_DIR/car_2to7.png (+ .summary.md).
DEF_TRIALS=3
DEF_EPISODES=10
FULL_TRIALS=10
FULL_EPISODES=40
VALUE_OPTS=()
source "$(dirname "$0")/lib.sh"
parse_common "$@"
if [[ ${#EXTRA_ARGS[@]} -gt 0 ]]; then
  echo "error: unknown option '${EXTRA_ARGS[0]}'" >&2; usage >&2; exit 2
fi

begin_figure car_2to7
C=(--preset paper --env car2to7)
run_series pid "${EPISODES}" -- --agent pid --clock lockstep "${C[@]}"
run_series qlearner "${EPISODES}" -- --agent qlearner "${C[@]}"
run_series dyna "${EPISODES}" -- --agent dyna --k 1000 "${C[@]}"
run_series seq_vi "${EPISODES}" -- --agent modelbased --model forest --planner vi "${C[@]}"
run_series seq_uct_0.05s "${EPISODES}" -- --agent texplore --planner uct --actrate 20 "${C[@]}"
run_series rtmba_20hz "${EPISODES}" -- --agent texplore --actrate 20 "${C[@]}"
wait_all
end_figure

D="${FIG_DIR}"
"$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/car_2to7.png" --window 4 \
  --title "Simulated car, 2 -> 7 m/s: reward per episode (paper Fig. seqcar)" \
  --note "every agent in real time at 20 Hz: the world does not wait (held actions while late)" \
  --series "PID (hand-tuned, not in the paper's figure)=${D}/pid.t*.jsonl" \
  --series "Q-learning=${D}/qlearner.t*.jsonl" \
  --series "Dyna (k=1000)=${D}/dyna.t*.jsonl" \
  --series "Sequential VI (forest)=${D}/seq_vi.t*.jsonl" \
  --series "Sequential UCT, 0.05 s/step=${D}/seq_uct_0.05s.t*.jsonl" \
  --series "RTMBA 20 Hz=${D}/rtmba_20hz.t*.jsonl" \
  --compare "RTMBA 20 Hz|Sequential UCT, 0.05 s/step|1-${EPISODES}" \
  --compare "RTMBA 20 Hz|Sequential VI (forest)|1-${EPISODES}"
