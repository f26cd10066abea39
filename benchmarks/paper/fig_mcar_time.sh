#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Reproduces the paper's Figure "mcar-time" (Hester, Quinlan & Stone, ICRA 2012, section IV-A):
# average reward per episode on Mountain Car against cumulative wall-clock time (log x-axis), for
# the same agents as mcar-ep. It reuses OUT_DIR/mcar_episodes/*.jsonl (the data of
# fig_mcar_episodes.sh); if that is missing, or with --rerun, it first runs fig_mcar_episodes.sh
# with the same options (--trials, --episodes, --mf-episodes, --jobs, --seed, --stochastic, --full).
#
# The summary also sets each RTMBA series' first-episode wall time (mean and slowest trial)
# against the paper's "all three versions using it complete the first episode within 20 seconds".
#
# Usage: fig_mcar_time.sh [RTMBA_BIN] [OUT_DIR] [--rerun] [fig_mcar_episodes.sh options]
# Writes OUT_DIR/mcar_time.png (+ .summary.md).
DEF_TRIALS=2
DEF_EPISODES=10
FULL_TRIALS=30
FULL_EPISODES=1000
VALUE_OPTS=(--mf-episodes)
source "$(dirname "$0")/lib.sh"
ARGS=("$@")
parse_common "$@"
RERUN=0
TASK=deterministic
PASS=()
for a in "${ARGS[@]+"${ARGS[@]}"}"; do
  if [[ "${a}" == --rerun ]]; then RERUN=1; else PASS+=("${a}"); fi
  if [[ "${a}" == --stochastic ]]; then TASK=stochastic; fi
done
D="${OUT_DIR}/mcar_episodes"
# The runs may be gzipped (the committed results are: rtmba_25hz.t0.jsonl.gz).
if [[ ${RERUN} -eq 1 ]] || ! compgen -G "${D}/rtmba_25hz.t*.jsonl*" >/dev/null; then
  "${PAPER_DIR}/fig_mcar_episodes.sh" "${PASS[@]+"${PASS[@]}"}" --no-plot
  # --jobs-file: the runs were written as a job list, not run; replot once they are done.
  [[ -z "${JOBS_FILE}" ]] || exit 0
else
  echo "== mcar_time: reusing ${D}"
  first=$(compgen -G "${D}/rtmba_25hz.t0.jsonl*" | head -1)
  if zgrep -q '"stochastic":true' "${first}"; then TASK=stochastic; else TASK=deterministic; fi
fi
mcar_series "${D}"
"$(pick_python)" "${PAPER_DIR}/plot.py" --out "${OUT_DIR}/mcar_time.png" --window 4 --x time \
  --first-episode-bound "RTMBA=20" \
  --title "Mountain Car (${TASK}): reward vs wall-clock time (paper Fig. mcar-time)" \
  "${MCAR_SERIES[@]}"
