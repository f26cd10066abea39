# SPDX-License-Identifier: MIT
# Shared helpers of the paper-figure scripts (sourced, not run).
#
# Every fig_*.sh script takes:
#   fig_X.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N] [--seed S] [--full]
#            [--plot-only] [--resume] [--jobs-file FILE] [--checkpoint-every N] ...
# (--plot-only: no runs, only replot OUT_DIR/<figure>/; --full: the paper's trials and episodes)
# RTMBA_BIN defaults to build/paper-rel/rtmba (relative to the repository root), OUT_DIR to
# benchmarks/paper/results. Each (series, trial) pair is one line of the figure's job list
# OUT_DIR/<figure>/jobs.txt: a `sweep.py trial ... -- rtmba run --trials 1 --seed S+trial ...`
# command writing OUT_DIR/<figure>/<series>.t<trial>.jsonl (atomically; a complete file is
# skipped). The script prints the list's cost estimate (CPU-hours, wall time), then runs the list
# with GNU parallel, --jobs N at once (default 1: the threaded and time-budgeted agents need the
# cores to themselves for their results to mean anything; a threaded agent needs 2), and plots.
# --jobs-file FILE: write the job list to FILE (and a Slurm batch script per core count beside
# it, sweep.py slurm) and stop: run it with parallel or sbatch, then replot with --plot-only.
# --resume: keep the figure's earlier runs (default: removed) and run only the missing trials.
# --checkpoint-every N: run each trial of a learning agent (every `rtmba run` series but the PID)
# in segments of N episodes, checkpointed after each (sweep.py trial --checkpoint-every): a trial
# killed or stopped resumes from its last whole segment, and with --resume and a larger
# --episodes a complete trial is extended from its kept checkpoint (NAME.t<k>.ckpt).

set -euo pipefail

PAPER_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO_ROOT="$(cd "${PAPER_DIR}/../.." && pwd)"

# usage: prints the calling script's header comment (after the SPDX line).
# mcar_series DIR: sets MCAR_SERIES to plot.py's --series arguments for the Mountain Car series
# that fig_mcar_episodes.sh writes into DIR (the episode and the wall-time figures plot the same),
# and MCAR_COMPARE to its --compare arguments for the paper's tests.
mcar_series() {
  local d="$1"
  MCAR_SERIES=(
    --series "Q-learning=${d}/qlearner.t*.jsonl"
    --series "Dyna (k=1000)=${d}/dyna.t*.jsonl"
    --series "Sequential VI (forest)=${d}/seq_vi.t*.jsonl"
    --series "Sequential UCT, 0.1 s/step=${d}/seq_uct_0.1s.t*.jsonl"
    --series "RTMBA 10 Hz=${d}/rtmba_10hz.t*.jsonl"
    --series "RTMBA 25 Hz=${d}/rtmba_25hz.t*.jsonl"
    --series "RTMBA 100 Hz=${d}/rtmba_100hz.t*.jsonl")
  # The paper's comparison (section IV-A): RTMBA at each rate against the sequential methods
  # over episodes 1-5.
  MCAR_COMPARE=()
  local r s
  for r in 10 25 100; do
    for s in "Sequential VI (forest)" "Sequential UCT, 0.1 s/step"; do
      MCAR_COMPARE+=(--compare "RTMBA ${r} Hz|${s}|1-5")
    done
  done
}

usage() {
  awk 'NR > 2 && /^#/ { sub(/^# ?/, ""); print; next } NR > 2 { exit }' "$0"
}

