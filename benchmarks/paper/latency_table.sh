#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# act() latency of ThreadedRTMBA vs SequentialAgent (the paper's real-time requirement, section
# III): runs the Google Benchmark program bench_agent_latency (benchmarks/micro/
# bench_agent_latency.cpp) with --benchmark_format=json and writes OUT_DIR/latency.md, a markdown
# table of p50/p99/p99.9/max act() latency per benchmark, with the command and the date.
#
# Usage: latency_table.sh [BENCH_BIN] [OUT_DIR] [-- extra benchmark flags]
#   BENCH_BIN defaults to build/paper-rel/bench/bench_agent_latency (build it with
#   cmake --build build/paper-rel --target bench_agent_latency). ~1.5 min.
# Writes OUT_DIR/latency.json (the raw benchmark output) and OUT_DIR/latency.md, which names the
# commit the benchmark was built from (its JSON context, rtmba_commit/rtmba_dirty) and the one
# the repository was at when this script ran, each with whether the tree was dirty.
set -euo pipefail
PAPER_DIR="$(cd "$(dirname "$0")" && pwd)"
source "${PAPER_DIR}/lib.sh"
if [[ "${1-}" == -h || "${1-}" == --help ]]; then usage; exit 0; fi
BENCH="${REPO_ROOT}/build/paper-rel/bench/bench_agent_latency"
OUT="${PAPER_DIR}/results"
if [[ $# -gt 0 && "$1" != -- ]]; then BENCH="$1"; shift; fi
if [[ $# -gt 0 && "$1" != -- ]]; then OUT="$1"; shift; fi
if [[ $# -gt 0 && "$1" == -- ]]; then shift; fi
[[ -x "${BENCH}" ]] || { echo "error: ${BENCH} not found (build target bench_agent_latency)" >&2; exit 2; }
mkdir -p "${OUT}"
CMD=("${BENCH}" --benchmark_format=json "$@")
echo "== latency: ${CMD[*]}"
T0=$(date +%s)
"${CMD[@]}" >"${OUT}/latency.json"
echo "== latency: benchmark took $(($(date +%s) - T0)) s"
REL_CMD="$(basename "${BENCH}") ${CMD[*]:1}"
git_provenance
"$(pick_python)" "${PAPER_DIR}/latency_table.py" "${OUT}/latency.json" "${OUT}/latency.md" \
  --command "${REL_CMD}" --commit "${GIT_COMMIT}" --dirty "${GIT_DIRTY}"
cat "${OUT}/latency.md"
