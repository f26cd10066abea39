#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The sweep test (ctest paper:sweep): the tiny figure fig_tiny_sweep.sh (2 series x 3 trials x 3
# episodes of deterministic Mountain Car) through GNU parallel; checks the output files, the
# summary's mean / 95 % CI / p-value columns and the per-episode CSV, that a rerun skips every
# finished trial and leaves its file untouched, that a rerun of the job list after a lost and a
# truncated output reruns exactly those two (with the same returns), that --resume with another
# seed reruns every trial, and that --jobs-file writes the list and a Slurm array script.
#
# Usage: sweep_test.sh RTMBA_BIN WORK_DIR
set -euo pipefail
BIN="$1"
WORK="$2"
HERE="$(cd "$(dirname "$0")" && pwd)"
SWEEP="${HERE}/../../benchmarks/paper/sweep.py"
FIG="${HERE}/fig_tiny_sweep.sh"
fail() { echo "FAIL: $*" >&2; exit 1; }

rm -rf "${WORK}"
mkdir -p "${WORK}"
OUT="${WORK}/out"
D="${OUT}/tiny"

echo "== first run"
"${FIG}" "${BIN}" "${OUT}" --jobs 2 | tee "${WORK}/run1.log"
for s in qlearner dyna; do
  for t in 0 1 2; do
    f="${D}/${s}.t${t}.jsonl"
    [[ -f "${f}" ]] || fail "missing ${f}"
    [[ "$(wc -l <"${f}")" -eq 4 ]] || fail "${f}: expected a config line and 3 episode lines"
    head -n 1 "${f}" | grep -q '"type":"config"' || fail "${f}: no config line first"
  done
done
[[ "$(wc -l <"${D}/jobs.txt")" -eq 6 ]] || fail "jobs.txt: expected 6 job lines"
[[ "$(grep -c 'done: 3 episodes' "${WORK}/run1.log")" -eq 6 ]] || fail "expected 6 trials run"
grep -q 'cost estimate: 6 of 6 trials to run' "${WORK}/run1.log" || fail "no cost estimate"
"${SWEEP}" status "${D}/jobs.txt" || fail "sweep.py status: trials missing"
[[ "$(tail -n +2 "${D}/joblog.txt" | wc -l)" -eq 6 ]] || fail "parallel's joblog: expected 6 jobs"

echo "== summary columns"
S="${OUT}/tiny.summary.md"
"${HERE}/check_summary.py" "${S}" "${OUT}/tiny.episodes.csv" || fail "summary/CSV check"

echo "== rerun: every finished trial is skipped"
returns() { cat "${D}"/*.t?.jsonl | grep -o '"return":[-0-9.e]*'; }
returns_before="$(returns)"
sum_before="$(cat "${D}"/*.t?.jsonl | md5sum)"
"${FIG}" "${BIN}" "${OUT}" --jobs 2 --resume | tee "${WORK}/run2.log"
[[ "$(grep -c 'complete, skipped' "${WORK}/run2.log")" -eq 6 ]] || fail "rerun: expected 6 skips"
grep -q 'done:' "${WORK}/run2.log" && fail "rerun ran a finished trial"
[[ "$(cat "${D}"/*.t?.jsonl | md5sum)" == "${sum_before}" ]] || fail "rerun changed the outputs"

echo "== resume after a lost and a truncated output: the job list rerun by parallel"
rm "${D}/dyna.t1.jsonl"
head -n 2 "${D}/qlearner.t2.jsonl" >"${WORK}/short" && mv "${WORK}/short" "${D}/qlearner.t2.jsonl"
parallel --jobs 2 --joblog "${WORK}/resume.joblog" <"${D}/jobs.txt" | tee "${WORK}/run3.log"
[[ "$(grep -c 'complete, skipped' "${WORK}/run3.log")" -eq 4 ]] || fail "resume: expected 4 skips"
[[ "$(grep -c 'done: 3 episodes' "${WORK}/run3.log")" -eq 2 ]] || fail "resume: expected 2 runs"
grep -q 'dyna trial 1 .*done' "${WORK}/run3.log" || fail "resume did not rerun dyna trial 1"
grep -q 'qlearner trial 2 .*done' "${WORK}/run3.log" || fail "resume did not rerun qlearner trial 2"
# same seeds, lockstep: the reruns return exactly what the first run did
[[ "$(returns)" == "${returns_before}" ]] || fail "the rerun trials returned something else"
"${SWEEP}" status "${D}/jobs.txt" || fail "after the resume: trials missing"

echo "== --resume with another seed: no earlier trial counts as complete"
"${FIG}" "${BIN}" "${OUT}" --jobs 2 --resume --seed 11 | tee "${WORK}/run5.log"
[[ "$(grep -c 'done: 3 episodes' "${WORK}/run5.log")" -eq 6 ]] || fail "seed 11: expected 6 runs"
grep -q '"seed":11,' "${D}/qlearner.t0.jsonl" || fail "seed 11: qlearner.t0 not rerun"

echo "== --jobs-file: a job list and a Slurm array script, nothing run"
"${FIG}" "${BIN}" "${WORK}/listed" --jobs-file "${WORK}/list/tiny.jobs" | tee "${WORK}/run4.log"
[[ "$(wc -l <"${WORK}/list/tiny.jobs")" -eq 6 ]] || fail "job list: expected 6 lines"
compgen -G "${WORK}/listed/tiny/*.t?.jsonl" >/dev/null && fail "--jobs-file ran trials"
B="${WORK}/list/tiny.c1.sbatch"
grep -q '^#SBATCH --array=1-6$' "${B}" || fail "${B}: no --array=1-6"
grep -q '^#SBATCH --cpus-per-task=1$' "${B}" || fail "${B}: no --cpus-per-task=1"
bash -n "${B}" || fail "${B}: not valid bash"
grep -q "submit: sbatch ${B}" "${WORK}/run4.log" || fail "no submit command printed"
echo "sweep test ok"
