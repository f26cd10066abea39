# SPDX-License-Identifier: MIT
# Shared helpers of the paper-figure scripts (sourced, not run).
#
# Every fig_*.sh script takes:
#   fig_X.sh [RTMBA_BIN] [OUT_DIR] [--trials N] [--episodes N] [--jobs N] [--seed S] [--full]
#            [--plot-only] ...
# (--plot-only: no runs, only replot OUT_DIR/<figure>/; --full: the paper's trials and episodes)
# RTMBA_BIN defaults to build/paper-rel/rtmba (relative to the repository root), OUT_DIR to
# benchmarks/paper/results. Each (agent, trial) pair runs as its own `rtmba run --trials 1`
# process with seed S + trial, writing OUT_DIR/<figure>/<series>.t<trial>.jsonl; --jobs N runs
# up to N such processes at once (default 1: the threaded and time-budgeted agents need the
# cores to themselves for their results to mean anything).

set -euo pipefail

PAPER_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO_ROOT="$(cd "${PAPER_DIR}/../.." && pwd)"

# usage: prints the calling script's header comment (after the SPDX line).
# mcar_series DIR: sets MCAR_SERIES to plot.py's --series arguments for the Mountain Car series
# that fig_mcar_episodes.sh writes into DIR (the episode and the wall-time figures plot the same).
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
}

usage() {
  awk 'NR > 2 && /^#/ { sub(/^# ?/, ""); print; next } NR > 2 { exit }' "$0"
}

# matplotlib lives in Debian's python3; the pyenv `python3` on PATH may not have it.
pick_python() {
  local py
  for py in /usr/bin/python3 python3; do
    if command -v "${py}" >/dev/null 2>&1 && "${py}" -c 'import matplotlib' >/dev/null 2>&1; then
      echo "${py}"
      return 0
    fi
  done
  echo "error: no python3 with matplotlib found (tried /usr/bin/python3 and python3)" >&2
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

# parse_common "$@": sets RTMBA_BIN, OUT_DIR, TRIALS, EPISODES, JOBS, SEED, FULL and leaves the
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
}

# run_series NAME EPISODES -- RTMBA-RUN-ARGS...: queues TRIALS runs of `rtmba run ARGS` writing
# FIG_DIR/NAME.t<k>.jsonl (k = 0..TRIALS-1, seed SEED + k), at most JOBS at a time. With
# TRACE_STEPS=1 each run also writes its per-step trace to FIG_DIR/NAME.t<k>.trace.jsonl.
TRACE_STEPS=0
run_series() {
  local name="$1" episodes="$2"
  shift 3
  [[ ${PLOT_ONLY} -eq 0 ]] || return 0
  local t
  for ((t = 0; t < TRIALS; t++)); do
    while [[ $(jobs -rp | wc -l) -ge ${JOBS} ]]; do wait -n || true; done
    local out="${FIG_DIR}/${name}.t${t}.jsonl"
    local log="${FIG_DIR}/${name}.t${t}.log"
    local trace=()
    if [[ ${TRACE_STEPS} -eq 1 ]]; then trace=(--trace "${FIG_DIR}/${name}.t${t}.trace.jsonl"); fi
    (
      local t0 t1
      t0=$(date +%s%N)
      if "${RTMBA_BIN}" run "$@" --episodes "${episodes}" --trials 1 --seed $((SEED + t)) \
        --out "${out}" "${trace[@]+"${trace[@]}"}" 2>"${log}"; then
        t1=$(date +%s%N)
        printf '  %-24s trial %d: %5d s\n' "${name}" "${t}" $(((t1 - t0) / 1000000000))
        rm -f "${log}"
      else
        echo "  ${name} trial ${t}: FAILED (see ${log})" >&2
        touch "${FIG_DIR}/.failed"
        exit 1
      fi
    ) &
  done
}

# wait_all: waits for every queued run; fails if any failed.
wait_all() {
  wait
  if [[ -e "${FIG_DIR}/.failed" ]]; then
    rm -f "${FIG_DIR}/.failed"
    echo "error: some runs of ${FIGURE} failed" >&2
    return 1
  fi
}

# begin_figure NAME: prepares FIG_DIR (old runs of the figure are removed), records where the
# runs come from in FIG_DIR/provenance.json (write_provenance) and starts the timer.
begin_figure() {
  FIGURE="$1"
  FIG_DIR="${OUT_DIR}/${FIGURE}"
  if [[ ${PLOT_ONLY} -eq 1 ]]; then
    echo "== ${FIGURE}: --plot-only, replotting ${FIG_DIR}"
    return 0
  fi
  rm -rf "${FIG_DIR}"
  mkdir -p "${FIG_DIR}"
  write_provenance "${FIG_DIR}/provenance.json"
  FIG_T0=$(date +%s)
  echo "== ${FIGURE}: trials=${TRIALS} episodes=${EPISODES} jobs=${JOBS} seed=${SEED} bin=${RTMBA_BIN}"
}

end_figure() {
  [[ ${PLOT_ONLY} -eq 0 ]] || return 0
  echo "== ${FIGURE}: runs took $(($(date +%s) - FIG_T0)) s"
}