# pick_python [MODULE...]: prints a python3 that imports every MODULE (default: matplotlib and
# scipy, what plot.py needs; paperstats.py alone needs only scipy). Debian's /usr/bin/python3 has
# them (python3-matplotlib, python3-scipy); the pyenv `python3` on PATH may not.
pick_python() {
  local py mods=("$@")
  [[ ${#mods[@]} -gt 0 ]] || mods=(matplotlib scipy)
  local imports
  imports="$(printf 'import %s; ' "${mods[@]}")"
  for py in /usr/bin/python3 python3; do
    if command -v "${py}" >/dev/null 2>&1 && "${py}" -c "${imports}" >/dev/null 2>&1; then
      echo "${py}"
      return 0
    fi
  done
  echo "error: no python3 with ${mods[*]} found (tried /usr/bin/python3 and python3;" \
    "Debian: apt-get install ${mods[*]/#/python3-})" >&2
  return 1
}

# git_provenance: sets GIT_COMMIT (`git rev-parse HEAD` of the repository, "unknown" outside a
# checkout) and GIT_DIRTY ("false" iff `git status --porcelain` prints nothing, else "true").
# The results directory benchmarks/paper/results/ does not count: regenerating results there
# does not make the code that produces them dirty.
git_provenance() {
  GIT_COMMIT="unknown"
  GIT_DIRTY="true"
  local commit status
  if commit="$(git -C "${REPO_ROOT}" rev-parse HEAD 2>/dev/null)" &&
    status="$(git -C "${REPO_ROOT}" status --porcelain -- . ':(exclude)benchmarks/paper/results' \
      2>/dev/null)"; then
    GIT_COMMIT="${commit}"
    if [[ -z "${status}" ]]; then GIT_DIRTY="false"; fi
  fi
}

# write_provenance FILE: records in FILE (one JSON object) the repository's commit and dirty flag
# (git_provenance), the date, the rtmba binary and the script with its arguments that produced
# the results beside it. plot.py and latency_table.py put it into the summaries.
write_provenance() {
  git_provenance
  python3 - "$1" "${GIT_COMMIT}" "${GIT_DIRTY}" "${RTMBA_BIN-}" "${REPO_ROOT}" "$0" \
    "${SCRIPT_ARGS[@]+"${SCRIPT_ARGS[@]}"}" <<'PY'
import datetime, json, os, sys
out, commit, dirty, binary, root, script, *args = sys.argv[1:]
rel = lambda p: os.path.relpath(p, root) if p.startswith(root + os.sep) else p
with open(out, "w", encoding="utf-8") as f:
    json.dump({"commit": commit, "dirty": dirty == "true",
               "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
               "rtmba_bin": rel(binary), "script": rel(os.path.abspath(script)), "args": args}, f)
    f.write("\n")
PY
}

# parse_common "$@": sets RTMBA_BIN, OUT_DIR, TRIALS, EPISODES, JOBS, SEED, FULL, PLOT_ONLY, RESUME,
# JOBS_FILE, CHECKPOINT_EVERY (0: none) and leaves the
# options it does not know in EXTRA_ARGS (for the script's own options; those named in the
# caller's VALUE_OPTS array take a value, kept with them). The caller sets DEF_TRIALS,
# DEF_EPISODES, FULL_TRIALS, FULL_EPISODES and VALUE_OPTS beforehand.
parse_common() {
  SCRIPT_ARGS=("$@")
  RTMBA_BIN="${REPO_ROOT}/build/paper-rel/rtmba"
  OUT_DIR="${PAPER_DIR}/results"
  TRIALS=""
  EPISODES=""
  JOBS=1
  SEED=1
  FULL=0
  PLOT_ONLY=0
  RESUME=0
  JOBS_FILE=""
  CHECKPOINT_EVERY=0
  EXTRA_ARGS=()
  local positional=0
  while [[ $# -gt 0 ]]; do
    case "$1" in
      --trials) TRIALS="$2"; shift 2 ;;
      --episodes) EPISODES="$2"; shift 2 ;;
      --jobs) JOBS="$2"; shift 2 ;;
      --seed) SEED="$2"; shift 2 ;;
      --full) FULL=1; shift ;;
      --plot-only) PLOT_ONLY=1; shift ;;
      --resume) RESUME=1; shift ;;
      --jobs-file)
        [[ $# -ge 2 ]] || { echo "error: $1 needs a value" >&2; exit 2; }
        JOBS_FILE="$2"; shift 2 ;;
      --checkpoint-every)
        [[ $# -ge 2 && "$2" =~ ^[1-9][0-9]{0,6}$ && "$2" -le 1000000 ]] || {
          echo "error: --checkpoint-every needs an episode count in [1, 1000000], got '${2-}'" >&2
          exit 2; }
        CHECKPOINT_EVERY="$2"; shift 2 ;;
      -h|--help) usage; exit 0 ;;
      --*)
        if [[ " ${VALUE_OPTS[*]-} " == *" $1 "* ]]; then
          [[ $# -ge 2 ]] || { echo "error: $1 needs a value" >&2; exit 2; }
          EXTRA_ARGS+=("$1" "$2"); shift 2
        else
          EXTRA_ARGS+=("$1"); shift
        fi ;;
      *)
        if [[ ${positional} -eq 0 ]]; then RTMBA_BIN="$1"
        elif [[ ${positional} -eq 1 ]]; then OUT_DIR="$1"
        else echo "error: unexpected argument '$1'" >&2; usage >&2; exit 2
        fi
        positional=$((positional + 1)); shift ;;
    esac
  done
  if [[ -z "${TRIALS}" ]]; then
    if [[ ${FULL} -eq 1 ]]; then TRIALS="${FULL_TRIALS}"; else TRIALS="${DEF_TRIALS}"; fi
  fi
  if [[ -z "${EPISODES}" ]]; then
    if [[ ${FULL} -eq 1 ]]; then EPISODES="${FULL_EPISODES}"; else EPISODES="${DEF_EPISODES}"; fi
  fi
  if [[ ! -x "${RTMBA_BIN}" ]]; then
    echo "error: rtmba binary '${RTMBA_BIN}' not found or not executable (build it: cmake --build" \
      "build/paper-rel --target rtmba_cli)" >&2
    exit 2
  fi
  RTMBA_BIN="$(cd "$(dirname "${RTMBA_BIN}")" && pwd)/$(basename "${RTMBA_BIN}")"
  mkdir -p "${OUT_DIR}"
  OUT_DIR="$(cd "${OUT_DIR}" && pwd)"
  if [[ -n "${JOBS_FILE}" ]]; then
    mkdir -p "$(dirname "${JOBS_FILE}")"
    JOBS_FILE="$(cd "$(dirname "${JOBS_FILE}")" && pwd)/$(basename "${JOBS_FILE}")"
  fi
}

