#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Finds the car episodes a controller fails, and the pedal presses against the error in them,
from an `rtmba run --trace` file and a reference run of the same episodes (the PID's).

An episode *fails* if its return falls short of the reference's return on the same episode by
more than --cost (the same seed gives the same start and target velocities). A press is *against
the error* if it pushes the velocity further from the target: BRAKE_UP (action 3) while the
velocity is more than --margin m/s below the target, THROTTLE_UP (action 1) while it is more than
--margin above (state [target, velocity, ...]; the state the action was chosen in). Per failed
episode it prints the start and target velocities, the shortfall and both counts; then the
totals over the failed and over the other episodes (research/docs/car_study.md#the-failed-episodes).

  car_failures.py --trace RUN.trace.jsonl --reference PID.jsonl [--cost 1000] [--margin 0.5]

The run's episode records are read from the .jsonl beside the trace (RUN.jsonl); a trace may be
gzipped (RUN.trace.jsonl.gz, records still RUN.jsonl). Only the
episodes both runs have in full are compared (a run stopped by a signal marks its last one).
"""

import argparse
import gzip
import json

BRAKE_UP = 3
THROTTLE_UP = 1


def returns_of(path):
    """Per episode index, its return, from `rtmba run` JSON lines (complete episodes only)."""
    out = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            r = json.loads(line)
            if r.get("type") == "episode" and not r.get("stopped", False):
                out[r["episode"]] = r["return"]
    return out


def presses_against(steps, margin):
    """(BRAKE_UP presses below the target by more than margin, THROTTLE_UP presses above it)."""
    brake = throttle = 0
    for s in steps:
        target, velocity = s["state"][0], s["state"][1]
        if s["action"] == BRAKE_UP and velocity < target - margin:
            brake += 1
        elif s["action"] == THROTTLE_UP and velocity > target + margin:
            throttle += 1
    return brake, throttle


def failures(trace_path, run_returns, reference_returns, cost, margin):
    """(rows, totals): a row per failed episode (episode, start, target, shortfall, brake presses,
    throttle presses against the error); totals[kind] = [episodes, brake, throttle] for kind
    "failed" and "other", over the episodes the trace, the run and the reference all have."""
    steps = {}
    opener = gzip.open if trace_path.endswith(".gz") else open
    with opener(trace_path, "rt", encoding="utf-8") as f:
        for line in f:
            s = json.loads(line)
            steps.setdefault(s["episode"], []).append(s)
    rows = []
    totals = {"failed": [0, 0, 0], "other": [0, 0, 0]}
    for e in sorted(steps):
        if e not in run_returns or e not in reference_returns:
            continue
        ordered = sorted(steps[e], key=lambda s: s["step"])
        brake, throttle = presses_against(ordered, margin)
        shortfall = reference_returns[e] - run_returns[e]
        kind = "failed" if shortfall > cost else "other"
        t = totals[kind]
        t[0] += 1
        t[1] += brake
        t[2] += throttle
        if kind == "failed":
            first = ordered[0]["state"]
            rows.append((e, first[1], first[0], shortfall, brake, throttle))
    return rows, totals


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--trace", required=True, help="the run's --trace file (X.trace.jsonl)")
    ap.add_argument("--reference", required=True, help="the reference's episode records")
    ap.add_argument("--cost", type=float, default=1000.0,
                    help="an episode fails if it is more than this short of the reference")
    ap.add_argument("--margin", type=float, default=0.5,
                    help="m/s off the target beyond which a press against the error counts")
    args = ap.parse_args()
    if not args.cost >= 0 or not args.margin >= 0:
        raise SystemExit(f"--cost and --margin must be >= 0, got {args.cost} and {args.margin}")
    stem = args.trace.removesuffix(".gz")
    if not stem.endswith(".trace.jsonl"):
        raise SystemExit(f"--trace wants X.trace.jsonl or X.trace.jsonl.gz (the run's records are "
                         f"X.jsonl), got {args.trace!r}")
    run = returns_of(stem.removesuffix(".trace.jsonl") + ".jsonl")
    rows, totals = failures(args.trace, run, returns_of(args.reference), args.cost, args.margin)
    print("| episode | start (m/s) | target (m/s) | shortfall | BRAKE_UP below the target | "
          "THROTTLE_UP above it |\n|---:|---:|---:|---:|---:|---:|")
    for e, start, target, shortfall, brake, throttle in rows:
        print(f"| {e} | {start:g} | {target:g} | {shortfall:.0f} | {brake} | {throttle} |")
    print("\n| episodes | count | BRAKE_UP below the target (per episode) | THROTTLE_UP above it "
          "(per episode) |\n|---|---:|---:|---:|")
    for kind in ("failed", "other"):
        n, brake, throttle = totals[kind]
        per = (lambda x: f"{x} ({x / n:.2f})") if n else (lambda x: str(x))
        print(f"| {kind} | {n} | {per(brake)} | {per(throttle)} |")


if __name__ == "__main__":
    main()
