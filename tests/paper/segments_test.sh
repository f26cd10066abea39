#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The segmented-trial test (ctest paper:segments): sweep.py trial --checkpoint-every M runs a
# trial as segments of M episodes, each an `rtmba run --save` loading the one before's checkpoint.
# Lockstep runs resume exactly (docs/checkpoints.md), so a segmented trial must write the same
# returns and trace as one run, however it was interrupted: checks that for the tiny figure
# (fig_tiny_sweep.sh --checkpoint-every 2: Q-learning and Dyna), for forest + UCT on the car with
# a trace, after a failed segment (a wrapper that exits 137 after its run, as a killed one), after
# a crash that left the partial output longer than the checkpoint and its last line torn, and
# when a complete trial is extended with a larger --episodes; and the refusals.
#
# Usage: segments_test.sh RTMBA_BIN WORK_DIR
set -euo pipefail
BIN="$1"
WORK="$2"
HERE="$(cd "$(dirname "$0")" && pwd)"
SWEEP="${HERE}/../../benchmarks/paper/sweep.py"
FIG="${HERE}/fig_tiny_sweep.sh"
fail() { echo "FAIL: $*" >&2; exit 1; }
returns() { grep -o '"return":[-0-9.e]*' "$@"; }

rm -rf "${WORK}"
mkdir -p "${WORK}"

echo "== the tiny figure, whole and in segments of 2 episodes"
"${FIG}" "${BIN}" "${WORK}/whole" --episodes 5 --jobs 2 >"${WORK}/whole.log"
"${FIG}" "${BIN}" "${WORK}/seg" --episodes 5 --jobs 2 --checkpoint-every 2 | tee "${WORK}/seg.log"
[[ "$(grep -c 'done: 5 episodes in 3 segment(s)' "${WORK}/seg.log")" -eq 6 ]] ||
  fail "expected 6 trials of 3 segments"
grep -q -- '--checkpoint-every 2 --' "${WORK}/seg/tiny/jobs.txt" || fail "no --checkpoint-every in jobs.txt"
for s in qlearner dyna; do
  for t in 0 1 2; do
    a="${WORK}/whole/tiny/${s}.t${t}.jsonl"
    b="${WORK}/seg/tiny/${s}.t${t}.jsonl"
    [[ "$(returns "${a}")" == "$(returns "${b}")" ]] || fail "${b}: other returns than ${a}"
    [[ "$(wc -l <"${b}")" -eq 6 ]] || fail "${b}: expected a config line and 5 episode lines"
    head -n 1 "${b}" | grep -q '"episodes":5,' || fail "${b}: the config line is not for 5 episodes"
    [[ -f "${WORK}/seg/tiny/${s}.t${t}.ckpt" ]] || fail "no checkpoint kept beside ${b}"
    [[ ! -e "${b}.partial" ]] || fail "${b}.partial left behind"
  done
done
"${SWEEP}" status "${WORK}/seg/tiny/jobs.txt" || fail "sweep.py status: trials missing"
# the comparison (returns only; the other tables hold wall-clock latencies)
[[ "$(grep '^| Dyna (k=100) | Q-learning |' "${WORK}/whole/tiny.summary.md")" == \
   "$(grep '^| Dyna (k=100) | Q-learning |' "${WORK}/seg/tiny.summary.md")" ]] ||
  fail "the summaries' comparisons differ"

echo "== forest + UCT on the car, with a trace"
D="${WORK}/car"
mkdir -p "${D}"
car() {  # car EPISODES BINARY OUT [sweep options...]
  local n="$1" bin="$2" out="$3"
  shift 3
  "${SWEEP}" trial --series car --trial 0 --episodes "${n}" --out "${out}.jsonl" \
    --trace "${out}.trace.jsonl" "$@" -- "${bin}" run --agent texplore --planner uct \
    --rollouts 10 --clock lockstep --env carrandom --episodes "${n}" --trials 1 --seed 3
}
car 6 "${BIN}" "${D}/whole" >/dev/null
car 6 "${BIN}" "${D}/seg" --checkpoint-every 4 | tee "${WORK}/car.log"
grep -q 'done: 6 episodes in 2 segment(s)' "${WORK}/car.log" || fail "car: not 2 segments"
[[ "$(returns "${D}/whole.jsonl")" == "$(returns "${D}/seg.jsonl")" ]] || fail "car: other returns"
cmp "${D}/whole.trace.jsonl" "${D}/seg.trace.jsonl" || fail "car: other trace"
python3 - "${D}/seg.jsonl" <<'PY' || fail "car: the config line's segments"
import json, sys
config = json.loads(open(sys.argv[1]).readline())
seg = config["segments"]
assert config["episodes"] == 6, config["episodes"]
assert [(s["first_episode"], s["episodes"]) for s in seg] == [(0, 4), (4, 2)], seg
assert seg[0]["loaded_from"] is None and seg[1]["loaded_from"]["episodes"] == 4, seg
PY

