#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Turns bench_agent_latency's Google Benchmark JSON into a markdown table (latency.md).

Usage: latency_table.py BENCH.json OUT.md --command "the command that produced BENCH.json"
           [--commit SHA --dirty true|false]

The table names the commit the benchmark was built from (rtmba_commit and rtmba_dirty in the
benchmark's JSON context, which benchmarks/build_info_context.cpp adds) and, with --commit, the
repository's commit when the table was made (latency_table.sh passes it).
"""

import argparse
import datetime
import json

# What each benchmark measures (see benchmarks/micro/bench_agent_latency.cpp).
PRIORITY = {"0": "background threads not lowered", "1": "SCHED_BATCH + nice 10 (default)",
            "2": "SCHED_IDLE"}


def describe(name):
    parts = name.split("/")
    base = parts[0]
    args = dict(p.split(":", 1) for p in parts[1:] if ":" in p and not p.startswith("iterations"))
    if base == "BM_ThreadedAct":
        hz = args.get("hz", "0")
        pace = "unpaced (back to back)" if hz == "0" else f"paced at {hz} Hz"
        what = (f"ThreadedRTMBA act(), {pace}, {args.get('planners', '1')} planning thread(s), "
                f"{PRIORITY.get(args.get('priority', '1'), '?')}")
    elif base == "BM_SequentialStep":
        what = "SequentialAgent step (model update + 0.01 s UCT + act)"
    elif base == "BM_NoiseFloor":
        hz = args.get("hz", "0")
        pace = "unpaced" if hz == "0" else f"paced at {hz} Hz"
        load = " beside a planning ThreadedRTMBA" if args.get("load", "0") != "0" else ""
        what = f"noise floor: empty call, {pace}{load}"
    else:
        what = base
    return what, args


def fmt(us):
    if us >= 1000:
        return f"{us / 1000:.2f} ms"
    return f"{us:.2f} µs"


def provenance(ctx, script, command, commit, dirty):
    """The table's header paragraphs: when and by what command it was run, the commit the
    benchmark was built from (its JSON context), the table's commit, and the machine."""
    # The benchmark's own start time (its JSON context), else now.
    now = ctx.get("date") or datetime.datetime.now(datetime.timezone.utc).strftime(
        "%Y-%m-%d %H:%M UTC")
    out = f"Run {now} by `{script}` from\n\n    {command}\n\n"
    if "rtmba_commit" in ctx:
        built = (f"rtmba commit {ctx['rtmba_commit']}, "
                 f"{'dirty tree (uncommitted changes)' if ctx.get('rtmba_dirty') != 'false' else 'clean tree'}")
    else:
        built = "an rtmba commit the benchmark did not record"
    out += f"Built Release (-O3 -DNDEBUG) from {built}."
    if commit:
        out += (f" Table made at commit {commit}, "
                f"{'dirty tree (uncommitted changes)' if dirty == 'true' else 'clean tree'}.")
    out += "\n\n"
    out += (f"Machine: {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
            f"load average {', '.join(f'{x:.2f}' for x in ctx.get('load_avg', []))} at the "
            f"start (shared machine). The installed Google Benchmark library reports build "
            f"type {ctx.get('library_build_type', '?')} (its own code, not rtmba's).\n\n")
    return out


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
    rows = []
    for b in data["benchmarks"]:
        if b.get("run_type") == "aggregate":
            continue
        what, _ = describe(b["name"])
        rows.append((what, b))
    # ThreadedRTMBA first, then SequentialAgent, then the noise floor.
    order = {"ThreadedRTMBA": 0, "SequentialAgent": 1, "noise floor": 2}
    rows.sort(key=lambda r: next((v for k, v in order.items() if r[0].startswith(k)), 3))
    with open(args.out_md, "w", encoding="utf-8") as f:
        f.write("# act() latency: ThreadedRTMBA vs SequentialAgent (Mountain Car)\n\n")
        f.write(provenance(ctx, "benchmarks/paper/latency_table.sh", args.command, args.commit,
                           args.dirty))
        f.write("Both agents use the random forest + UCT on the 100 x 100 deterministic Mountain "
                "Car. ThreadedRTMBA's act() only reads the planner's current values (learning and "
                "planning run in background threads); SequentialAgent's step does the model update "
                "and 0.01 s of UCT (the 100 Hz budget) before it can answer.\n\n")
        f.write("| agent / setting | calls | p50 | p99 | p99.9 | max |\n")
        f.write("|---|---:|---:|---:|---:|---:|\n")
        for what, b in rows:
            f.write(f"| {what} | {int(b.get('calls', 0))} | {fmt(b['p50_us'])} | "
                    f"{fmt(b['p99_us'])} | {fmt(b['p999_us'])} | {fmt(b['max_us'])} |\n")
        f.write("\nPercentiles are over every call of one run (Iterations(1)); p99.9 of 300 "
                "sequential steps is close to their max.\n")


if __name__ == "__main__":
    main()
