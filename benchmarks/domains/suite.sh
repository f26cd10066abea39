#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The domain suite: every learning family of `rtmba run` on every domain, N trials each, as one
# job list of the paper scripts' sweep machinery (benchmarks/paper/lib.sh, sweep.py: GNU parallel
# here, --jobs-file for hosts over ssh or Slurm), then one summary table and one figure per domain.
#
# Usage: suite.sh [RTMBA_BIN] [OUT_DIR] [--quick|--full] [--compare] [--envs A,B,...]
#          [--families F,...] [--trials N] [--episodes N] [--windows SPEC] [--rollouts R]
#          [--actrate HZ] [--budget S] [--jobs N] [--seed S] [--plot-only] [--resume]
#          [--jobs-file FILE] [--checkpoint-every N]
#   RTMBA_BIN    default build/release/rtmba; OUT_DIR default benchmarks/domains/results
#   --envs       the domains (default: every --env of `rtmba run --help` but the car tasks and the MuJoCo ones, docs/mujoco.md)
#   --families   of qlearner, dyna, rmax, modelbased, texplore_seq (TEXPLORE, sequential UCT at
#                --rollouts per step: reproducible), texplore_threaded (TEXPLORE run by RTMBA at
#                --actrate Hz, the world waiting no longer than a tick); default: all six
#   --quick      (default) 2 trials; 10 episodes, fewer for a family whose estimated trial
#                exceeds --budget s (at least 1); 100 rollouts per step; 50 Hz; windows
#                1-1,2-5,6-10; --jobs 2. Under 15 minutes on 2 cores.
#   --full       10 trials of 200 episodes; 1000 rollouts per step; 10 Hz (the reference's
#                --actrate); windows 1-10,11-50,51-100,101-200; --jobs 1. Prints its cost
#                estimate (sweep.py cost) before it starts.
#   --episodes N every family runs N episodes (no fitting to --budget)
#   --windows    the episode windows of the summary, "FIRST-LAST,..." (counted from 1)
#   --budget S   --quick: the estimated seconds a family's trial may take (default 10)
#   --compare    the ordering comparison instead: TEXPLORE (sequential, --rollouts per step)
#                against R-Max and Q-learning (--families texplore_seq,rmax,qlearner) on fuel
#                world and taxi (--envs taxi,fuelworld), 10 trials of 100 episodes, Welch's
#                t-tests over episodes 1-100 and per window (1-10,11-50,51-100), written to
#                OUT_DIR/ordering.md; runs in OUT_DIR/ordering_runs/
# Writes OUT_DIR/runs/<domain>/<family>.t<k>.jsonl (each `rtmba run --trials 1 --seed S+k`),
# OUT_DIR/summary.md and summary.csv (summary.py: per domain and family the mean return over
# each window with its 95 % CI, and the episodes to the domain's threshold, domains.tsv),
# OUT_DIR/figures/<domain>.png (benchmarks/paper/plot.py, with its <domain>.summary.md and
# <domain>.episodes.csv). The estimates of the cost come from domains.tsv's steps per episode
# and the per-step times of each family measured here (COST below).
set -euo pipefail
DOMAINS_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "${DOMAINS_DIR}/../.." && pwd)"

COMPARE=0
for a in "$@"; do [[ "${a}" != --compare ]] || COMPARE=1; done
if [[ ${COMPARE} -eq 1 ]]; then
  DEF_TRIALS=10; DEF_EPISODES=100; FULL_TRIALS=10; FULL_EPISODES=100
else
  DEF_TRIALS=2; DEF_EPISODES=10; FULL_TRIALS=10; FULL_EPISODES=200
fi
VALUE_OPTS=(--envs --families --windows --rollouts --actrate --budget)
# The first two words that are not options (nor an option's value) are RTMBA_BIN and OUT_DIR;
# give lib.sh this suite's defaults for them.
positional=()
rest=()
while [[ $# -gt 0 ]]; do
  case "$1" in
    --trials|--episodes|--jobs|--seed|--jobs-file|--checkpoint-every|--envs|--families|\
    --windows|--rollouts|--actrate|--budget)
      rest+=("$1" "${2-}"); shift; [[ $# -eq 0 ]] || shift ;;
    --*) rest+=("$1"); shift ;;
    *) positional+=("$1"); shift ;;
  esac
done
[[ ${#positional[@]} -ge 1 ]] || positional+=("${ROOT}/build/release/rtmba")
[[ ${#positional[@]} -ge 2 ]] || positional+=("${DOMAINS_DIR}/results")
JOBS_GIVEN=0
for a in "${rest[@]+"${rest[@]}"}"; do [[ "${a}" != --jobs ]] || JOBS_GIVEN=1; done
source "${ROOT}/benchmarks/paper/lib.sh"
parse_common "${positional[@]}" "${rest[@]+"${rest[@]}"}"
EPISODES_GIVEN=0
for a in "${rest[@]+"${rest[@]}"}"; do [[ "${a}" != --episodes ]] || EPISODES_GIVEN=1; done

ENVS=""
FAMILIES=""
WINDOWS=""
ROLLOUTS=""
ACTRATE=""
BUDGET=10
set -- "${EXTRA_ARGS[@]+"${EXTRA_ARGS[@]}"}"
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) ;;
    --compare) ;;
    --envs) ENVS="$2"; shift ;;
    --families) FAMILIES="$2"; shift ;;
    --windows) WINDOWS="$2"; shift ;;
    --rollouts) ROLLOUTS="$2"; shift ;;
    --actrate) ACTRATE="$2"; shift ;;
    --budget) BUDGET="$2"; shift ;;
    *) echo "error: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
