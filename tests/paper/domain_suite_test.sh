#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The domain suite test (ctest paper:domain_suite): benchmarks/domains/suite.sh on a tiny setting
# (every registered domain but the car tasks, every learning family but those domains.tsv has
# --quick leave out, 1 trial of 1 episode, 10
# rollouts per step, the threaded agent at 1000 Hz, so that its real-time episodes take a tenth of the wall time of 100 Hz) through GNU parallel. Checks that the job
# list has a line per (domain, family), that the summary table has a section per domain and a
# row per family, that its CSV's window means are the runs' own (recomputed from the JSON
# lines), that a figure per domain is written (a PNG), that --plot-only rewrites them without
# running, that --jobs-file writes the list and Slurm scripts and runs nothing, that the
# ordering mode writes its Welch tests, and that bad options are refused.
#
# Usage: domain_suite_test.sh RTMBA_BIN WORK_DIR
set -euo pipefail
BIN="$1"
WORK="$2"
HERE="$(cd "$(dirname "$0")" && pwd)"
SUITE="${HERE}/../../benchmarks/domains/suite.sh"
fail() { echo "FAIL: $*" >&2; exit 1; }

rm -rf "${WORK}"
mkdir -p "${WORK}"
OUT="${WORK}/out"
TINY=(--trials 1 --episodes 1 --rollouts 10 --actrate 1000 --windows 1-1,2-5,6-10 --jobs 2)
DOMAINS="$("${BIN}" run --help | sed -n 's/.*--env TEXT REQUIRED *Environment: \([^ ]*\) .*/\1/p' |
  tr '|' '\n' | grep -Ev '^(car(2to7|7to2|random)|mujoco.*)$' || true)"
[[ -n "${DOMAINS}" ]] || fail "no domains in ${BIN} run --help"
echo "${DOMAINS}" | grep -qx mcar || fail "mcar is not among the domains: ${DOMAINS}"
N_DOMAINS="$(echo "${DOMAINS}" | wc -l)"
FAMILIES=(qlearner dyna rmax modelbased texplore_seq texplore_threaded)

echo "== the suite on ${N_DOMAINS} domains: $(echo ${DOMAINS})"
"${SUITE}" "${BIN}" "${OUT}" "${TINY[@]}" | tee "${WORK}/run.log"
# The (domain, family) pairs --quick leaves out (domains.tsv quick_args: skip).
SKIPPED="$(grep -c '^== --quick leaves out' "${WORK}/run.log" || true)"
N_RUNS=$((N_DOMAINS * 6 - SKIPPED))
grep -q "cost estimate: ${N_RUNS} of ${N_RUNS} trials to run" "${WORK}/run.log" ||
  fail "no cost estimate for ${N_RUNS} trials"
[[ "$(wc -l <"${OUT}/runs/jobs.txt")" -eq ${N_RUNS} ]] || fail "jobs.txt: expected a line per (domain, family)"
S="${OUT}/summary.md"
C="${OUT}/summary.csv"
[[ -f "${S}" && -f "${C}" ]] || fail "no summary.md / summary.csv"
for d in ${DOMAINS}; do
  grep -qx "## ${d}" "${S}" || fail "summary.md: no section for ${d}"
  png="${OUT}/figures/${d}.png"
  [[ -s "${png}" ]] || fail "no figure ${png}"
  [[ "$(head -c 4 "${png}" | od -An -c | tr -d ' ')" == '211PNG' ]] || fail "${png} is not a PNG"
  for f in "${FAMILIES[@]}"; do
    grep -q "^== --quick leaves out ${f} on ${d} " "${WORK}/run.log" && continue
    [[ "$(wc -l <"${OUT}/runs/${d}/${f}.t0.jsonl")" -eq 2 ]] ||
      fail "${d}/${f}.t0.jsonl: expected a config line and 1 episode"
  done
done
grep -q "^| TEXPLORE threaded (RTMBA, 1000 Hz) | 1 | 1 |" "${S}" || fail "summary.md: no threaded row"
grep -q "^| TEXPLORE sequential (10 rollouts/step) | 1 | 1 |" "${S}" || fail "summary.md: no sequential row"
# 3 windows (1-1, 2-5, 6-10) per (domain, family), and the header.
[[ "$(wc -l <"${C}")" -eq $((N_RUNS * 3 + 1)) ]] || fail "summary.csv: expected 3 rows per (domain, family)"

