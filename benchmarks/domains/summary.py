#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""The domain suite's summary (benchmarks/domains/suite.sh), from `rtmba run` JSON lines
RUNS/<domain>/<family>.t<k>.jsonl, with the statistics of benchmarks/paper/paperstats.py (95 %
confidence intervals from Student's t over the trials, Welch's t-tests):

  summary.py table --runs RUNS --out SUMMARY.md --windows 1-2,3-5 [--envs A,B] [--families F,G]
      [--figures DIR] [--setting TEXT]
    per domain and family: trials, episodes, the mean return over each window (the per-trial
    mean over the window's episodes, averaged over the trials, with its 95 % CI; "-" where a
    family ran fewer episodes), the episodes to the domain's threshold (domains.tsv: the first
    episode of a trial whose return reaches it; the trials that did and the median over them)
    and the wall time per episode. Writes SUMMARY.md and SUMMARY.csv beside it, and with
    --figures one figure per domain, DIR/<domain>.png (benchmarks/paper/plot.py, which also
    writes its DIR/<domain>.summary.md and .episodes.csv).

  summary.py ordering --runs RUNS --out ORDERING.md --windows 1-10,11-50,51-100 [...]
    per domain the same table, then Welch's t-tests (paperstats.compare) of each pair of the
    families, in the order given (the first against the later ones), over all the episodes every
    trial has and over each window: the reference's ordering (TEXPLORE ahead of R-Max ahead of
    Q-learning) shown or not.
