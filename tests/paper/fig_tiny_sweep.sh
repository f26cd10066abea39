#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# A tiny figure for the sweep test (tests/paper/sweep_test.sh): Q-learning and Dyna (100 backups
# per step) on deterministic Mountain Car with a coarse 5 x 5 grid (so some episodes reach the
# goal and the returns vary between trials), built on benchmarks/paper/lib.sh like the paper's
# fig_*.sh scripts, with their options. Writes OUT_DIR/tiny/<series>.t<k>.jsonl and
# OUT_DIR/tiny.summary.md + tiny.episodes.csv (paperstats.py: no plot, no matplotlib).
#
# Usage: fig_tiny_sweep.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N]
#          [--seed S] [--resume] [--jobs-file FILE]
DEF_TRIALS=3
DEF_EPISODES=3
FULL_TRIALS=3
FULL_EPISODES=3
VALUE_OPTS=()
source "$(dirname "$0")/../../benchmarks/paper/lib.sh"
parse_common "$@"
if [[ ${#EXTRA_ARGS[@]} -gt 0 ]]; then
  echo "error: unknown option '${EXTRA_ARGS[0]}'" >&2; usage >&2; exit 2
fi

begin_figure tiny
M=(--env mcar --deterministic --nstates 5)
run_series qlearner "${EPISODES}" -- --agent qlearner "${M[@]}"
run_series dyna "${EPISODES}" -- --agent dyna --k 100 "${M[@]}"
wait_all
end_figure

D="${FIG_DIR}"
"$(pick_python scipy)" "${PAPER_DIR}/paperstats.py" --summary "${OUT_DIR}/tiny.summary.md" \
  --window 1 --title "Tiny sweep: Mountain Car (deterministic, 5 x 5 grid)" \
  --series "Q-learning=${D}/qlearner.t*.jsonl" \
  --series "Dyna (k=100)=${D}/dyna.t*.jsonl" \
  --compare "Dyna (k=100)|Q-learning|1-${EPISODES}"
