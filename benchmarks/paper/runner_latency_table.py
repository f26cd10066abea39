#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Turns bench_runner_latency's Google Benchmark JSON into a markdown report (runner_latency.md):
where the act() latency that `rtmba run` reports per episode comes from (docs/latency.md).

Usage: runner_latency_table.py BENCH.json OUT.md --command "the command that produced BENCH.json"
           [--commit SHA --dirty true|false]
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from latency_table import fmt, provenance  # noqa: E402  (the same header and units)

PLACEMENT = {"0": "where the scheduler puts the threads (the default)",
             "1": "caller and background threads pinned to the same CPU",
             "2": "caller on one CPU, background threads on the other"}

PAUSES = [("sleep40", "sleep_until, 40 ms (25 Hz: the runner's FixedRate)"),
          ("spin40", "spin, 40 ms"),
          ("sleepspin40", "sleep_until to 200 µs before, then spin (40 ms)"),
          ("sleep10", "sleep_until, 10 ms (100 Hz: bench_agent_latency's paced rows)"),
          ("sleep1", "sleep_until, 1 ms (1000 Hz)")]


def args_of(name):
    return dict(p.split(":", 1) for p in name.split("/")[1:] if ":" in p)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("bench_json")
    ap.add_argument("out_md")
    ap.add_argument("--command", required=True)
    ap.add_argument("--commit", default=None, help="the repository's commit (git rev-parse HEAD)")
    ap.add_argument("--dirty", choices=["true", "false"], default="true",
                    help="whether the repository had uncommitted changes")
    args = ap.parse_args()
    with open(args.bench_json, encoding="utf-8") as f:
        data = json.load(f)
    ctx = data.get("context", {})
    runs = [b for b in data["benchmarks"] if b.get("run_type") != "aggregate"]
    with open(args.out_md, "w", encoding="utf-8") as f:
        f.write("# Where the runner's act() latency comes from (Mountain Car, 25 Hz)\n\n")
        f.write(provenance(ctx, "benchmarks/paper/runner_latency.sh", args.command, args.commit,
                           args.dirty))
        f.write("The agent is `rtmba run --agent texplore --env mcar --deterministic`'s: "
                "ThreadedRTMBA with the random forest and UCT, one planning thread, on "
                "deterministic Mountain Car behind a type-erased environment (virtual calls, as "
                "the command's). docs/latency.md explains the findings.\n\n")

        f.write("## The runner (`run_episodes` + `FixedRate(25)`), as `rtmba run` reports it\n\n"
                "Per-episode act_latency (the agent's call only), median over episodes 1-4 "
                "(episode 0 grows the model from nothing); an episode has about 80 calls, so its "
                "p99 is its maximum.\n\n")
        f.write("| threads | calls | p50 | p99 | max | worst episode's p99 |\n")
        f.write("|---|---:|---:|---:|---:|---:|\n")
        for b in runs:
            if b["name"].startswith("BM_Runner"):
                a = args_of(b["name"])
                f.write(f"| {PLACEMENT.get(a.get('placement', '0'), '?')} | "
                        f"{int(b.get('calls', 0))} | {fmt(b['p50_us'])} | {fmt(b['p99_us'])} | "
                        f"{fmt(b['max_us'])} | {fmt(b['worst_p99_us'])} |\n")

        for b in runs:
            if not b["name"].startswith("BM_Paired"):
                continue
            f.write("\n## One agent, the pause before each call cycling through five kinds\n\n"
                    "The kinds alternate call by call in one run, so each meets the same load "
                    "and the same agent (the scheduler's placement).\n\n")
            f.write("| timed | pause before the call | calls | p50 | p99 |\n")
            f.write("|---|---|---:|---:|---:|\n")
            for key, what in PAUSES:
                f.write(f"| the agent's call | {what} | {int(b[key + '_calls'])} | "
                        f"{fmt(b[key + '_p50_us'])} | {fmt(b[key + '_p99_us'])} |\n")
            n = int(b["sleep40_calls"])
            f.write(f"| the sensation alone (a virtual call, the State copy) | sleep_until, 40 ms "
                    f"| {n} | {fmt(b['sense_p50_us'])} | {fmt(b['sense_p99_us'])} |\n")
            f.write(f"| sensation + call (what the runner timed before) | sleep_until, 40 ms | "
                    f"{n} | {fmt(b['sense_call_p50_us'])} | {fmt(b['sense_call_p99_us'])} |\n")
            f.write(f"\nOver the recorded calls (with their pauses and the world's steps) the "
                    f"caller's thread took {int(b['caller_page_faults'])} page fault(s) "
                    f"(getrusage(RUSAGE_THREAD) before and after).\n")

        for b in runs:
            if not b["name"].startswith("BM_UnpacedStalls"):
                continue
            f.write("\n## Unpaced: the calls over 1 ms\n\n"
                    "Calls back to back, each bracketed (outside its timed section) by "
                    "getrusage(RUSAGE_THREAD); that system call between calls makes p50 higher "
                    "than bench_agent_latency's unpaced row.\n\n")
            f.write("| calls | p50 | p99 | max | calls with a page fault | calls over 1 ms | "
                    "of which preempted | of which with a page fault | their median |\n")
            f.write("|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n")
            f.write(f"| {int(b['calls'])} | {fmt(b['p50_us'])} | {fmt(b['p99_us'])} | "
                    f"{fmt(b['max_us'])} | {int(b['faulted_calls'])} | {int(b['slow_calls'])} | "
                    f"{int(b['slow_preempted'])} | {int(b['slow_faulted'])} | "
                    f"{fmt(b['slow_median_us'])} |\n")


if __name__ == "__main__":
    main()
