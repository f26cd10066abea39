#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""The summary of benchmarks/delayed/mcar_delay.sh: per agent (RUNS/uct*.jsonl, RUNS/delayed*.jsonl,
`rtmba run` JSON lines: one file of all the trials, or one per seed) the trials, the mean return over episodes 1-10, 11-LAST and 1-LAST (per
trial the mean over the window, then the mean over the trials with its 95 % confidence interval),
and Welch's t-test of delayed UCT against plain UCT on each window, with the statistics of
benchmarks/paper/paperstats.py. The title and command name the delay the runs' config lines
record: Mountain Car's `--delay` variant or the readings' `--obs-delay`.

  summary.py --runs RUNS --out SUMMARY.md [--last 50] [--note TEXT]
"""

import argparse
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "paper"))
import paperstats  # noqa: E402

AGENTS = (("delayed", "delayed UCT, --history 2"), ("uct", "UCT"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--last", type=int, default=50)
    ap.add_argument("--note", default="", help="a sentence added under the protocol")
    args = ap.parse_args()
    trials = {}
    configs = {}
    for key, _ in AGENTS:
        cfgs, ts = paperstats.read_trials(os.path.join(args.runs, key + "*.jsonl"))
        trials[key] = [t for t in ts if len(t) >= args.last]
        configs[key] = cfgs[0][1]
        if not trials[key]:
            raise SystemExit(f"{key}: no trial has {args.last} episodes")
    windows = [(1, 10), (11, args.last), (1, args.last)] if args.last > 10 else [(1, args.last)]
    c = configs["delayed"]
    if c.get("obs_delay", 0):
        option = f"--obs-delay {c['obs_delay']}"
        title = f"Mountain Car with its readings {c['obs_delay']} steps late ({option})"
    else:
        option = f"--delay {c.get('delay', 2)}"
        title = f"Mountain Car's delay variant ({option})"
    lines = [f"# {title}: delayed UCT against UCT", ""]
    lines.append(
        f"`rtmba run --agent texplore --env mcar {option} --rollouts {c['rollouts']} "
        f"--max-depth {c['max_depth']} --episodes {c['episodes']} --seed {c['seed']}` with "
        "`--planner delayed-uct --history 2` and with `--planner uct` (stochastic Mountain Car, "
        "the forest, sequential UCT at an iteration budget); regenerate with "
        f"`{'FAULT=obs-delay ' if c.get('obs_delay', 0) else ''}benchmarks/delayed/mcar_delay.sh` "
        "(environment TRIALS, EPISODES, ROLLOUTS, MAX_DEPTH, SEED).")
    if args.note:
        lines += ["", args.note]
    lines.append("")
    lines.append("Mean return per episode (per trial over the window, then over the trials; "
                 "95 % CI from Student's t):")
    lines.append("")
    lines.append("| agent | trials | " + " | ".join(f"episodes {a}-{b}" for a, b in windows) + " |")
    lines.append("|---|---|" + "---|" * len(windows))
    for key, label in AGENTS:
        cells = []
        for a, b in windows:
            m, lo, hi, n = paperstats.mean_ci(paperstats.episode_means(trials[key], a, b))
            cells.append(f"{m:.1f} [{lo:.1f}, {hi:.1f}]")
        lines.append(f"| {label} | {len(trials[key])} | " + " | ".join(cells) + " |")
    lines.append("")
    lines.append("Welch's t-test, delayed UCT against UCT (mean return per episode):")
    lines.append("")
    lines.append("| episodes | delayed UCT | UCT | t | df | p |")
    lines.append("|---|---|---|---|---|---|")
    for a, b in windows:
        r = paperstats.compare("delayed", trials["delayed"], "uct", trials["uct"], a, b)
        lines.append(f"| {r['first']}-{r['last']} | {r['mean_a']:.1f} | {r['mean_b']:.1f} | "
                     f"{r['t']:.2f} | {r['df']:.1f} | {r['p']:.3g} |")
    lines.append("")
    with open(args.out, "w") as f:
        f.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