"""

import argparse
import csv
import math
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "paper")
sys.path.insert(0, PAPER)
import paperstats  # noqa: E402

FAMILIES = ("qlearner", "dyna", "rmax", "modelbased", "texplore_seq", "texplore_threaded")


def label(family, config):
    """The family's label, with its budget read from the run's config line."""
    config = config or {}
    if family == "texplore_seq":
        return f"TEXPLORE sequential ({config.get('rollouts', '?')} rollouts/step)"
    if family == "texplore_threaded":
        return f"TEXPLORE threaded (RTMBA, {config.get('actrate', '?'):g} Hz)"
    return {"qlearner": "Q-learning", "dyna": f"Dyna (k={config.get('k', '?')})",
            "rmax": "R-Max", "modelbased": "Model-based (forest + VI)"}.get(family, family)


def read_domains_table():
    """{domain: (threshold or None, what it means)} from domains.tsv."""
    out = {}
    with open(os.path.join(HERE, "domains.tsv"), encoding="utf-8") as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            cols = line.rstrip("\n").split("\t")
            thr = None if cols[2] == "-" else float(cols[2])
            out[cols[0]] = (thr, cols[4] if len(cols) > 4 else "")
    return out


def parse_windows(spec):
    out = []
    for part in spec.split(","):
        first, last = (int(x) for x in part.split("-"))
        if not 1 <= first <= last:
            raise SystemExit(f"--windows: '{part}' is not FIRST-LAST with 1 <= FIRST <= LAST")
        out.append((first, last))
    return out


def load_series(runs, domain, family):
    """(label, config, trials) of RUNS/domain/family.t*.jsonl, or None if there are none."""
    pattern = os.path.join(runs, domain, f"{family}.t*.jsonl")
    if not paperstats.series_files(pattern):
        return None
    configs, trials = paperstats.read_trials(pattern)
    trials = [t for t in trials if t]
    if not trials:
        return None
    config = next((c for _, c in configs if c), None)
    return label(family, config), config, trials, pattern


def episodes_to(trials, threshold):
    """Per trial, the first episode (from 1) whose return is >= threshold, or None."""
    out = []
    for t in trials:
        out.append(next((i + 1 for i, r in enumerate(t) if r["return"] >= threshold), None))
    return out


def fmt_mci(m, lo, hi):
    if math.isnan(m):
        return "-"
    if math.isnan(lo):
        return f"{m:.1f}"
    return f"{m:.1f} [{lo:.1f}, {hi:.1f}]"


def rows_of(runs, domain, families, windows, threshold):
    rows = []
    for fam in families:
        s = load_series(runs, domain, fam)
        if s is None:
            continue
        lab, config, trials, pattern = s
        n_ep = min(len(t) for t in trials)
        cells = []
        for first, last in windows:
            if last > n_ep:
                cells.append((float("nan"),) * 3)
            else:
                m, lo, hi, _ = paperstats.mean_ci(paperstats.episode_means(trials, first, last))
                cells.append((m, lo, hi))
        reach = episodes_to(trials, threshold) if threshold is not None else None
        wall = paperstats.mean([r["wall_seconds"] for t in trials for r in t[:n_ep]])
        max_steps = ((config or {}).get("settings", {}).get("env", {}) or {}).get("max_steps")
        rows.append({"family": fam, "label": lab, "trials": len(trials), "episodes": n_ep,
                     "cells": cells, "reach": reach, "wall": wall, "trial_sets": trials,
                     "pattern": pattern, "max_steps": max_steps, "config": config})
    return rows


def fmt_reach(reach):
    if reach is None:
        return "-"
    hit = [e for e in reach if e is not None]
    if not hit:
        return f"0/{len(reach)} trials"
    return (f"{len(hit)}/{len(reach)} trials, median {statistics.median(hit):g}"
            f" (range {min(hit)}-{max(hit)})")


def write_domain_table(f, rows, windows, threshold, means):
    heads = [f"return ep {a}-{b}" for a, b in windows]
    f.write("| family | trials | episodes | " + " | ".join(heads) +
            " | episodes to threshold | wall s per episode |\n")
    f.write("|---|---:|---:|" + "---:|" * len(heads) + "---|---:|\n")
    for r in rows:
        cells = " | ".join(fmt_mci(*c) for c in r["cells"])
        f.write(f"| {r['label']} | {r['trials']} | {r['episodes']} | {cells} | "
                f"{fmt_reach(r['reach'])} | {r['wall']:.3g} |\n")
    f.write("\n")
    if threshold is not None:
        f.write(f"Threshold: return >= {threshold:g} ({means}).\n\n")


def csv_rows(domain, rows, windows, threshold):
    for r in rows:
        for (first, last), (m, lo, hi) in zip(windows, r["cells"]):
            hit = [e for e in (r["reach"] or []) if e is not None]
            yield [domain, r["family"], r["label"], r["trials"], r["episodes"], f"{first}-{last}",
                   "" if math.isnan(m) else f"{m:.6g}", "" if math.isnan(lo) else f"{lo:.6g}",
                   "" if math.isnan(hi) else f"{hi:.6g}",
                   "" if threshold is None else f"{threshold:g}",
                   "" if r["reach"] is None else len(hit),
                   "" if not hit else f"{statistics.median(hit):g}"]


def plot(name, rows, figures, episodes_window, title):
    """DIR/<name>.png by benchmarks/paper/plot.py (its summary and CSV beside it)."""
    os.makedirs(figures, exist_ok=True)
    cmd = [sys.executable, os.path.join(PAPER, "plot.py"), "--out",
           os.path.join(figures, f"{name}.png"), "--window", str(episodes_window),
           "--title", title]
    for r in rows:
        cmd += ["--series", f"{r['label']}={r['pattern']}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def header(f, title, args):
    commit, dirty = paperstats.git_state()
    f.write(f"# {title}\n\n")
    f.write(f"Setting: {args.setting}. Written by benchmarks/domains/summary.py at "
            f"{paperstats.describe_commit(commit, dirty)}.\n\n")
    f.write("Returns: per trial the mean return over the window's episodes (counted from 1), "
            "then the mean over the trials with its 95 % confidence interval (Student's t; "
            "n/a with 1 trial); \"-\" where the family ran fewer episodes.\n\n")


def domains_of(args):
    if args.envs:
        return args.envs.split(",")
    return sorted(d for d in os.listdir(args.runs) if os.path.isdir(os.path.join(args.runs, d)))


def cmd_table(args):
    windows = parse_windows(args.windows)
    table = read_domains_table()
    families = args.families.split(",") if args.families else list(FAMILIES)
    csv_path = os.path.splitext(args.out)[0] + ".csv"
    missing = []
    with open(args.out, "w", encoding="utf-8") as f, \
            open(csv_path, "w", encoding="utf-8", newline="") as c:
        w = csv.writer(c)
        w.writerow(["domain", "family", "label", "trials", "episodes", "window", "mean_return",
                    "ci95_low", "ci95_high", "threshold", "trials_reaching_threshold",
                    "median_episodes_to_threshold"])
        header(f, "Domain suite: every learning family on every domain", args)
        for d in domains_of(args):
            threshold, means = table.get(d, (None, ""))
            rows = rows_of(args.runs, d, families, windows, threshold)
            if not rows:
                missing.append(d)
                continue
            data = paperstats.data_provenance(rows[0]["pattern"], [(rows[0]["pattern"],
                                                                    rows[0]["config"])])
            cap = rows[0]["max_steps"]
            f.write(f"## {d}\n\n")
            if args.figures:
                plot(d, rows, args.figures, max(1, min(r["episodes"] for r in rows) // 20),
                     f"{d}: return per episode, every learning family (domain suite)")
                rel = os.path.relpath(os.path.join(args.figures, f"{d}.png"),
                                      os.path.dirname(os.path.abspath(args.out)))
                f.write(f"![{d}]({rel})\n\n")
            f.write(f"Episodes end in a terminal state or after {cap} steps. Data: {data}.\n\n")
            write_domain_table(f, rows, windows, threshold, means)
            w.writerows(csv_rows(d, rows, windows, threshold))
        if missing:
            f.write(f"No runs for: {', '.join(missing)}.\n")
    print(f"wrote {args.out} and {csv_path}")


def cmd_ordering(args):
    windows = parse_windows(args.windows)
    table = read_domains_table()
    families = args.families.split(",")
    with open(args.out, "w", encoding="utf-8") as f:
        header(f, "Result ordering: TEXPLORE against R-Max and Q-learning", args)
        f.write("Tests: Welch's t-test (scipy.stats.ttest_ind, equal_var=False; "
                "benchmarks/paper/paperstats.py) of the per-trial mean return over the "
                "episodes given, two-sided.\n\n")
        f.write("TEXPLORE here is sequential: each step updates the forest, then runs a fixed "
                "number of UCT rollouts (reproducible from the seed, independent of the "
                "machine's load). The reference runner's TEXPLORE is threaded: parallel UCT "
                "at its default --actrate of 10 Hz (0.1 s of planning per step in the world's "
                "wall time), random forests of 5 trees, episodes capped at 1000 steps, 1000 "
                "episodes per run.\n\n")
        for d in domains_of(args):
            threshold, means = table.get(d, (None, ""))
            rows = rows_of(args.runs, d, families, windows, threshold)
            f.write(f"## {d}\n\n")
            if len(rows) < 2:
                f.write("Not run (fewer than two families have runs).\n\n")
                continue
            if args.figures:
                plot(d + ".ordering", rows, args.figures, 5,
                     f"{d}: TEXPLORE against R-Max and Q-learning")
                rel = os.path.relpath(os.path.join(args.figures, f"{d}.ordering.png"),
                                      os.path.dirname(os.path.abspath(args.out)))
                f.write(f"![{d}]({rel})\n\n")
            data = paperstats.data_provenance(rows[0]["pattern"], [(rows[0]["pattern"],
                                                                    rows[0]["config"])])
            f.write(f"Episodes end in a terminal state or after {rows[0]['max_steps']} steps. "
                    f"Data: {data}.\n\n")
            write_domain_table(f, rows, windows, threshold, means)
            n_ep = min(r["episodes"] for r in rows)
            comparisons = []
            for i, a in enumerate(rows):
                for b in rows[i + 1:]:
                    for first, last in [(1, n_ep)] + [w for w in windows if w[1] <= n_ep]:
                        comparisons.append(paperstats.compare(a["label"], a["trial_sets"],
                                                              b["label"], b["trial_sets"],
                                                              first, last))
            paperstats.write_comparisons(f, comparisons, "Welch df", "")
            f.write("\n")
            order = sorted(rows, key=lambda r: -paperstats.mean(
                paperstats.episode_means(r["trial_sets"], 1, n_ep)))
            f.write("Ordering by mean return over episodes 1-" f"{n_ep}: " +
                    " > ".join(r["label"] for r in order) + ".\n\n")
    print(f"wrote {args.out}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("table", "ordering"):
        p = sub.add_parser(name)
        p.add_argument("--runs", required=True)
        p.add_argument("--out", required=True)
        p.add_argument("--windows", required=True)
        p.add_argument("--envs", default="")
        p.add_argument("--families", default="" if name == "table" else
                       "texplore_seq,rmax,qlearner")
        p.add_argument("--figures", default="")
        p.add_argument("--setting", default="not given")
    args = ap.parse_args()
    (cmd_table if args.cmd == "table" else cmd_ordering)(args)


if __name__ == "__main__":
    main()
