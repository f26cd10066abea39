#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "multivsingle" (Hester, Quinlan & Stone, ICRA 2012, section IV-A):
# Mountain Car at 25 Hz, RTMBA with one planning thread vs two (plus its model thread), and the
# sequential UCT agent given unlimited time for its model update and then 0.04 s of UCT per step
# (the time RTMBA gets for both at 25 Hz). The paper ran this on a 4-core machine (RTMBA's three
# threads on their own cores); this machine has 2 shared cores, so 2 planning threads + the model
# thread + the main thread compete for them.
#
# Usage: fig_multicore.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N] [--seed S]
#          [--stochastic] [--full]
# Small defaults: 2 trials of 10 episodes (~5 min here). The paper (--full): 30 trials; its figure
# shows 30 episodes, so --full runs 30 episodes.
# Sweeps (lib.sh, README.md): --plot-only, --resume (run only the missing trials), --jobs-file FILE
# (write the job list and Slurm batch scripts, run nothing); the cost estimate is printed first.
# Writes OUT_DIR/multicore/<series>.t<k>.jsonl and OUT_DIR/multicore.png (+ .summary.md).
DEF_TRIALS=2
DEF_EPISODES=10
FULL_TRIALS=30
FULL_EPISODES=30
VALUE_OPTS=()
source "$(dirname "$0")/lib.sh"
parse_common "$@"
TASK=--deterministic
for a in "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"; do
  case "${a}" in
    --stochastic) TASK=--stochastic ;;
    *) echo "error: unknown option '${a}'" >&2; usage >&2; exit 2 ;;
  esac
done

begin_figure multicore
M=(--preset paper --env mcar "${TASK}")
run_series rtmba_25hz_1planner "${EPISODES}" -- --agent texplore --actrate 25 --planner-threads 1 "${M[@]}"
run_series rtmba_25hz_2planners "${EPISODES}" -- --agent texplore --actrate 25 --planner-threads 2 "${M[@]}"
run_series seq_uct_0.04s "${EPISODES}" -- --agent texplore --planner uct --actrate 25 "${M[@]}"
wait_all
end_figure

D="${FIG_DIR}"
"$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/multicore.png" --window 1 \
  --title "Mountain Car (${TASK#--}), 25 Hz: RTMBA on 1 vs 2 planning threads (paper Fig. multivsingle)" \
  --note "machine: $(nproc) cores, shared; RTMBA also runs a model-learning thread" \
  --series "RTMBA 25 Hz, 1 planning thread=${D}/rtmba_25hz_1planner.t*.jsonl" \
  --series "RTMBA 25 Hz, 2 planning threads=${D}/rtmba_25hz_2planners.t*.jsonl" \
  --series "Sequential UCT, unlimited model update + 0.04 s UCT=${D}/seq_uct_0.04s.t*.jsonl"