# cores_of RTMBA-RUN-ARGS...: prints the cores a run needs: 1 for a sequential agent, 1 + its
# planning threads for a threaded one (texplore's default parallel-uct planner, or --threaded):
# its model-learning thread and planning threads each need a core of their own.
cores_of() {
  local agent="" planner="" threads=1 threaded=0
  while [[ $# -gt 0 ]]; do
    case "$1" in
      --agent) agent="$2"; shift ;;
      --planner) planner="$2"; shift ;;
      --planner-threads) threads="$2"; shift ;;
      --threaded) threaded=1 ;;
    esac
    shift
  done
  if [[ "${agent}" == texplore && ( -z "${planner}" || "${planner}" == parallel-uct ||
        "${planner}" == paralleluct || "${planner}" == realtimeuct ||
        "${planner}" == realtime-uct ) ]]; then
    threaded=1
  fi
  if [[ ${threaded} -eq 1 ]]; then echo $((1 + threads)); else echo 1; fi
}

# episode_seconds RTMBA-RUN-ARGS...: prints the estimated wall time of one episode of that run,
# for the cost estimate. Paced runs from their rates: a car episode is 10 s of simulated time
# (200 steps at 20 Hz), so 10 / --speedup s of wall time unless in lockstep; a time-budgeted agent
# on Mountain Car (RTMBA at --actrate, sequential UCT spending 1/actrate s per step) takes
# MCAR_STEPS steps of 1/actrate s (the model-based agents take 80-110 steps per episode on the
# deterministic task here). The others as measured on this machine (release build, 2 cores):
# sequential value iteration on the forest ~4 s per Mountain Car episode, ~11 s per car episode
# in lockstep; Dyna ~0.05 s per 1000 backups per step per episode; Q-learning, the PID ~0.
MCAR_STEPS=100
episode_seconds() {
  local agent="" env="" planner="" clock="" actrate=10 speedup=1 k=1000 threaded=0
  while [[ $# -gt 0 ]]; do
    case "$1" in
      --agent) agent="$2"; shift ;;
      --env) env="$2"; shift ;;
      --planner) planner="$2"; shift ;;
      --clock) clock="$2"; shift ;;
      --actrate) actrate="$2"; shift ;;
      --speedup) speedup="$2"; shift ;;
      --k) k="$2"; shift ;;
      --threaded) threaded=1 ;;
    esac
    shift
  done
  awk -v agent="${agent}" -v env="${env}" -v planner="${planner}" -v clock="${clock}" \
    -v rate="${actrate}" -v speedup="${speedup}" -v k="${k}" -v threaded="${threaded}" \
    -v steps="${MCAR_STEPS}" 'BEGIN {
      if (env ~ /^car/ && clock != "lockstep") s = 10 / speedup
      else if (agent == "pid" || agent == "qlearner") s = 0.002
      else if (agent == "dyna") s = 0.05 * k / 1000
      else if (agent == "texplore" || threaded == 1) s = steps / rate
      else if (env ~ /^car/) s = 11
      else s = 4
      printf "%.4g\n", s
    }'
}

