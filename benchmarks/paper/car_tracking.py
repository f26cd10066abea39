#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Summarizes how soon a car controller tracks its target velocity, from `rtmba run --trace` files.

An episode *tracks* the target if, over its last --last-seconds seconds (at the control rate the
trace's config gives; 20 Hz: the last 100 steps), the velocity stays within --tolerance m/s of the
target (state [target, velocity, throttle, brake]; the velocity after each step). Per series and
trial it reports the first tracking episode, the first from which every later episode tracks, and
the worst error over the last seconds of each episode; the paper's physical car (Hester, Quinlan &
Stone, ICRA 2012, section IV-B) tracked 5 m/s after 18 episodes.
"""

import argparse
import glob
import json
import os
import re


def episodes_of(path):
    """Per episode index, the list of (target, velocity) after each step, in order."""
    steps = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            s = json.loads(line)
            steps.setdefault(s["episode"], []).append((s["next_state"][0], s["next_state"][1]))
    return [steps[e] for e in sorted(steps)]


def control_hz(trace_path):
    """The control rate from the run's config line (the .jsonl beside the trace)."""
    out = trace_path.replace(".trace.jsonl", ".jsonl")
    with open(out, encoding="utf-8") as f:
        config = json.loads(f.readline())
    return float(config["settings"]["env"]["control_hz"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--series", action="append", required=True, metavar="LABEL=GLOB")
    ap.add_argument("--out", required=True, help="Markdown summary to write")
    ap.add_argument("--tolerance", type=float, default=0.5, help="m/s")
    ap.add_argument("--last-seconds", type=float, default=5.0)
    args = ap.parse_args()
    lines = [
        "# Episodes until the velocity is tracked",
        "",
        f"An episode tracks the target when its last {args.last_seconds:g} s stay within "
        f"{args.tolerance:g} m/s of it. Episodes count from 1. Produced by "
        "`benchmarks/paper/car_tracking.py` from the traces beside this file.",
        "",
        "| series | trial | first tracking episode | tracking from episode on | episodes | "
        "worst error over the last seconds, per episode (m/s) |",
        "|---|---|---|---|---|---|",
    ]
    for spec in args.series:
        label, pattern = spec.rsplit("=", 1)
        files = sorted(glob.glob(pattern))
        if not files:
            raise SystemExit(f"car_tracking.py: no files match {pattern!r}")
        firsts = []
        for path in files:
            window = int(round(args.last_seconds * control_hz(path)))
            errors = [max(abs(v - t) for t, v in ep[-window:]) for ep in episodes_of(path)]
            tracked = [e <= args.tolerance for e in errors]
            first = next((i + 1 for i, ok in enumerate(tracked) if ok), None)
            stays = next((i + 1 for i in range(len(tracked)) if all(tracked[i:])), None)
            firsts.append(first)
            match = re.search(r"\.t(\d+)\.trace\.jsonl$", path)
            trial = match.group(1) if match else os.path.basename(path)
            lines.append(
                f"| {label} | {trial} | {first if first else 'none'} | "
                f"{stays if stays else 'none'} | {len(errors)} | "
                + ", ".join(f"{e:.2f}" for e in errors)
                + " |"
            )
        reached = sorted(f for f in firsts if f is not None)
        if reached:
            median = reached[len(reached) // 2] if len(reached) % 2 else (
                reached[len(reached) // 2 - 1] + reached[len(reached) // 2]) / 2
            lines.append(f"| {label} | median of {len(reached)} of {len(firsts)} trials | "
                         f"{median:g} | | | |")
    with open(args.out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
