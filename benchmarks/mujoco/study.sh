#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The MuJoCo learning study (docs/mujoco.md#learning): on the pendulum and the cart-pole swing-up,
# N trials per family of RTMBA (TEXPLORE run threaded, real-time clock at the task's 50 Hz),
# sequential UCT under the same real-time clock (it plans 1/50 s per step after updating its
# model, so it misses ticks), Q-learning and the control baseline (--agent mjcontrol). Q-learning
# and the baseline do not plan: they run under --clock lockstep, the same episodes faster. Then the
# summary (summary.py: episodes and seconds of interaction to "swings up and holds") and one
# figure per task (benchmarks/paper/plot.py, learning curves with 95 % CIs).
#
# Usage: study.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--uct-episodes N]
#          [--tasks A,B] [--faults] [--noise F] [--jobs N] [--seed S] [--resume] [--plot-only]
#          [--jobs-file F]
#   RTMBA_BIN      default build/release/rtmba; OUT_DIR default benchmarks/mujoco/results
#   --trials       trials per (task, family), default 5 (seeds SEED .. SEED+N-1)
#   --episodes     episodes per trial, default 10 (10 s each: 100 s of interaction)
#   --uct-episodes episodes of sequential UCT per trial, default 6 (it learns little in them
#                  and costs real time like RTMBA)
#   --tasks        of pendulum, cartpole-swingup, cartpole (the balance task; 20-s episodes),
#                  acrobot (20-s episodes), reacher (5-s episodes);
#                  default pendulum,cartpole-swingup
#   --faults       the faults study instead: the pendulum with --sensor-noise F --obs-delay 2
#                  --drop-rate 0.05 (docs/faults.md), RTMBA with and without --history 2
#                  --history-key none --planner delayed-parallel-uct, and the baseline under
#                  the same faults, and both clean beside them (the criterion and the clean
#                  episodes); runs in OUT_DIR/faults_runs/, summary OUT_DIR/faults.md; with a
#                  --noise other than 0.01, OUT_DIR/faults_noise<F>_runs/ and faults_noise<F>.md
#   --noise        the faults study's sensor noise, a fraction of each feature's range in
#                  [0, 1], default 0.01 (0.001: about a 12-bit angle encoder's, docs/faults.md)
#   --jobs         runs at once, default 1: a real-time RTMBA run keeps about 1.5 cores busy,
#                  and two at once on a 2-core machine would miss ticks because of each other
# Writes OUT_DIR/runs/<task>/<family>.t<k>.jsonl, OUT_DIR/summary.md and summary.csv,
# OUT_DIR/figures/<task>.png (with plot.py's <task>.summary.md and .episodes.csv), and
# OUT_DIR/provenance.txt (the command, the commit, the load average before and after).
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "${HERE}/../.." && pwd)"
DEF_TRIALS=5; DEF_EPISODES=10; FULL_TRIALS=5; FULL_EPISODES=10
VALUE_OPTS=(--tasks --uct-episodes --noise)
positional=()
rest=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --trials|--episodes|--jobs|--seed|--jobs-file|--tasks|--uct-episodes|--noise)
      rest+=("$1" "${2-}"); shift; [[ $# -eq 0 ]] || shift ;;
    --*) rest+=("$1"); shift ;;
    *) positional+=("$1"); shift ;;
  esac