if [[ ${FULL} -eq 1 ]]; then
  : "${ROLLOUTS:=1000}" "${ACTRATE:=10}" "${WINDOWS:=1-10,11-50,51-100,101-200}"
  [[ ${JOBS_GIVEN} -eq 1 ]] || JOBS=1
else
  : "${ROLLOUTS:=100}" "${ACTRATE:=50}" "${WINDOWS:=1-1,2-5,6-10}"
  [[ ${JOBS_GIVEN} -eq 1 ]] || JOBS=2
fi
if [[ ${COMPARE} -eq 1 ]]; then
  : "${ENVS:=taxi,fuelworld}" "${FAMILIES:=texplore_seq,rmax,qlearner}"
  WINDOWS="1-10,11-50,51-100"
  [[ ${JOBS_GIVEN} -eq 1 ]] || JOBS=2  # all three are sequential: one core each
fi
[[ "${ROLLOUTS}" =~ ^[1-9][0-9]{0,6}$ ]] ||
  { echo "error: --rollouts needs an integer in [1, 9999999], got '${ROLLOUTS}'" >&2; exit 2; }
[[ "${BUDGET}" =~ ^[0-9]+([.][0-9]+)?$ ]] ||
  { echo "error: --budget needs seconds (a number >= 0), got '${BUDGET}'" >&2; exit 2; }
[[ "${WINDOWS}" =~ ^[1-9][0-9]*-[1-9][0-9]*(,[1-9][0-9]*-[1-9][0-9]*)*$ ]] ||
  { echo "error: --windows needs FIRST-LAST[,FIRST-LAST...], got '${WINDOWS}'" >&2; exit 2; }

ALL_FAMILIES=(qlearner dyna rmax modelbased texplore_seq texplore_threaded)
: "${FAMILIES:=$(IFS=,; echo "${ALL_FAMILIES[*]}")}"
IFS=, read -r -a FAMILY_LIST <<<"${FAMILIES}"
for f in "${FAMILY_LIST[@]}"; do
  [[ " ${ALL_FAMILIES[*]} " == *" ${f} "* ]] ||
    { echo "error: --families: unknown family '${f}' (expected ${ALL_FAMILIES[*]})" >&2; exit 2; }
done

# The registered environments, from the help's "Environment: a|b|c (...)" line.
REGISTERED="$("${RTMBA_BIN}" run --help | sed -n 's/.*--env TEXT REQUIRED *Environment: \([^ ]*\) .*/\1/p' | tr '|' ' ')"
[[ -n "${REGISTERED}" ]] || { echo "error: no environments in ${RTMBA_BIN} run --help" >&2; exit 2; }
if [[ -z "${ENVS}" ]]; then
  ENV_LIST=()
  for e in ${REGISTERED}; do [[ "${e}" =~ ^(car(2to7|7to2|random)|mujoco.*)$ ]] || ENV_LIST+=("${e}"); done
else
  IFS=, read -r -a ENV_LIST <<<"${ENVS}"
  for e in "${ENV_LIST[@]}"; do
    [[ " ${REGISTERED} " == *" ${e} "* ]] ||
      { echo "error: --envs: '${e}' is not an environment of ${RTMBA_BIN} (it has: ${REGISTERED})" >&2; exit 2; }
  done
fi

# domain_field DOMAIN COLUMN: the domain's column of domains.tsv (2 steps, 3 threshold,
# 4 env_args, 5 what the threshold means, 6 costs, 7 quick_args); a domain not listed: 1000
# steps, no threshold, no options, no costs.
domain_field() {
  awk -F'\t' -v d="$1" -v c="$2" '!/^#/ && $1 == d { print $c; found = 1 }
    END { if (!found) print (c == 2 ? 1000 : "-") }' "${DOMAINS_DIR}/domains.tsv"
}

# COST: seconds per step of each family, measured on Mountain Car here (release build, 2 shared
# cores): Q-learning ~1 us, Dyna (k=1000) ~40 us, R-Max ~2.4 ms (value iteration over the known
# part of the grid), the forest + value iteration ~70 ms (over the 100 x 100 grid every step),
# sequential TEXPLORE ~44 us per rollout; a threaded agent takes one tick (1/--actrate s) per
# step. The grid domains' smaller state spaces make the planners cheaper there.
step_seconds() {  # FAMILY DOMAIN
  local o
  o="$(domain_field "$2" 6 | tr ',' '\n' | sed -n "s/^$1=//p")"
  if [[ -n "${o}" && "${o}" != - ]]; then
    if [[ "$1" == texplore_seq ]]; then
      awk -v r="${ROLLOUTS}" -v c="${o}" 'BEGIN { printf "%.6g\n", c * r }'
    else
      echo "${o}"
    fi
    return 0
  fi
  case "$1" in
    qlearner) echo 0.000001 ;;
    dyna) echo 0.00004 ;;
    rmax) echo 0.0024 ;;
    modelbased) echo 0.07 ;;
    texplore_seq) awk -v r="${ROLLOUTS}" 'BEGIN { printf "%.6g\n", 0.000044 * r }' ;;
    texplore_threaded) awk -v h="${ACTRATE}" 'BEGIN { printf "%.6g\n", 1 / h }' ;;
  esac
}