# run_series NAME EPISODES [--cores C] [--episode-seconds S] -- RTMBA-RUN-ARGS...: adds TRIALS
# lines to the figure's job list, one per trial k = 0..TRIALS-1: `rtmba run ARGS --episodes
# EPISODES --trials 1 --seed SEED+k` writing FIG_DIR/NAME.t<k>.jsonl, needing C cores (default:
# cores_of ARGS) and about EPISODES x S s of wall time (default S: episode_seconds ARGS). With
# TRACE_STEPS=1 each run also writes its per-step trace to FIG_DIR/NAME.t<k>.trace.jsonl.
# --bin PROGRAM runs PROGRAM ARGS... instead of `rtmba run ARGS...` (a program that takes the same
# --episodes, --trials, --seed and --out and writes the same JSON lines: rtmba-car-optimum).
# With CHECKPOINT_EVERY > 0 the lines of an `rtmba run` series of any agent but the PID (which
# has nothing to checkpoint) carry sweep.py's --checkpoint-every.
TRACE_STEPS=0
run_series() {
  local name="$1" episodes="$2"
  shift 2
  local cores="" ep_seconds=""
  local bin=("${RTMBA_BIN}" run)
  while [[ $# -gt 0 && "$1" != -- ]]; do
    case "$1" in
      --bin) bin=("$2"); shift 2 ;;
      --cores) cores="$2"; shift 2 ;;
      --episode-seconds) ep_seconds="$2"; shift 2 ;;
      *) echo "run_series: unknown option '$1'" >&2; exit 2 ;;
    esac
  done
  shift
  [[ ${PLOT_ONLY} -eq 0 ]] || return 0
  [[ -n "${cores}" ]] || cores="$(cores_of "$@")"
  [[ -n "${ep_seconds}" ]] || ep_seconds="$(episode_seconds "$@")"
  local est
  est="$(awk -v e="${episodes}" -v s="${ep_seconds}" 'BEGIN { printf "%.4g", e * s }')"
  local segments=()
  if [[ ${CHECKPOINT_EVERY} -gt 0 && "${bin[*]}" == "${RTMBA_BIN} run" &&
        " $* " != *" --agent pid "* ]]; then
    segments=(--checkpoint-every "${CHECKPOINT_EVERY}")
  fi
  local t
  for ((t = 0; t < TRIALS; t++)); do
    local out="${FIG_DIR}/${name}.t${t}.jsonl"
    local trace=()
    if [[ ${TRACE_STEPS} -eq 1 ]]; then trace=(--trace "${FIG_DIR}/${name}.t${t}.trace.jsonl"); fi
    local line=("${PAPER_DIR}/sweep.py" trial --series "${name}" --trial "${t}" --cores "${cores}"
      --est-seconds "${est}" --episodes "${episodes}" --out "${out}" "${trace[@]+"${trace[@]}"}"
      "${segments[@]+"${segments[@]}"}" -- "${bin[@]}" "$@" --episodes "${episodes}" --trials 1 --seed $((SEED + t)))
    printf '%q ' "${line[@]}" | sed 's/ $//' >>"${FIG_JOBS}"
    echo >>"${FIG_JOBS}"
  done
}