echo "== the window means are the runs' own"
/usr/bin/python3 - "${OUT}" "${DOMAINS}" <<'PY'
import csv, json, sys
out, domains = sys.argv[1], sys.argv[2].split()
rows = {(r["domain"], r["family"], r["window"]): r for r in csv.DictReader(open(f"{out}/summary.csv"))}
for d in domains:
    for f in ("qlearner", "dyna", "rmax", "modelbased", "texplore_seq", "texplore_threaded"):
        if (d, f, "1-1") not in rows:  # left out by --quick (domains.tsv)
            continue
        eps = [json.loads(l) for l in open(f"{out}/runs/{d}/{f}.t0.jsonl")][1:]
        want = sum(e["return"] for e in eps) / len(eps)
        got = float(rows[(d, f, "1-1")]["mean_return"])
        assert abs(got - want) <= 1e-6 * max(1, abs(want)), (d, f, got, want)
        assert len(eps) == 1, (d, f, len(eps))
        assert rows[(d, f, "2-5")]["mean_return"] == "", (d, f, "2-5 has no episodes")
        thr = rows[(d, f, "1-1")]["threshold"]
        if thr:
            hit = [i + 1 for i, e in enumerate(eps) if e["return"] >= float(thr)]
            assert rows[(d, f, "1-1")]["trials_reaching_threshold"] == str(1 if hit else 0), (d, f)
            assert rows[(d, f, "1-1")]["median_episodes_to_threshold"] == (str(hit[0]) if hit else "")
print("window means and thresholds match the runs")
PY

echo "== --plot-only rewrites the table and figures without running"
rm "${S}" "${OUT}/figures/mcar.png"
"${SUITE}" "${BIN}" "${OUT}" "${TINY[@]}" --plot-only | tee "${WORK}/plot.log"
grep -q 'done:' "${WORK}/plot.log" && fail "--plot-only ran a trial"
[[ -s "${S}" && -s "${OUT}/figures/mcar.png" ]] || fail "--plot-only did not rewrite the outputs"

echo "== --jobs-file writes the list and Slurm scripts, runs nothing"
"${SUITE}" "${BIN}" "${WORK}/listed" "${TINY[@]}" --envs mcar --jobs-file "${WORK}/suite.jobs" |
  tee "${WORK}/list.log"
[[ "$(wc -l <"${WORK}/suite.jobs")" -eq 6 ]] || fail "suite.jobs: expected 6 lines"
[[ -f "${WORK}/suite.c1.sbatch" && -f "${WORK}/suite.c2.sbatch" ]] || fail "no Slurm scripts"
grep -q 'done:' "${WORK}/list.log" && fail "--jobs-file ran a trial"
[[ ! -e "${WORK}/listed/summary.md" ]] || fail "--jobs-file wrote a summary"

echo "== the ordering mode, on mcar"
"${SUITE}" "${BIN}" "${OUT}" --compare --envs mcar --trials 2 --episodes 2 --rollouts 10 \
  --jobs 2 | tee "${WORK}/compare.log"
O="${OUT}/ordering.md"
grep -qx "## mcar" "${O}" || fail "ordering.md: no mcar section"
grep -q "^| TEXPLORE sequential (10 rollouts/step) | R-Max | 1-2 | 2 | 2 |" "${O}" ||
  fail "ordering.md: no Welch test of TEXPLORE against R-Max over episodes 1-2"
grep -q "^| R-Max | Q-learning | 1-2 | 2 | 2 |" "${O}" || fail "ordering.md: no R-Max / Q-learning test"
grep -q "^Ordering by mean return over episodes 1-2: " "${O}" || fail "ordering.md: no ordering line"

echo "== bad options are refused"
for bad in "--families qlearner,nosuch" "--envs nosuch" "--rollouts 0" "--windows 5-1x"; do
  # shellcheck disable=SC2086
  if "${SUITE}" "${BIN}" "${WORK}/bad" --trials 1 --episodes 2 ${bad} 2>"${WORK}/bad.err"; then
    fail "suite.sh ${bad} was accepted"
  fi
  grep -q error "${WORK}/bad.err" || fail "suite.sh ${bad}: no error message"
done
echo "PASS"
