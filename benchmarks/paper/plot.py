#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Plots the paper's figures from `rtmba run` JSON lines (Hester, Quinlan & Stone, ICRA 2012).

Each --series LABEL=GLOB names one curve (split at the last "="): every file matching GLOB is read, and every
(file, trial) pair in it counts as one trial. Each trial's return is smoothed with a trailing
sliding window of --window episodes (the paper: 4 for Mountain Car, 50 for the random-velocity
car); the curve is the mean over the trials that have that episode, the shaded band its 95 %
confidence interval (Student's t over the trials; paperstats.py). With --x time the x-axis is the
cumulative wall time (averaged over trials) on a log scale, as in the paper's mcar-time figure.

Besides the PNG it writes <png without .png>.summary.md and .episodes.csv (paperstats.py): per
series, the trials, episodes, mean return with its 95 % CI and steps of episodes 1-5 and of the
last 5, first-episode and total wall time; the --compare / --compare-windows Welch t-tests with
their p-values, trials and exact episodes; where the data came from (the commit and dirty flag
recorded by the runs: the rtmba binary's config line, else the provenance.json that
benchmarks/paper/lib.sh writes beside them); and, with --first-episode-bound PREFIX=SECONDS, each
series whose label starts with PREFIX against a first-episode wall time of SECONDS (the paper's
claim for RTMBA on Mountain Car: 20 s).

Run with a python3 that has matplotlib and scipy (Debian's /usr/bin/python3 on this machine).
"""

import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paperstats  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    paperstats.add_arguments(ap)
    ap.add_argument("--out", required=True, help="PNG to write")
    ap.add_argument("--x", choices=["episode", "time"], default="episode")
    ap.add_argument("--xmax", type=float, default=None, help="last episode to show (x=episode)")
    ap.add_argument("--ylabel", default="Average reward per episode")
    ap.add_argument("--note", default="", help="extra text under the title")
    ap.add_argument("--zoom", default=None, metavar="XMAX,YMIN",
                    help="add a second panel: episodes 1..XMAX, rewards YMIN..max (x=episode)")
    args = ap.parse_args()
    summary = os.path.splitext(args.out)[0] + ".summary.md"
    (series, rows, *_), csv_path = paperstats.write_outputs(args, summary, "plot.py")

    zoom = None
    if args.zoom:
        zx, zy = args.zoom.split(",")
        zoom = (float(zx), float(zy))
        fig, (ax, zax) = plt.subplots(1, 2, figsize=(14, 5.5), dpi=100,
                                      gridspec_kw={"width_ratios": [3, 2]})
    else:
        fig, ax = plt.subplots(figsize=(11, 5.5), dpi=100)
        zax = None
    styles = ["-", "--", "-.", ":"]
    zoom_top = zoom[1] + 1 if zoom else None
    for i, (label, trials) in enumerate(series):
        ret = paperstats.per_episode(trials, "return", args.window)
        y = [m for _, m, _, _ in ret]
        lo = [a for _, _, a, _ in ret]
        hi = [b for _, _, _, b in ret]
        n = len(trials)
        legend = f"{label} ({n} trial{'s' if n != 1 else ''})"
        if args.x == "episode":
            x = list(range(1, len(y) + 1))
            if args.xmax is not None:
                keep = [j for j, xv in enumerate(x) if xv <= args.xmax]
                x, y = [x[j] for j in keep], [y[j] for j in keep]
                lo, hi = [lo[j] for j in keep], [hi[j] for j in keep]
        else:
            wall = paperstats.per_episode(trials, "wall_seconds", cumulative=True)
            x = [m for _, m, _, _ in wall]
        style = styles[(i // 10) % len(styles)]
        marker = "o" if len(x) <= 60 else None
        (line,) = ax.plot(x, y, style, label=legend, linewidth=1.6, marker=marker, markersize=3)
        if n > 1:
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.12, linewidth=0)
        if zax is not None:
            zk = [j for j, xv in enumerate(x) if xv <= zoom[0]]
            zoom_top = max([zoom_top] + [y[j] for j in zk])
            zax.plot([x[j] for j in zk], [y[j] for j in zk], style, color=line.get_color(),
                     linewidth=1.6, marker="o", markersize=3)
            if n > 1:
                zax.fill_between([x[j] for j in zk], [lo[j] for j in zk], [hi[j] for j in zk],
                                 color=line.get_color(), alpha=0.12, linewidth=0)

    if args.x == "time":
        ax.set_xscale("log")
        ax.set_xlabel("Cumulative wall-clock time (s, log scale)")
    else:
        ax.set_xlabel("Episode")
    ax.set_ylabel(args.ylabel)
    sub = f"mean over trials, {args.window}-episode trailing window"
    if any(r["trials"] > 1 for r in rows):
        sub += ", band = 95 % CI over trials (Student's t)"
    if args.note:
        sub += "\n" + args.note
    ax.set_title(f"{args.title}\n{sub}", fontsize=11)
    ax.grid(True, alpha=0.3, which="both")
    if zax is not None:
        # the curves set the zoom's top (the CI bands may reach above them)
        zax.set_ylim(bottom=zoom[1], top=zoom_top + 0.05 * (zoom_top - zoom[1]))
        zax.set_xlabel("Episode")
        zax.set_ylabel(args.ylabel)
        zax.set_title(f"zoom: episodes 1-{zoom[0]:g}, reward >= {zoom[1]:g}", fontsize=11)
        zax.grid(True, alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()
    # four entries a row, two when one is too long for a quarter of the figure's width
    per_row = 4 if max((len(x) for x in labels), default=0) <= 50 else 2
    fig.legend(handles, labels, fontsize=9, loc="lower center",
               ncol=min(per_row, len(series)), frameon=False)
    rows_of_legend = (len(series) + per_row - 1) // per_row
    fig.tight_layout(rect=(0, 0.045 * rows_of_legend + 0.02, 1, 1))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    fig.savefig(args.out)
    print(f"wrote {args.out}, {summary} and {csv_path}")
    with open(summary, encoding="utf-8") as f:
        sys.stdout.write(f.read())


if __name__ == "__main__":
    main()