done
[[ ${#positional[@]} -ge 1 ]] || positional+=("${ROOT}/build/release/rtmba")
[[ ${#positional[@]} -ge 2 ]] || positional+=("${HERE}/results")
source "${ROOT}/benchmarks/paper/lib.sh"
parse_common "${positional[@]}" "${rest[@]+"${rest[@]}"}"

TASKS="pendulum,cartpole-swingup"
UCT_EPISODES=6
FAULTS=0
NOISE=0.01
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --tasks) TASKS="$2"; shift ;;
    --uct-episodes) UCT_EPISODES="$2"; shift ;;
    --faults) FAULTS=1 ;;
    --noise) NOISE="$2"; shift ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
[[ "${UCT_EPISODES}" =~ ^[1-9][0-9]{0,5}$ ]] ||
  { echo "error: --uct-episodes needs an episode count in [1, 999999], got '${UCT_EPISODES}'" >&2; exit 2; }
[[ "${NOISE}" =~ ^(0(\.[0-9]{1,6})?|1(\.0{1,6})?)$ ]] ||
  { echo "error: --noise needs a fraction of the range in [0, 1] (at most 6 decimals), got '${NOISE}'" >&2; exit 2; }
# The default noise keeps the first study's file names; another gets its own.
FAULT_TAG=""
[[ "${NOISE}" == 0.01 ]] || FAULT_TAG="_noise${NOISE}"
IFS=, read -r -a TASK_LIST <<<"${TASKS}"
for t in "${TASK_LIST[@]}"; do
  [[ " pendulum cartpole-swingup cartpole acrobot reacher " == *" ${t} "* ]] ||
    { echo "error: --tasks: unknown task '${t}' (expected pendulum, cartpole-swingup, cartpole, acrobot, reacher)" >&2; exit 2; }
done

RT=(--clock realtime)
LS=(--clock lockstep)
FAULT_ARGS=(--sensor-noise "${NOISE}" --obs-delay 2 --drop-rate 0.05)
load_avg() { cut -d' ' -f1-3 /proc/loadavg; }
# task_seconds TASK: the task's episode in seconds (tasks.py: its description's max_steps /
# control_hz).
task_seconds() { python3 "${HERE}/tasks.py" "$1"; }
LOAD_BEFORE="$(load_avg)"

if [[ ${FAULTS} -eq 1 ]]; then
  TASK_LIST=(pendulum)
  begin_figure "faults${FAULT_TAG}_runs"
  # The real-time series first, one at a time (the clean RTMBA beside the faulty ones, under
  # the same load and commit); the baselines under lockstep last.
  run_series pendulum/rtmba_clean "${EPISODES}" --episode-seconds 10 -- \
    --agent texplore --env mujoco-pendulum "${RT[@]}"
  run_series pendulum/rtmba "${EPISODES}" --episode-seconds 10 -- \
    --agent texplore --env mujoco-pendulum "${RT[@]}" "${FAULT_ARGS[@]}"
  run_series pendulum/rtmba_history "${EPISODES}" --episode-seconds 10 -- \
    --agent texplore --planner delayed-parallel-uct --history 2 --history-key none \
    --env mujoco-pendulum "${RT[@]}" "${FAULT_ARGS[@]}"
  run_series pendulum/mjcontrol "${EPISODES}" --episode-seconds 0.01 -- \
    --agent mjcontrol --env mujoco-pendulum "${LS[@]}" "${FAULT_ARGS[@]}"
  run_series pendulum/mjcontrol_clean "${EPISODES}" --episode-seconds 0.01 -- \
    --agent mjcontrol --env mujoco-pendulum "${LS[@]}"
else
  begin_figure runs
  for t in "${TASK_LIST[@]}"; do
    secs="$(task_seconds "${t}")"
    run_series "${t}/rtmba" "${EPISODES}" --episode-seconds "${secs}" -- \
      --agent texplore --env "mujoco-${t}" "${RT[@]}"
  done
  for t in "${TASK_LIST[@]}"; do
    secs="$(task_seconds "${t}")"
    run_series "${t}/uct" "${UCT_EPISODES}" --episode-seconds "${secs}" -- \
      --agent texplore --planner uct --actrate 50 --env "mujoco-${t}" "${RT[@]}"
    run_series "${t}/qlearner" "${EPISODES}" --episode-seconds 0.01 -- \
      --agent qlearner --env "mujoco-${t}" "${LS[@]}"
    run_series "${t}/mjcontrol" "${EPISODES}" --episode-seconds 0.01 -- \
      --agent mjcontrol --env "mujoco-${t}" "${LS[@]}"
  done
fi
wait_all
end_figure
git_provenance
RUNS_DIR="${OUT_DIR}/${FIGURE}"
PROV="${OUT_DIR}/provenance$([[ ${FAULTS} -eq 0 ]] || echo "_faults${FAULT_TAG}").txt"
if [[ ${PLOT_ONLY} -eq 0 ]]; then
  {
    echo "command: benchmarks/mujoco/study.sh ${SCRIPT_ARGS[*]-}"
    echo "commit: ${GIT_COMMIT} (dirty: ${GIT_DIRTY})"
    echo "date: $(date -u '+%Y-%m-%d %H:%M UTC')"
    echo "host: $(nproc) cores; load average (1, 5, 15 min) before: ${LOAD_BEFORE}; after: $(load_avg)"
    echo "trials: ${TRIALS}; episodes: ${EPISODES}$([[ ${FAULTS} -eq 1 ]] || echo " (sequential UCT: ${UCT_EPISODES})"); seed: ${SEED}; jobs: ${JOBS}"
  } >"${PROV}"
fi

PY="$(pick_python)"
if [[ ${FAULTS} -eq 1 ]]; then
  "${PY}" "${HERE}/summary.py" faults --runs "${RUNS_DIR}" --clean "${OUT_DIR}/runs" \
    --out "${OUT_DIR}/faults${FAULT_TAG}.md" --figures "${OUT_DIR}/figures" --provenance "${PROV}" \
    --noise "${NOISE}" --figure-name "pendulum_faults${FAULT_TAG}"
else
  "${PY}" "${HERE}/summary.py" table --runs "${RUNS_DIR}" --tasks "$(IFS=,; echo "${TASK_LIST[*]}")" \
    --out "${OUT_DIR}/summary.md" --figures "${OUT_DIR}/figures" --provenance "${PROV}"
fi
