#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""next_action() latency from Python on a ThreadedRTMBA (the texplore family: random forest +
UCT, run by RTMBA) on deterministic Mountain Car while its model thread and planning thread run
flat out: the C++ benchmark bench_agent_latency's BM_ThreadedAct, driven through the module, so
the figures include the binding (argument conversion, the GIL's release and re-acquisition, the
NumPy result of env.step). Each call's latency is timed with time.perf_counter_ns around the call
alone; the percentiles use the nearest-rank rule of rtmba::summarize_latencies.

    PYTHONPATH=build/release/python/package python3 benchmarks/python/bench_next_action.py \\
        [--cpp build/release/bench/bench_agent_latency]

With --cpp, the C++ benchmark's BM_ThreadedAct runs too and its figures are printed beside.
"""
import argparse
import json
import math
import os
import subprocess
import time

import rtmba


def percentiles(ns):
    s = sorted(ns)
    rank = lambda p: s[max(0, math.ceil(p * len(s)) - 1)]
    return {"calls": len(s), "p50_us": rank(0.5) / 1e3, "p99_us": rank(0.99) / 1e3,
            "p999_us": rank(0.999) / 1e3, "max_us": s[-1] / 1e3}


def drive(calls, hz, seed=1):
    """`calls` timed calls (first_action / next_action / last_action + first_action, as the C++
    benchmark counts them), paced at `hz` (0: back to back)."""
    env = rtmba.make_env("mcar", seed=seed, deterministic=True)
    agent = rtmba.make_agent("texplore", env, seed=seed)
    assert agent.threaded
    period = 1.0 / hz if hz else 0.0
    latency = []
    obs, _ = env.reset()
    t = time.perf_counter_ns()
    a = agent.first_action(obs)
    latency.append(time.perf_counter_ns() - t)
    steps = 0
    next_tick = time.perf_counter() + period
    while len(latency) < calls:
        if period:
            delay = next_tick - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            next_tick += period
        obs, r, terminated, truncated, _ = env.step(a)
        steps += 1
        if terminated or steps >= env.max_steps:
            t = time.perf_counter_ns()
            if terminated:
                agent.last_action(r)
            else:
                agent.next_action(r, obs)
            obs, _ = env.reset()
            a = agent.first_action(obs)
            latency.append(time.perf_counter_ns() - t)
            steps = 0
            continue
        t = time.perf_counter_ns()
        a = agent.next_action(r, obs)
        latency.append(time.perf_counter_ns() - t)
    stats = agent.stats()
    assert agent.health()["ok"]
    return percentiles(latency), stats


def noise_floor(calls):
    """The same timing around a Python call into the module that does no work in C++."""
    env = rtmba.make_env("mcar")
    latency = []
    for _ in range(calls):
        t = time.perf_counter_ns()
        env.num_actions
        latency.append(time.perf_counter_ns() - t)
    return percentiles(latency)


def cpp_figures(binary):
    out = subprocess.run([binary, "--benchmark_filter=BM_ThreadedAct/calls:(100000/hz:0|2000/hz:100)"
                          "/planners:1/priority:1", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    return {b["name"]: b for b in json.loads(out)["benchmarks"]}


def row(name, p):
    return (f"| {name} | {int(p['calls'])} | {p['p50_us']:.2f} us | {p['p99_us']:.2f} us | "
            f"{p['p999_us']:.2f} us | {p['max_us']:.2f} us |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=100000, help="unpaced calls")
    ap.add_argument("--paced-calls", type=int, default=2000, help="calls at 100 Hz")
    ap.add_argument("--cpp", help="bench_agent_latency, to print the C++ figures beside")
    args = ap.parse_args()
    print(f"rtmba {rtmba.__version__}; {os.cpu_count()} CPUs; load average "
          f"{', '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print("| from | calls | p50 | p99 | p99.9 | max |\n|---|---:|---:|---:|---:|---:|")
    unpaced, stats = drive(args.calls, 0)
    print(row("Python next_action, unpaced", unpaced), flush=True)
    paced, _ = drive(args.paced_calls, 100)
    print(row("Python next_action, paced at 100 Hz", paced), flush=True)
    print(row("Python noise floor (a property read, no C++ work)", noise_floor(args.calls)),
          flush=True)
    if args.cpp:
        for name, b in cpp_figures(args.cpp).items():
            print(row(f"C++ {name.replace('/iterations:1', '')}", {k: b[k] for k in
                                       ["calls", "p50_us", "p99_us", "p999_us", "max_us"]}))
    print(f"(unpaced run: {stats['plan_steps']:.0f} plan steps, {stats['model_versions']:.0f} "
          f"model versions in the background)")


if __name__ == "__main__":
    main()
