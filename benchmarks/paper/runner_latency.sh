#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Where the act() latency that `rtmba run` reports per episode comes from (docs/latency.md): runs
# the Google Benchmark program bench_runner_latency (benchmarks/micro/bench_runner_latency.cpp)
# with --benchmark_format=json and writes OUT_DIR/runner_latency.md: the runner at 25 Hz with
# the threads where the scheduler puts them, pinned together and pinned apart; one agent with
# the pause before each call cycling through sleep, spin, sleep-then-spin and three rates, its
# sensation timed apart; and the unpaced calls over 1 ms.
#
# Usage: runner_latency.sh [BENCH_BIN] [OUT_DIR] [-- extra benchmark flags]
#   BENCH_BIN defaults to build/paper-rel/bench/bench_runner_latency (build it with
#   cmake --build build/paper-rel --target bench_runner_latency). ~2 min.
# Writes OUT_DIR/runner_latency.json (the raw benchmark output) and OUT_DIR/runner_latency.md,
# which names the commit the benchmark was built from and the one the repository was at.
set -euo pipefail
PAPER_DIR="$(cd "$(dirname "$0")" && pwd)"
source "${PAPER_DIR}/lib.sh"
if [[ "${1-}" == -h || "${1-}" == --help ]]; then usage; exit 0; fi
BENCH="${REPO_ROOT}/build/paper-rel/bench/bench_runner_latency"
OUT="${PAPER_DIR}/results"
if [[ $# -gt 0 && "$1" != -- ]]; then BENCH="$1"; shift; fi
if [[ $# -gt 0 && "$1" != -- ]]; then OUT="$1"; shift; fi
if [[ $# -gt 0 && "$1" == -- ]]; then shift; fi
[[ -x "${BENCH}" ]] || { echo "error: ${BENCH} not found (build target bench_runner_latency)" >&2; exit 2; }
mkdir -p "${OUT}"
CMD=("${BENCH}" --benchmark_format=json "$@")
echo "== runner latency: ${CMD[*]}"
T0=$(date +%s)
"${CMD[@]}" >"${OUT}/runner_latency.json"
echo "== runner latency: benchmark took $(($(date +%s) - T0)) s"
REL_CMD="$(basename "${BENCH}") ${CMD[*]:1}"
git_provenance
"$(pick_python)" "${PAPER_DIR}/runner_latency_table.py" "${OUT}/runner_latency.json" \
  "${OUT}/runner_latency.md" --command "${REL_CMD}" --commit "${GIT_COMMIT}" --dirty "${GIT_DIRTY}"
cat "${OUT}/runner_latency.md"
