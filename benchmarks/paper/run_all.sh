#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Runs the whole paper suite with its small defaults (~35 min on this 2-core machine):
# the act() latency table, then the figures mcar-ep, mcar-time, multivsingle, seqcar and
# car-rewards. Results go to OUT_DIR (default benchmarks/paper/results); see README.md.
#
# Usage: run_all.sh [RTMBA_BIN] [OUT_DIR] [BENCH_BIN]
set -euo pipefail
PAPER_DIR="$(cd "$(dirname "$0")" && pwd)"
REPO_ROOT="$(cd "${PAPER_DIR}/../.." && pwd)"
BIN="${1:-${REPO_ROOT}/build/paper-rel/rtmba}"
OUT="${2:-${PAPER_DIR}/results}"
BENCH="${3:-${REPO_ROOT}/build/paper-rel/bench/bench_agent_latency}"
T0=$(date +%s)
step() {
  local t=$(date +%s)
  "$@"
  echo "## $(basename "$1"): $(($(date +%s) - t)) s"
}
step "${PAPER_DIR}/latency_table.sh" "${BENCH}" "${OUT}"
step "${PAPER_DIR}/fig_mcar_episodes.sh" "${BIN}" "${OUT}"
step "${PAPER_DIR}/fig_mcar_time.sh" "${BIN}" "${OUT}"
step "${PAPER_DIR}/fig_multicore.sh" "${BIN}" "${OUT}"
step "${PAPER_DIR}/fig_car_2to7.sh" "${BIN}" "${OUT}"
# The deciding car benchmark's defaults take hours (real time, 5 trials x 200 episodes, lag and
# no lag); here 1 trial of 100 episodes at real time, no lag, with the task's reward
# (--known-reward, research/docs/car_study.md#the-real-time-agent): about 17 minutes.
step "${PAPER_DIR}/fig_car_random.sh" "${BIN}" "${OUT}" --trials 1 --episodes 100 --window 10 \
  --lag-modes nolag --rtmba-args --known-reward
step "${PAPER_DIR}/fig_car_2to5_lag.sh" "${BIN}" "${OUT}"
echo "## run_all: $(($(date +%s) - T0)) s in all"