# wait_all: the figure's job list is complete: prints its cost estimate (sweep.py cost), then
# with --jobs-file writes the list there (plus Slurm batch scripts beside it, sweep.py slurm),
# prints how to run it and exits; else runs it with GNU parallel (--jobs JOBS, joblog
# FIG_DIR/joblog.txt) and fails if any trial failed.
wait_all() {
  [[ ${PLOT_ONLY} -eq 0 ]] || return 0
  "${PAPER_DIR}/sweep.py" cost "${FIG_JOBS}" --jobs "${JOBS}"
  if [[ -n "${JOBS_FILE}" ]]; then
    cp "${FIG_JOBS}" "${JOBS_FILE}"
    echo "== ${FIGURE}: wrote the job list ${JOBS_FILE} ($(wc -l <"${JOBS_FILE}") trials); run it with"
    echo "   parallel --jobs ${JOBS} --joblog ${JOBS_FILE%.*}.joblog --resume < ${JOBS_FILE}"
    echo "   (add --sshloginfile HOSTS to spread it over hosts that share this file system), or"
    "${PAPER_DIR}/sweep.py" slurm "${JOBS_FILE}" --name "rtmba-${FIGURE}" | sed 's/^/   /'
    echo "   then plot: $0 ${RTMBA_BIN} ${OUT_DIR} --plot-only (with the same figure options)"
    exit 0
  fi
  if ! command -v parallel >/dev/null 2>&1; then
    echo "error: GNU parallel not found (Debian: apt-get install parallel)" >&2
    exit 2
  fi
  rm -f "${FIG_DIR}/joblog.txt"
  if ! parallel --jobs "${JOBS}" --joblog "${FIG_DIR}/joblog.txt" <"${FIG_JOBS}"; then
    echo "error: some runs of ${FIGURE} failed (see ${FIG_DIR}/joblog.txt and the .log files;" \
      "rerun with --resume to run only the missing trials)" >&2
    return 1
  fi
}

# begin_figure NAME: prepares FIG_DIR (old runs of the figure are removed, unless --resume or
# --jobs-file: then complete trials are kept and skipped), starts the job list FIG_JOBS
# (FIG_DIR/jobs.txt), records where the runs come from in FIG_DIR/provenance.json
# (write_provenance) and starts the timer.
begin_figure() {
  FIGURE="$1"
  FIG_DIR="${OUT_DIR}/${FIGURE}"
  if [[ ${PLOT_ONLY} -eq 1 ]]; then
    echo "== ${FIGURE}: --plot-only, replotting ${FIG_DIR}"
    return 0
  fi
  if [[ ${RESUME} -eq 0 && -z "${JOBS_FILE}" ]]; then rm -rf "${FIG_DIR}"; fi
  mkdir -p "${FIG_DIR}"
  FIG_JOBS="${FIG_DIR}/jobs.txt"
  : >"${FIG_JOBS}"
  write_provenance "${FIG_DIR}/provenance.json"
  FIG_T0=$(date +%s)
  echo "== ${FIGURE}: trials=${TRIALS} episodes=${EPISODES} jobs=${JOBS} seed=${SEED} bin=${RTMBA_BIN}"
}

end_figure() {
  [[ ${PLOT_ONLY} -eq 0 ]] || return 0
  echo "== ${FIGURE}: runs took $(($(date +%s) - FIG_T0)) s"
}
