#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Plots the paper's figures from `rtmba run` JSON lines (Hester, Quinlan & Stone, ICRA 2012).

Each --series LABEL=GLOB names one curve (split at the last "="): every file matching GLOB is read, and every
(file, trial) pair in it counts as one trial. Per episode index the return is averaged over the
trials that have that episode, then smoothed with a trailing sliding window of --window episodes
(the paper: 4 for Mountain Car, 50 for the random-velocity car). With --x time the x-axis is the
cumulative wall time (averaged over trials) on a log scale, as in the paper's mcar-time figure.

Besides the PNG it writes <png without .png>.summary.md: per series, the trials, episodes, mean
return and steps of episodes 1-5 and of the last 5, first-episode and total wall time; where the
data came from (the commit and dirty flag recorded by the runs: the rtmba binary's config line,
else the provenance.json that benchmarks/paper/lib.sh writes beside them); and, with
--first-episode-bound PREFIX=SECONDS, each series whose label starts with PREFIX against a
first-episode wall time of SECONDS (the paper's claim for RTMBA on Mountain Car: 20 s).

Run with a python3 that has matplotlib (Debian's /usr/bin/python3 on this machine).
"""

import argparse
import glob
import json
import math
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def read_trials(pattern):
    """Returns (config, trials): trials is a list of episode-record lists, sorted by episode."""
    files = sorted(glob.glob(pattern))
    if not files:
        raise SystemExit(f"plot.py: no files match {pattern!r}")
    config = None
    trials = []
    for path in files:
        per_trial = {}
        with open(path, encoding="utf-8") as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                rec = json.loads(line)
                if rec.get("type") == "config":
                    config = config or rec
                elif rec.get("type") == "episode":
                    per_trial.setdefault(rec["trial"], []).append(rec)
        for key in sorted(per_trial):
            trials.append(sorted(per_trial[key], key=lambda r: r["episode"]))
    return config, trials


REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def repo_relative(path):
    """`path` relative to the repository root if it lies inside it, else absolute."""
    path = os.path.abspath(path)
    rel = os.path.relpath(path, REPO_ROOT)
    return path if rel.startswith("..") else rel


def git_state():
    """(commit, dirty) of the repository now; dirty ignores benchmarks/paper/results/."""
    try:
        commit = subprocess.run(["git", "-C", REPO_ROOT, "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True).stdout.strip()
        status = subprocess.run(["git", "-C", REPO_ROOT, "status", "--porcelain", "--", ".",
                                 ":(exclude)benchmarks/paper/results"], check=True,
                                capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown", True
    return commit, status != ""


def data_provenance(pattern, config):
    """Where the runs matching `pattern` came from, as a phrase: the commit and dirty flag the
    rtmba binary put in its config line, else those of the provenance.json beside the files."""
    if config and "commit" in config:
        return describe_commit(config["commit"], config.get("dirty", True)) + " (rtmba binary)"
    path = os.path.join(os.path.dirname(os.path.abspath(pattern)), "provenance.json")
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            prov = json.load(f)
        return (describe_commit(prov.get("commit", "unknown"), prov.get("dirty", True)) +
                f" (repository when {prov.get('script', 'the script')} ran, {prov.get('date', '?')})")
    return "not recorded (these runs predate provenance recording)"


def describe_commit(commit, dirty):
    return f"commit {commit}, {'dirty tree (uncommitted changes)' if dirty else 'clean tree'}"


def mean_over_trials(trials, field, cumulative=False):
    """Per episode index: (mean, standard error, n) over the trials that have that episode."""
    n_ep = max(len(t) for t in trials)
    out = []
    for e in range(n_ep):
        vals = []
        for t in trials:
            if e < len(t):
                if cumulative:
                    vals.append(sum(r[field] for r in t[: e + 1]))
                else:
                    vals.append(t[e][field])
        m = sum(vals) / len(vals)
        se = 0.0
        if len(vals) > 1:
            var = sum((v - m) ** 2 for v in vals) / (len(vals) - 1)
            se = math.sqrt(var / len(vals))
        out.append((m, se, len(vals)))
    return out


def trailing_window(values, w):
    out = []
    for i in range(len(values)):
        lo = max(0, i - w + 1)
        chunk = values[lo : i + 1]
        out.append(sum(chunk) / len(chunk))
    return out


def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")


def summarize(label, trials):
    n_ep = min(len(t) for t in trials)
    k = min(5, n_ep)

    def avg(field, lo, hi):
        return mean([r[field] for t in trials for r in t[lo:hi]])

    per_trial = [mean([r["return"] for r in t[:n_ep]]) for t in trials]
    spread = (math.sqrt(sum((x - mean(per_trial)) ** 2 for x in per_trial) / (len(per_trial) - 1))
              if len(per_trial) > 1 else float("nan"))
    return {
        "label": label,
        "trials": len(trials),
        "episodes": n_ep,
        "ret_all": mean(per_trial),
        "ret_all_sd": spread,
        "misses_per_ep": mean([r.get("deadline_misses", 0) for t in trials for r in t[:n_ep]]),
        "ret_first5": avg("return", 0, k),
        "ret_last5": avg("return", n_ep - k, n_ep),
        "steps_first5": avg("steps", 0, k),
        "steps_last5": avg("steps", n_ep - k, n_ep),
        "wall_first": mean([t[0]["wall_seconds"] for t in trials]),
        "wall_first_max": max(t[0]["wall_seconds"] for t in trials),
        "wall_total": mean([sum(r["wall_seconds"] for r in t[:n_ep]) for t in trials]),
        "rollouts_per_step": mean(
            [t[n_ep - 1]["stats"]["planner.rollouts"] / sum(r["steps"] for r in t[:n_ep])
             for t in trials if "planner.rollouts" in t[n_ep - 1].get("stats", {})]
        ),
        "p99_act": mean(
            [r["act_latency"]["p99"] for t in trials for r in t[:n_ep] if "act_latency" in r]
        ),
    }


def write_summary(path, title, rows, args, data_dirs, provenance, bounds):
    commit, dirty = git_state()
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"# {title}\n\n")
        f.write("Generated by benchmarks/paper/plot.py from the JSON lines in "
                f"{', '.join(data_dirs)} "
                "(means over trials; episodes counted from 1; `last 5` = the last 5 episodes "
                "every trial has).\n\n")
        f.write(f"Summary written at {describe_commit(commit, dirty)}. Data: ")
        f.write("; ".join(f"{label}: {prov}" for label, prov in provenance)
                if len({prov for _, prov in provenance}) > 1 else provenance[0][1])
        f.write(".\n\n")
        f.write("| series | trials | episodes | return ep 1-5 | return last 5 | return, all "
                "episodes (mean, sd over trials) | deadline misses per episode | steps ep 1-5 | "
                "steps last 5 | wall s, episode 1 | wall s, all episodes | mean per-episode "
                "p99 act latency (s) | UCT rollouts per step (all episodes) |\n")
        f.write("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n")
        for r in rows:
            rps = "-" if math.isnan(r["rollouts_per_step"]) else f"{r['rollouts_per_step']:.0f}"
            sd = "-" if math.isnan(r["ret_all_sd"]) else f"{r['ret_all_sd']:.1f}"
            f.write(
                f"| {r['label']} | {r['trials']} | {r['episodes']} | {r['ret_first5']:.1f} | "
                f"{r['ret_last5']:.1f} | {r['ret_all']:.1f} ({sd}) | {r['misses_per_ep']:.1f} | "
                f"{r['steps_first5']:.1f} | {r['steps_last5']:.1f} | "
                f"{r['wall_first']:.2f} | {r['wall_total']:.1f} | {r['p99_act']:.2g} | "
                f"{rps} |\n"
            )
        for prefix, limit in bounds:
            f.write(f"\nFirst episode against the paper's {limit:g} s (series starting with "
                    f"\"{prefix}\"; mean and slowest trial):\n\n")
            f.write(f"| series | trials | wall s, episode 1 (mean) | slowest trial | within "
                    f"{limit:g} s |\n|---|---:|---:|---:|---|\n")
            matched = [r for r in rows if r["label"].startswith(prefix)]
            for r in matched:
                verdict = "yes" if r["wall_first_max"] <= limit else "**no**"
                f.write(f"| {r['label']} | {r['trials']} | {r['wall_first']:.2f} | "
                        f"{r['wall_first_max']:.2f} | {verdict} |\n")
            if not matched:
                f.write(f"| (no series starts with \"{prefix}\") | | | | |\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--series", action="append", required=True, metavar="LABEL=GLOB")
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--title", required=True)
    ap.add_argument("--window", type=int, default=4, help="sliding window in episodes")
    ap.add_argument("--x", choices=["episode", "time"], default="episode")
    ap.add_argument("--xmax", type=float, default=None, help="last episode to show (x=episode)")
    ap.add_argument("--ylabel", default="Average reward per episode")
    ap.add_argument("--note", default="", help="extra text under the title")
    ap.add_argument("--zoom", default=None, metavar="XMAX,YMIN",
                    help="add a second panel: episodes 1..XMAX, rewards YMIN..max (x=episode)")
    ap.add_argument("--first-episode-bound", action="append", default=[], metavar="PREFIX=SECONDS",
                    help="in the summary, compare the first-episode wall time of every series\n"
                         "whose label starts with PREFIX with SECONDS (e.g. RTMBA=20)")
    args = ap.parse_args()
    bounds = []
    for spec in args.first_episode_bound:
        if "=" not in spec:
            raise SystemExit(f"plot.py: --first-episode-bound wants PREFIX=SECONDS, got {spec!r}")
        prefix, limit = spec.rsplit("=", 1)
        bounds.append((prefix, float(limit)))

    zoom = None
    if args.zoom:
        zx, zy = args.zoom.split(",")
        zoom = (float(zx), float(zy))
        fig, (ax, zax) = plt.subplots(1, 2, figsize=(14, 5.5), dpi=100,
                                      gridspec_kw={"width_ratios": [3, 2]})
    else:
        fig, ax = plt.subplots(figsize=(11, 5.5), dpi=100)
        zax = None
    rows = []
    data_dirs = []
    provenance = []
    styles = ["-", "--", "-.", ":"]
    for i, spec in enumerate(args.series):
        if "=" not in spec:
            raise SystemExit(f"plot.py: --series wants LABEL=GLOB, got {spec!r}")
        label, pattern = spec.rsplit("=", 1)
        config, trials = read_trials(pattern)
        if not trials:
            raise SystemExit(f"plot.py: no episode records in {pattern!r}")
        rows.append(summarize(label, trials))
        data_dir = repo_relative(os.path.dirname(os.path.abspath(pattern))) + "/"
        if data_dir not in data_dirs:
            data_dirs.append(data_dir)
        provenance.append((label, data_provenance(pattern, config)))
        ret = mean_over_trials(trials, "return")
        y = trailing_window([m for m, _, _ in ret], args.window)
        se = trailing_window([s for _, s, _ in ret], args.window)
        n = len(trials)
        legend = f"{label} ({n} trial{'s' if n != 1 else ''})"
        if args.x == "episode":
            x = list(range(1, len(y) + 1))
            if args.xmax is not None:
                keep = [j for j, xv in enumerate(x) if xv <= args.xmax]
                x, y, se = [x[j] for j in keep], [y[j] for j in keep], [se[j] for j in keep]
        else:
            wall = mean_over_trials(trials, "wall_seconds", cumulative=True)
            x = [m for m, _, _ in wall]
        style = styles[(i // 10) % len(styles)]
        marker = "o" if len(x) <= 60 else None
        (line,) = ax.plot(x, y, style, label=legend, linewidth=1.6, marker=marker, markersize=3)
        if n > 1:
            ax.fill_between(x, [a - b for a, b in zip(y, se)], [a + b for a, b in zip(y, se)],
                            color=line.get_color(), alpha=0.12, linewidth=0)
        if zax is not None:
            zk = [j for j, xv in enumerate(x) if xv <= zoom[0]]
            zax.plot([x[j] for j in zk], [y[j] for j in zk], style, color=line.get_color(),
                     linewidth=1.6, marker="o", markersize=3)

    if args.x == "time":
        ax.set_xscale("log")
        ax.set_xlabel("Cumulative wall-clock time (s, log scale)")
    else:
        ax.set_xlabel("Episode")
    ax.set_ylabel(args.ylabel)
    sub = f"mean over trials, {args.window}-episode trailing window"
    if any(r["trials"] > 1 for r in rows):
        sub += ", band = ±1 s.e. over trials"
    if args.note:
        sub += "\n" + args.note
    ax.set_title(f"{args.title}\n{sub}", fontsize=11)
    ax.grid(True, alpha=0.3, which="both")
    if zax is not None:
        zax.set_ylim(bottom=zoom[1])
        zax.set_xlabel("Episode")
        zax.set_ylabel(args.ylabel)
        zax.set_title(f"zoom: episodes 1-{zoom[0]:g}, reward >= {zoom[1]:g}", fontsize=11)
        zax.grid(True, alpha=0.3)
        zax.set_ylim(top=max(zax.get_ylim()[1], zoom[1] + 1))
    fig.legend(*ax.get_legend_handles_labels(), fontsize=9, loc="lower center",
               ncol=min(4, len(args.series)), frameon=False)
    rows_of_legend = (len(args.series) + 3) // 4
    fig.tight_layout(rect=(0, 0.045 * rows_of_legend + 0.02, 1, 1))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out)
    summary = os.path.splitext(args.out)[0] + ".summary.md"
    write_summary(summary, args.title, rows, args, data_dirs, provenance, bounds)
    print(f"wrote {args.out} and {summary}")
    with open(summary, encoding="utf-8") as f:
        sys.stdout.write(f.read())


if __name__ == "__main__":
    main()