echo "== a segment that fails: the rerun resumes after the last whole segment"
W="${WORK}/wrap"
cat >"${W}" <<EOF
#!/usr/bin/env bash
# runs rtmba, then fails like a killed run when the segment loads the checkpoint of 4 episodes
"${BIN}" "\$@" || exit \$?
for ((i = 1; i <= \$#; i++)); do
  if [[ "\${!i}" == --load ]]; then
    j=\$((i + 1))
    "${BIN}" checkpoint-info "\${!j}" | grep -q '"episodes":4,' && [[ -e "${WORK}/fail" ]] && exit 137
  fi
done
exit 0
EOF
chmod +x "${W}"
car 10 "${BIN}" "${D}/whole10" >/dev/null
touch "${WORK}/fail"
if car 10 "${W}" "${D}/int" --checkpoint-every 2 2>"${WORK}/int.err"; then
  fail "the failed segment was not reported"
fi
grep -q 'FAILED in the segment after episode 4 (exit status 137' "${WORK}/int.err" ||
  fail "no failure message: $(cat "${WORK}/int.err")"
[[ ! -e "${D}/int.jsonl" ]] || fail "a failed trial put its output in place"
[[ "$(grep -c '"type":"episode"' "${D}/int.jsonl.partial")" -eq 4 ]] || fail "partial: not 4 episodes"
rm "${WORK}/fail"
car 10 "${W}" "${D}/int" --checkpoint-every 2 | tee "${WORK}/int.log"
grep -q 'resumed after episode 4' "${WORK}/int.log" || fail "did not resume after episode 4"
grep -q 'done: 10 episodes in 5 segment(s)' "${WORK}/int.log" || fail "not 5 segments in all"
[[ "$(returns "${D}/whole10.jsonl")" == "$(returns "${D}/int.jsonl")" ]] ||
  fail "the resumed trial returned something else"
cmp "${D}/whole10.trace.jsonl" "${D}/int.trace.jsonl" || fail "the resumed trace differs"

echo "== a crash after the partial output was written, before the checkpoint was replaced"
# The checkpoint says 4 episodes; the partial output holds 6 and a torn seventh line.
car 4 "${BIN}" "${D}/crash" --checkpoint-every 2 >/dev/null
{ head -n 7 "${D}/whole10.jsonl"; head -n 8 "${D}/whole10.jsonl" | tail -n 1 | head -c 40; } \
  >"${D}/crash.jsonl.partial"
# The partial trace holds more than 4 episodes too, and ends in a torn line (cut on resume, before
# the segments append theirs).
{ head -n 1200 "${D}/whole10.trace.jsonl"; sed -n 1201p "${D}/whole10.trace.jsonl" | head -c 30; } \
  >"${D}/crash.trace.jsonl.partial"
car 10 "${BIN}" "${D}/crash" --checkpoint-every 4 | tee "${WORK}/crash.log"
grep -q 'resumed after episode 4' "${WORK}/crash.log" || fail "crash: did not resume after 4"
[[ "$(returns "${D}/whole10.jsonl")" == "$(returns "${D}/crash.jsonl")" ]] ||
  fail "crash: other returns"
cmp "${D}/whole10.trace.jsonl" "${D}/crash.trace.jsonl" || fail "crash: other trace"

echo "== extending a complete trial: 6 more episodes from its kept checkpoint"
car 10 "${BIN}" "${D}/seg" --checkpoint-every 4 | tee "${WORK}/ext.log"
grep -q 'resumed after episode 6' "${WORK}/ext.log" || fail "extension: did not resume after 6"
[[ "$(returns "${D}/whole10.jsonl")" == "$(returns "${D}/seg.jsonl")" ]] ||
  fail "extension: other returns"
car 10 "${BIN}" "${D}/seg" --checkpoint-every 4 | grep -q 'complete, skipped' ||
  fail "a complete trial was not skipped"

echo "== refusals"
refused() {  # refused MESSAGE sweep.py-trial-args...
  local msg="$1"
  shift
  if "${SWEEP}" trial "$@" >/dev/null 2>"${WORK}/refused.err"; then fail "accepted: $*"; fi
  grep -qF -- "${msg}" "${WORK}/refused.err" || fail "expected '${msg}', got: $(cat "${WORK}/refused.err")"
}
O=(--series x --trial 0 --episodes 2 --out "${WORK}/x.jsonl")
refused "the command must not give --save" "${O[@]}" --checkpoint-every 1 -- "${BIN}" run \
  --agent qlearner --env mcar --episodes 2 --trials 1 --save "${WORK}/y.ckpt"
refused "needs an \`rtmba run\` command" "${O[@]}" --checkpoint-every 1 -- python3 -c pass
refused "--checkpoint-every -1 is outside [1, 1000000]" "${O[@]}" --checkpoint-every -1 -- \
  "${BIN}" run --agent qlearner --env mcar --episodes 2 --trials 1
refused "must give --episodes 2 once" "${O[@]}" --checkpoint-every 1 -- "${BIN}" run \
  --agent qlearner --env mcar --episodes 3 --trials 1
if "${FIG}" "${BIN}" "${WORK}/bad" --checkpoint-every 0 2>"${WORK}/fig.err"; then
  fail "fig script accepted --checkpoint-every 0"
fi
grep -q "needs an episode count in \[1, 1000000\], got '0'" "${WORK}/fig.err" ||
  fail "fig script: $(cat "${WORK}/fig.err")"
echo "segments test ok"