family_args() {
  case "$1" in
    qlearner) echo --agent qlearner ;;
    dyna) echo --agent dyna ;;
    rmax) echo --agent rmax ;;
    modelbased) echo --agent modelbased ;;
    texplore_seq) echo --agent texplore --planner uct --rollouts "${ROLLOUTS}" ;;
    texplore_threaded) echo --agent texplore --actrate "${ACTRATE}" ;;
  esac
}

if [[ ${COMPARE} -eq 1 ]]; then begin_figure ordering_runs; else begin_figure runs; fi
for d in "${ENV_LIST[@]}"; do
  steps="$(domain_field "${d}" 2)"
  env_args=()
  ea="$(domain_field "${d}" 4)"
  [[ "${ea}" == - ]] || read -r -a env_args <<<"${ea}"
  for f in "${FAMILY_LIST[@]}"; do
    per_ep="$(awk -v s="${steps}" -v c="$(step_seconds "${f}" "${d}")" 'BEGIN { printf "%.6g\n", s * c }')"
    qargs=()
    if [[ ${FULL} -eq 0 && ${COMPARE} -eq 0 ]]; then
      # --quick: domains.tsv's quick_args for this family (value iteration over fuel world's
      # 31 x 21 x 61 states takes 8 s and more per step: a coarser grid there), or "skip"
      qa="$(domain_field "${d}" 7 | tr ';' '\n' | sed -n "s/^${f}=//p")"
      if [[ "${qa}" == skip ]]; then
        echo "== --quick leaves out ${f} on ${d} (domains.tsv quick_args: skip)"
        continue
      fi
      if [[ -n "${qa}" && "${qa}" != - ]]; then
        read -r -a qargs <<<"${qa}"
        per_ep="$(awk -v e="${per_ep}" 'BEGIN { printf "%.6g\n", e / 1000 }')"  # 8 bins: ~1.4 ms per step
      fi
    fi
    n="${EPISODES}"
    if [[ ${FULL} -eq 0 && ${COMPARE} -eq 0 && ${EPISODES_GIVEN} -eq 0 ]]; then
      # --quick: as many episodes (at most EPISODES, at least 1) as fit in the budget, cut
      # down to the end of a window so that the windows a family reaches are whole
      n="$(awk -v b="${BUDGET}" -v e="${per_ep}" -v m="${EPISODES}" -v w="${WINDOWS}" 'BEGIN {
        k = (e > 0) ? int(b / e) : m; if (k > m) k = m; if (k < 1) k = 1
        nw = split(w, parts, ","); best = 0
        for (i = 1; i <= nw; i++) { split(parts[i], ab, "-"); if (ab[2] + 0 <= k && ab[2] + 0 > best) best = ab[2] + 0 }
        print (best > 0 && k < m) ? best : k }')"
    fi
    read -r -a fargs <<<"$(family_args "${f}")"
    fargs+=("${qargs[@]+"${qargs[@]}"}")
    run_series "${d}/${f}" "${n}" --episode-seconds "${per_ep}" -- \
      "${fargs[@]}" --env "${d}" "${env_args[@]+"${env_args[@]}"}"
  done
done
wait_all
end_figure

PY="$(pick_python)"
if [[ ${COMPARE} -eq 1 ]]; then
  "${PY}" "${DOMAINS_DIR}/summary.py" ordering --runs "${OUT_DIR}/ordering_runs" \
    --out "${OUT_DIR}/ordering.md" --windows "${WINDOWS}" --envs "$(IFS=,; echo "${ENV_LIST[*]}")" \
    --families "$(IFS=,; echo "${FAMILY_LIST[*]}")" --figures "${OUT_DIR}/figures" \
    --setting "trials=${TRIALS} episodes=${EPISODES} rollouts=${ROLLOUTS} seed=${SEED}"
else
  "${PY}" "${DOMAINS_DIR}/summary.py" table --runs "${OUT_DIR}/runs" \
    --out "${OUT_DIR}/summary.md" --windows "${WINDOWS}" --envs "$(IFS=,; echo "${ENV_LIST[*]}")" \
    --families "$(IFS=,; echo "${FAMILY_LIST[*]}")" --figures "${OUT_DIR}/figures" \
    --setting "$([[ ${FULL} -eq 1 ]] && echo full || echo quick): trials=${TRIALS} episodes<=${EPISODES} rollouts=${ROLLOUTS} actrate=${ACTRATE} seed=${SEED} jobs=${JOBS}"
fi
