#!/usr/bin/env python3
"""The summary of benchmarks/features/study.sh: for each arm (joints J, 2J features), each seed's
goal rate and mean steps over episodes 21-30, against the heuristic controller's mean steps over
its 30 episodes, with the issue's targets (goal rate >= 80 %, steps <= 2x the heuristic's).

    summary.py DIR   (DIR holds <J>_<seed>.tsv and heuristic_<J>.tsv from features_arm_study)
"""
import glob
import os
import re
import sys


def read(path):
    rows, notes = [], []
    with open(path) as f:
        for line in f:
            if line.startswith("#"):
                notes.append(line[1:].strip())
                continue
            p = line.split("\t")
            rows.append({"episode": int(p[3]), "steps": int(p[4]), "goal": p[5] == "1",
                         "cells": float(p[6]), "rss": float(p[7])})
    return rows, notes


def main(d):
    runs = {}
    for path in glob.glob(os.path.join(d, "*_*.tsv")):
        m = re.match(r"(\d+)_(\d+)\.tsv$", os.path.basename(path))
        if m:
            runs.setdefault(int(m.group(1)), {})[int(m.group(2))] = read(path)
    print("# Learning at 6, 10 and 14 features: the planar arm\n")
    print("Command: `benchmarks/features/study.sh` (features_arm_study --mode threaded --hz 20, "
          "TexploreOptions::many_features(), 30 episodes per seed, one run at a time; the "
          "heuristic: --mode heuristic, 30 episodes). Episodes 21-30 are the last ten.\n")
    print("| joints | features | actions | seed | goal rate, ep. 21-30 | mean steps, ep. 21-30 "
          "| heuristic mean steps | ratio | cells held at the end | RSS at the end (MB) "
          "| targets met |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    loads = []
    for j in sorted(runs):
        h, _ = read(os.path.join(d, f"heuristic_{j}.tsv"))
        h_steps = sum(r["steps"] for r in h) / len(h)
        for s in sorted(runs[j]):
            rows, notes = runs[j][s]
            last = [r for r in rows if 20 <= r["episode"] < 30]
            if not last:
                print(f"| {j} | {2 * j} | {2 * j + 1} | {s} | (unfinished: {len(rows)} "
                      "episodes) | | | | | | |")
                continue
            rate = sum(r["goal"] for r in last) / len(last)
            steps = sum(r["steps"] for r in last) / len(last)
            ok = rate >= 0.8 and steps <= 2 * h_steps
            print(f"| {j} | {2 * j} | {2 * j + 1} | {s} | {100 * rate:.0f} % | {steps:.1f} "
                  f"| {h_steps:.1f} | {steps / h_steps:.2f} | {rows[-1]['cells']:.0f} "
                  f"| {rows[-1]['rss']:.1f} | {'yes' if ok else 'no'} |")
            loads += [f"{j} joints, seed {s}: {n}" for n in notes if n.startswith("uptime")]
    print("\nLoad (uptime before and after each run; 2 cores shared with other engineers' "
          "builds and studies):\n")
    for l in loads:
        print(f"- {l}")


if __name__ == "__main__":
    main(sys.argv[1])
