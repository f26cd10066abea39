#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""The statistics of the paper-figure summaries, as the paper reports them (Hester, Quinlan & Stone,
ICRA 2012, section V): per series and episode the mean return over trials with a 95 % confidence
interval (Student's t-distribution over the trials), and comparisons of two series by Welch's
t-test (scipy.stats.ttest_ind(equal_var=False)) over the per-trial mean return of an exact range
of episodes: the paper's RTMBA at 10/25/100 Hz against the sequential methods over episodes 1-5
(Mountain Car), and RTMBA against the PID per window of episodes (random-velocity car).

Needs scipy (Debian's python3-scipy), not matplotlib: plot.py draws the figures from these
numbers, and this module alone writes a figure's summary:

  paperstats.py --summary OUT.summary.md --title TITLE --series LABEL=GLOB ...
      [--compare "LABEL A|LABEL B|FIRST-LAST"] [--compare-windows "LABEL A|LABEL B|W"]
      [--paired-windows "LABEL A|LABEL B|W"] [--ratio-windows "LABEL A|LABEL B|W"] [--ratio-by-direction "LABEL A|LABEL B|REF|FIRST-LAST"]
      [--shortfalls "LABEL A|LABEL B|COST|W"]
      [--first-episode-bound PREFIX=SECONDS] [--csv OUT.episodes.csv] [--window W]

Each --series LABEL=GLOB is one series (split at the last "="): every (file, trial) pair of the
`rtmba run` JSON lines matching GLOB is one trial. Episodes are counted from 1 here. The summary
gives per series the trials, episodes, return of episodes 1-5 and of the last 5 (mean over trials
of the per-trial mean, with its 95 % CI), steps, wall time, act() latency and rollouts; then each
comparison: the exact episodes compared, the trials of each side, the means, t, Welch's degrees
of freedom and the two-sided p-value; each ratio: A's mean return per window as a multiple of
B's (the car's RTMBA against the optimum); each ratio by direction: the same over an exact range of
episodes, per kind of car episode (speed up, slow down, hold: the target above, below or at the
start velocity, read from series REF's records, the optimum's); each shortfall count: per window,
the episodes in which A's return falls short of B's on the same episode by more than COST (the
car's failed episodes), their share of the window's difference and A / B without them; each
paired comparison: per window, the paired t-test of trial k of A against trial k of B (the same
episodes, so the trials' different episodes cancel), with the episode from which A is ahead with
p < 0.05. The CSV has per series and episode the trials, the mean and
the 95 % CI of the return (after a trailing --window of episodes per trial, as plotted).
"""

import argparse
import csv
import glob
import gzip
import json
import math
import os
import subprocess

from scipy import stats as _st

def series_files(pattern):
    """The files of GLOB `pattern`, each gzipped one (`pattern` + ".gz", as the committed results
    keep their JSON lines) standing for its uncompressed name; where both exist, the uncompressed
    one. Sorted by that name."""
    files = {path.removesuffix(".gz"): path for path in glob.glob(pattern + ".gz")}
    files.update({path: path for path in glob.glob(pattern)})
    return [files[name] for name in sorted(files)]


def open_text(path):
    """`path` opened for reading text, decompressed if it ends in .gz."""
    if path.endswith(".gz"):
        return gzip.open(path, "rt", encoding="utf-8")
    return open(path, encoding="utf-8")


def read_trials(pattern):
    """Returns (configs, trials): configs has per file of `pattern` (series_files(): gzipped
    ones too) its path and its config line (None if it has none); trials is a list of
    episode-record lists, sorted by episode."""
    files = series_files(pattern)
    if not files:
        raise SystemExit(f"no files match {pattern!r} (nor {pattern + '.gz'!r})")
    configs = []
    trials = []
    for path in files:
        config = None
        per_trial = {}
        with open_text(path) as f:
            for line in f:
                line = line.strip()
                if not line:
                    continue
                rec = json.loads(line)
                if rec.get("type") == "config":
                    config = config or rec
                elif rec.get("type") == "episode":
                    per_trial.setdefault(rec["trial"], []).append(rec)
        configs.append((path, config))
        for key in sorted(per_trial):
            trials.append(sorted(per_trial[key], key=lambda r: r["episode"]))
    return configs, trials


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


def data_provenance(pattern, configs):
    """Where the runs matching `pattern` came from, as a phrase: the commit and dirty flag the
    rtmba binary put in each file's config line (`configs`, read_trials()'s; every distinct one,
    with the files' trials: a series whose trials were built from different trees says so), else
    those of the provenance.json beside the files."""
    builds = {}
    for path, cfg in configs:
        if cfg and "commit" in cfg:
            key = (cfg["commit"], bool(cfg.get("dirty", True)))
            builds.setdefault(key, []).append(trial_name(path))
    if len(builds) == 1:
        (commit, dirty), = builds
        return describe_commit(commit, dirty) + " (rtmba binary)"
    if builds:
        return "; ".join(f"{describe_commit(commit, dirty)} for {', '.join(names)}"
                         for (commit, dirty), names in builds.items()) + " (rtmba binaries)"
    path = os.path.join(os.path.dirname(os.path.abspath(pattern)), "provenance.json")
    if os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            prov = json.load(f)
        return (describe_commit(prov.get("commit", "unknown"), prov.get("dirty", True)) +
                f" (repository when {prov.get('script', 'the script')} ran, {prov.get('date', '?')})")
    return "not recorded (these runs predate provenance recording)"


def trial_name(path):
    """`.../rtmba_lag.t3.jsonl.gz` -> `t3`; another name -> its file name."""
    base = os.path.basename(path).removesuffix(".gz").removesuffix(".jsonl")
    stem, _, trial = base.rpartition(".")
    return trial if stem and trial.startswith("t") and trial[1:].isdigit() else base


def describe_commit(commit, dirty):
    return f"commit {commit}, {'dirty tree (uncommitted changes)' if dirty else 'clean tree'}"


def trailing_window(values, w):
    out = []
    for i in range(len(values)):
        lo = max(0, i - w + 1)
        chunk = values[lo : i + 1]
        out.append(sum(chunk) / len(chunk))
    return out


def mean(xs):
    return sum(xs) / len(xs) if xs else float("nan")


def mean_ci(values, level=0.95):
    """(mean, low, high, n) of `values`: the `level` confidence interval of the mean from
    Student's t-distribution with n-1 degrees of freedom; low = high = nan for n < 2."""
    n = len(values)
    if n == 0:
        return float("nan"), float("nan"), float("nan"), 0
    m = sum(values) / n
    if n < 2:
        return m, float("nan"), float("nan"), n
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    half = _st.t.ppf(0.5 + level / 2, n - 1) * sd / math.sqrt(n)
    return m, m - half, m + half, n


def per_episode(trials, field="return", window=1, cumulative=False):
    """Per episode index e (from 0), over the trials that have episode e: (n, mean, low, high) of
    the trial's value, that is its `field` averaged over its episodes e-window+1..e (a trailing
    window; with cumulative=True the running sum of `field` instead), with the 95 % CI."""
    curves = []
    for t in trials:
        vals = [r[field] for r in t]
        if cumulative:
            run, acc = [], 0.0
            for v in vals:
                acc += v
                run.append(acc)
            curves.append(run)
        else:
            curves.append(trailing_window(vals, window))
    n_ep = max(len(c) for c in curves)
    out = []
    for e in range(n_ep):
        m, lo, hi, n = mean_ci([c[e] for c in curves if e < len(c)])
        out.append((n, m, lo, hi))
    return out


def episode_means(trials, first, last, field="return"):
    """Per trial that has episodes first..last (counted from 1, inclusive): its mean `field`."""
    return [sum(r[field] for r in t[first - 1:last]) / (last - first + 1)
            for t in trials if len(t) >= last]


def welch(a, b):
    """(t, degrees of freedom, two-sided p) of Welch's t-test of a against b
    (scipy.stats.ttest_ind(equal_var=False)); nan where either side has fewer than 2 values or
    both have no variance."""
    nan = float("nan")
    if len(a) < 2 or len(b) < 2:
        return nan, nan, nan
    va = _st.tvar(a) / len(a)
    vb = _st.tvar(b) / len(b)
    if va + vb == 0:
        return nan, nan, nan
    df = (va + vb) ** 2 / (va ** 2 / (len(a) - 1) + vb ** 2 / (len(b) - 1))
    res = _st.ttest_ind(a, b, equal_var=False)
    return float(res.statistic), df, float(res.pvalue)


def compare(label_a, trials_a, label_b, trials_b, first, last):
    """Welch's t-test of the per-trial mean return of episodes first..last (from 1) of series
    A against B, as a dict (the episodes are cut to those every trial of both sides has)."""
    last = min(last, min(len(t) for t in trials_a), min(len(t) for t in trials_b))
    a = episode_means(trials_a, first, last)
    b = episode_means(trials_b, first, last)
    t, df, p = welch(a, b)
    return {"a": label_a, "b": label_b, "first": first, "last": last, "n_a": len(a),
            "n_b": len(b), "mean_a": mean(a), "mean_b": mean(b), "t": t, "df": df, "p": p}


def paired(label_a, trials_a, label_b, trials_b, first, last):
    """The paired t-test (scipy.stats.ttest_rel) of the per-trial mean return of episodes
    first..last (from 1), trial k of A against trial k of B: the same episodes when both used the
    same seed, so the trials' different episodes cancel. Only the trials both have (the first
    min(len(A), len(B))), as a dict like compare()'s with `test` "paired"; nan with fewer than 2
    pairs or no variance in the differences."""
    n = min(len(trials_a), len(trials_b))
    last = min(last, min(len(t) for t in trials_a[:n]), min(len(t) for t in trials_b[:n]))
    a = episode_means(trials_a[:n], first, last)
    b = episode_means(trials_b[:n], first, last)
    nan = float("nan")
    diffs = [x - y for x, y in zip(a, b)]
    if len(diffs) < 2 or _st.tvar(diffs) == 0:
        t, p = nan, nan
    else:
        res = _st.ttest_rel(a, b)
        t, p = float(res.statistic), float(res.pvalue)
    return {"a": label_a, "b": label_b, "first": first, "last": last, "n_a": len(a),
            "n_b": len(b), "mean_a": mean(a), "mean_b": mean(b), "t": t,
            "df": len(diffs) - 1.0 if len(diffs) >= 2 else nan, "p": p, "test": "paired"}


def significant_from(windows):
    """The first episode from which series A is ahead of B (a higher mean return) with p < 0.05
    in that window and in every later one, given the comparisons of consecutive windows of one
    A|B pair in episode order; None if the last window is not such a one."""
    start = None
    for c in windows:
        ahead = not math.isnan(c["p"]) and c["p"] < 0.05 and c["mean_a"] > c["mean_b"]
        if not ahead:
            start = None
        elif start is None:
            start = c["first"]
    return start


def field_mean(trials, n_ep, field):
    """The mean per episode of `field` over the first n_ep episodes of every trial; nan if no
    record has it (records written before the field existed)."""
    values = [r[field] for t in trials for r in t[:n_ep] if field in r]
    return mean(values) if values else float("nan")


def fmt_count(x):
    return "-" if math.isnan(x) else f"{x:.1f}"


def summarize(label, trials):
    """The summary row of one series (means over trials; CIs over the per-trial means)."""
    n_ep = min(len(t) for t in trials)
    k = min(5, n_ep)

    def avg(field, lo, hi):
        return mean([r[field] for t in trials for r in t[lo:hi]])

    first = mean_ci(episode_means(trials, 1, k))
    last = mean_ci(episode_means(trials, n_ep - k + 1, n_ep))
    per_trial = episode_means(trials, 1, n_ep)
    spread = (math.sqrt(sum((x - mean(per_trial)) ** 2 for x in per_trial) / (len(per_trial) - 1))
              if len(per_trial) > 1 else float("nan"))
    return {
        "label": label,
        "trials": len(trials),
        "episodes": n_ep,
        "k": k,
        "ret_all": mean(per_trial),
        "ret_all_sd": spread,
        "misses_per_ep": mean([r.get("deadline_misses", 0) for t in trials for r in t[:n_ep]]),
        # Ticks the world held its last action because its thread ran late (threaded runs), and
        # the clock's overruns; nan where the records predate the field.
        "held_per_ep": field_mean(trials, n_ep, "held_steps"),
        "overruns_per_ep": field_mean(trials, n_ep, "clock_overruns"),
        "ret_first5": first[0],
        "ret_first5_ci": first[1:3],
        "ret_last5": last[0],
        "ret_last5_ci": last[1:3],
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


def fmt_ci(ci):
    lo, hi = ci
    return "n/a (1 trial)" if math.isnan(lo) else f"[{lo:.1f}, {hi:.1f}]"


def fmt_p(p):
    if math.isnan(p):
        return "n/a"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def write_comparisons(f, comparisons, df_name, tag):
    """The table of `comparisons` and, per A|B|W pair of windowed ones, the episode from which A
    is ahead with p < 0.05 (`tag` names the test in that line)."""
    f.write("| series A | series B | episodes | trials A | trials B | mean return A | "
            f"mean return B | t | {df_name} | p-value | p < 0.05 | p < 0.005 |\n")
    f.write("|---|---|---|---:|---:|---:|---:|---:|---:|---:|---|---|\n")
    for c in comparisons:
        p = c["p"]
        sig = ("-", "-") if math.isnan(p) else (
            "yes" if p < 0.05 else "no", "yes" if p < 0.005 else "no")
        t = "n/a" if math.isnan(c["t"]) else f"{c['t']:.2f}"
        df = "n/a" if math.isnan(c["df"]) else f"{c['df']:.1f}"
        f.write(f"| {c['a']} | {c['b']} | {c['first']}-{c['last']} | {c['n_a']} | "
                f"{c['n_b']} | {c['mean_a']:.1f} | {c['mean_b']:.1f} | {t} | {df} | "
                f"{fmt_p(p)} | {sig[0]} | {sig[1]} |\n")
    pairs = {}
    for c in comparisons:
        if c.get("window"):
            pairs.setdefault((c["a"], c["b"], c["window"]), []).append(c)
    for (a, b, w), windows in pairs.items():
        start = significant_from(windows)
        where = (f"from episode {start} on (every {w}-episode window from there)"
                 if start is not None else "not from any window on to the last")
        f.write(f"\n{a} ahead of {b} with p < 0.05{tag}: {where}.\n")


def write_summary(path, title, rows, data_dirs, provenance, bounds, comparisons, generator):
    commit, dirty = git_state()
    with open(path, "w", encoding="utf-8") as f:
        f.write(f"# {title}\n\n")
        f.write(f"Generated by benchmarks/paper/{generator} from the JSON lines in "
                f"{', '.join(data_dirs)} "
                "(means over trials; episodes counted from 1; `last 5` = the last 5 episodes "
                "every trial has; 95 % CI: Student's t over the trials' mean returns of those "
                "episodes).\n\n")
        f.write(f"Summary written at {describe_commit(commit, dirty)}. Data: ")
        f.write("; ".join(f"{label}: {prov}" for label, prov in provenance)
                if len({prov for _, prov in provenance}) > 1 else provenance[0][1])
        f.write(".\n\n")
        f.write("| series | trials | episodes | return ep 1-5 | 95 % CI ep 1-5 | return last 5 | "
                "95 % CI last 5 | return, all episodes (mean, sd over trials) | deadline misses "
                "per episode | ticks held (world thread late) per episode | clock overruns per "
                "episode | steps ep 1-5 | "
                "steps last 5 | wall s, episode 1 | wall s, all episodes | mean per-episode "
                "p99 act latency (s) | UCT rollouts per step (all episodes) |\n")
        f.write("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
                "---:|\n")
        for r in rows:
            rps = "-" if math.isnan(r["rollouts_per_step"]) else f"{r['rollouts_per_step']:.0f}"
            sd = "-" if math.isnan(r["ret_all_sd"]) else f"{r['ret_all_sd']:.1f}"
            f.write(
                f"| {r['label']} | {r['trials']} | {r['episodes']} | {r['ret_first5']:.1f} | "
                f"{fmt_ci(r['ret_first5_ci'])} | "
                f"{r['ret_last5']:.1f} | {fmt_ci(r['ret_last5_ci'])} | "
                f"{r['ret_all']:.1f} ({sd}) | {r['misses_per_ep']:.1f} | "
                f"{fmt_count(r['held_per_ep'])} | {fmt_count(r['overruns_per_ep'])} | "
                f"{r['steps_first5']:.1f} | {r['steps_last5']:.1f} | "
                f"{r['wall_first']:.2f} | {r['wall_total']:.1f} | {r['p99_act']:.2g} | "
                f"{rps} |\n"
            )
        welch_rows = [c for c in comparisons if c.get("test") != "paired"]
        paired_rows = [c for c in comparisons if c.get("test") == "paired"]
        if welch_rows:
            f.write("\nComparisons: Welch's t-test (scipy.stats.ttest_ind, equal_var=False) of "
                    "the per-trial mean return over the episodes given (counted from 1), two-"
                    "sided; n/a where a side has fewer than 2 trials or neither varies.\n\n")
            write_comparisons(f, welch_rows, "Welch df", "")
        if paired_rows:
            f.write("\nPaired comparisons: the paired t-test (scipy.stats.ttest_rel) of the "
                    "per-trial mean return over the episodes given, trial k of A against trial k "
                    "of B (the same seed: the same episodes), two-sided, over the trials both "
                    "have; n/a with fewer than 2 pairs or no variance in their differences.\n\n")
            write_comparisons(f, paired_rows, "df", " (paired)")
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


def write_csv(path, series, window):
    """Per series and episode: trials, mean and 95 % CI of the (windowed) return."""
    with open(path, "w", encoding="utf-8", newline="") as f:
        w = csv.writer(f)
        w.writerow(["series", "episode", "trials", "mean_return", "ci95_low", "ci95_high",
                    "window"])
        for label, trials in series:
            for e, (n, m, lo, hi) in enumerate(per_episode(trials, "return", window)):
                w.writerow([label, e + 1, n, f"{m:.6g}", f"{lo:.6g}", f"{hi:.6g}", window])


def add_arguments(ap):
    """The options plot.py shares with this module's command line."""
    ap.add_argument("--series", action="append", required=True, metavar="LABEL=GLOB")
    ap.add_argument("--title", required=True)
    ap.add_argument("--window", type=int, default=4, help="sliding window in episodes")
    ap.add_argument("--compare", action="append", default=[], metavar="A|B|FIRST-LAST",
                    help="Welch's t-test of series A against B over episodes FIRST..LAST\n"
                         "(from 1; the per-trial mean return), e.g. \"RTMBA 10 Hz|Q-learning|1-5\"")
    ap.add_argument("--compare-windows", action="append", default=[], metavar="A|B|W",
                    help="the same test per window of W episodes: 1..W, W+1..2W, ...")
    ap.add_argument("--paired-windows", action="append", default=[], metavar="A|B|W",
                    help="per window of W episodes, the paired t-test of trial k of A against\n"
                         "trial k of B (the same seed: the same episodes)")
    ap.add_argument("--ratio-windows", action="append", default=[], metavar="A|B|W",
                    help="per window of W episodes, series A's return as a multiple of B's\n"
                         "(the car: RTMBA's cost as a multiple of the optimum's), trial k of A\n"
                         "against trial k of B (the same seed: the same episodes)")
    ap.add_argument("--ratio-by-direction", action="append", default=[],
                    metavar="A|B|REF|FIRST-LAST",
                    help="over episodes FIRST..LAST, A's return as a multiple of B's per kind of\n"
                         "car episode: speed up, slow down, hold (series REF's records give each\n"
                         "episode's start_velocity and target_velocity: the optimum's)")
    ap.add_argument("--shortfalls", action="append", default=[], metavar="A|B|COST|W",
                    help="per window of W episodes, the episodes in which A's return is below B's\n"
                         "on the same episode (trial k against trial k) by more than COST, their\n"
                         "summed shortfall, and A's return as a multiple of B's without them")
    ap.add_argument("--first-episode-bound", action="append", default=[], metavar="PREFIX=SECONDS",
                    help="in the summary, compare the first-episode wall time of every series\n"
                         "whose label starts with PREFIX with SECONDS (e.g. RTMBA=20)")
    ap.add_argument("--csv", default=None, help="per-episode means and CIs (default: beside the "
                    "summary, <name>.episodes.csv)")


def labels_and_range(option, spec, labels):
    """Splits `spec` ("LABEL|...|FIRST-LAST", as many labels as `labels` names, e.g. "A|B") into
    (labels, first, last), refusing a malformed one or a range not within 1 <= FIRST <= LAST."""
    parts = spec.split("|")
    n = labels.count("|") + 1
    try:
        if len(parts) != n + 1:
            raise ValueError
        first, last = (int(x) for x in parts[n].split("-", 1))
    except ValueError:
        raise SystemExit(f"{option} wants {labels}|FIRST-LAST, got {spec!r}") from None
    if not 1 <= first <= last:
        raise SystemExit(f"{option} {spec!r}: episodes {first}-{last}, expected "
                         "1 <= FIRST <= LAST")
    return parts[:n], first, last


def labels_and_window(option, spec):
    """Splits `spec` ("A|B|W") into ([A, B], W), refusing a malformed one or W < 1."""
    parts = spec.split("|")
    if len(parts) != 3 or not parts[2].isdigit() or int(parts[2]) < 1:
        raise SystemExit(f"{option} wants A|B|W with W >= 1, got {spec!r}")
    return parts[:2], int(parts[2])


def shortfall_spec(spec):
    """Splits `spec` ("A|B|COST|W") into ([A, B], COST, W), refusing a malformed one, a COST
    that is negative or not finite, or W < 1."""
    parts = spec.split("|")
    try:
        if len(parts) != 4:
            raise ValueError
        cost, w = float(parts[2]), int(parts[3])
        if not math.isfinite(cost) or cost < 0 or w < 1:
            raise ValueError
    except ValueError:
        raise SystemExit(f"--shortfalls wants A|B|COST|W with COST >= 0 and W >= 1, got "
                         f"{spec!r}") from None
    return parts[:2], cost, w


def shortfalls(label_a, trials_a, label_b, trials_b, first, last, cost):
    """Over episodes first..last (from 1), trial k of A against trial k of B (the same episodes):
    the episodes where A's return is below B's by more than `cost`, per trial (`short`), their
    summed shortfall B - A over all trials and the window's whole difference (`excess`,
    `difference`), and per trial A's summed return as a multiple of B's with (`per_trial`) and
    without those episodes (`per_trial_without`). Only the trials both have are compared."""
    n = min(len(trials_a), len(trials_b))
    short, per, per_without = [], [], []
    excess = difference = 0.0
    for a, b in zip(trials_a[:n], trials_b[:n]):
        if min(len(a), len(b)) < last:
            continue
        pairs = [(x["return"], y["return"]) for x, y in zip(a[first - 1:last], b[first - 1:last])]
        bad = [(x, y) for x, y in pairs if y - x > cost]
        sum_a, sum_b = sum(x for x, _ in pairs), sum(y for _, y in pairs)
        bad_a, bad_b = sum(x for x, _ in bad), sum(y for _, y in bad)
        short.append(len(bad))
        excess += bad_b - bad_a
        difference += sum_b - sum_a
        per.append(sum_a / sum_b if sum_b != 0 else float("nan"))
        keep_b = sum_b - bad_b
        per_without.append((sum_a - bad_a) / keep_b if keep_b != 0 else float("nan"))
    return {"a": label_a, "b": label_b, "first": first, "last": last, "cost": cost,
            "n": len(short), "short": short, "excess": excess, "difference": difference,
            "per_trial": per, "per_trial_without": per_without}


def load(args):
    """(series, rows, data_dirs, provenance, bounds, comparisons, ratios) from parsed arguments;
    series is a list of (label, trials)."""
    bounds = []
    for spec in args.first_episode_bound:
        if "=" not in spec:
            raise SystemExit(f"--first-episode-bound wants PREFIX=SECONDS, got {spec!r}")
        prefix, limit = spec.rsplit("=", 1)
        bounds.append((prefix, float(limit)))
    series, rows, data_dirs, provenance = [], [], [], []
    for spec in args.series:
        if "=" not in spec:
            raise SystemExit(f"--series wants LABEL=GLOB, got {spec!r}")
        label, pattern = spec.rsplit("=", 1)
        configs, trials = read_trials(pattern)
        if not trials:
            raise SystemExit(f"no episode records in {pattern!r}")
        series.append((label, trials))
        rows.append(summarize(label, trials))
        data_dir = repo_relative(os.path.dirname(os.path.abspath(pattern))) + "/"
        if data_dir not in data_dirs:
            data_dirs.append(data_dir)
        provenance.append((label, data_provenance(pattern, configs)))
    by_label = dict(series)

    def lookup(name, spec):
        if name not in by_label:
            raise SystemExit(f"comparison {spec!r}: no series labelled {name!r} "
                             f"(labels: {', '.join(by_label)})")
        return by_label[name]

    comparisons = []
    for spec in args.compare:
        (a, b), first, last = labels_and_range("--compare", spec, "A|B")
        comparisons.append(compare(a, lookup(a, spec), b, lookup(b, spec), first, last))
    def cut_windows(a, b, w, spec):
        """The W-episode windows of series A against B, as (A, A's trials, B, B's trials,
        first, last) over the episodes both series have."""
        ta, tb = lookup(a, spec), lookup(b, spec)
        n_ep = min(min(len(t) for t in ta), min(len(t) for t in tb))
        return [(a, ta, b, tb, first, first + w - 1) for first in range(1, n_ep - w + 2, w)]

    def windows(option, spec):
        """cut_windows() of an A|B|W spec, and W."""
        (a, b), w = labels_and_window(option, spec)
        return cut_windows(a, b, w, spec), w

    for option, test in (("--compare-windows", compare), ("--paired-windows", paired)):
        for spec in getattr(args, option[2:].replace("-", "_")):
            cuts, w = windows(option, spec)
            for cut in cuts:
                c = test(*cut)
                c["window"] = w
                comparisons.append(c)
    ratios = []
    for spec in args.ratio_windows:
        ratios.extend(ratio(*cut) for cut in windows("--ratio-windows", spec)[0])
    for spec in args.shortfalls:
        (a, b), cost, w = shortfall_spec(spec)
        ratios.extend(shortfalls(*cut, cost) for cut in cut_windows(a, b, w, spec))
    for spec in args.ratio_by_direction:
        (a, b, ref), first, last = labels_and_range("--ratio-by-direction", spec, "A|B|REF")
        ratios.extend(ratio_by_direction(a, lookup(a, spec), b, lookup(b, spec),
                                         lookup(ref, spec), first, last))
    return series, rows, data_dirs, provenance, bounds, comparisons, ratios


def ratio(label_a, trials_a, label_b, trials_b, first, last):
    """Series A's mean return over episodes first..last (from 1) as a multiple of B's: of the
    means over trials, and per trial (trial k of A against trial k of B). Only the trials both
    have are compared (the first min(len(A), len(B))): the same episodes on both sides."""
    n = min(len(trials_a), len(trials_b))
    a = episode_means(trials_a[:n], first, last)
    b = episode_means(trials_b[:n], first, last)
    per_trial = [x / y for x, y in zip(a, b) if y != 0]
    return {"a": label_a, "b": label_b, "first": first, "last": last, "n": len(per_trial),
            "mean_a": mean(a), "mean_b": mean(b),
            "ratio": mean(a) / mean(b) if mean(b) != 0 else float("nan"),
            "per_trial": per_trial}


DIRECTIONS = ("speed up", "slow down", "hold")


def direction(record):
    """The kind of a car episode from its record's start and target velocities."""
    try:
        start, target = record["start_velocity"], record["target_velocity"]
    except KeyError:
        raise SystemExit(f"episode {record.get('episode')} of the reference series has no "
                         "start_velocity and target_velocity (the optimum's records have them)")
    return "speed up" if target > start else ("slow down" if target < start else "hold")


def ratio_by_direction(label_a, trials_a, label_b, trials_b, trials_ref, first, last):
    """Over episodes first..last (from 1), A's summed return as a multiple of B's, per kind of
    episode (DIRECTIONS, from trials_ref's records): trial k of A, B and REF are the same
    episodes. Returns ratio()-like rows, one per kind present (`n` counts episodes, over all
    trials; `mean_a`, `mean_b` are per episode)."""
    n_trials = min(len(trials_a), len(trials_b), len(trials_ref))
    if n_trials == 0:
        raise SystemExit(f"--ratio-by-direction {label_a}|{label_b}: no trials")
    sums = {d: [0, 0.0, 0.0] for d in DIRECTIONS}
    for k in range(n_trials):
        a, b, ref = trials_a[k], trials_b[k], trials_ref[k]
        if min(len(a), len(b), len(ref)) < last:
            raise SystemExit(f"--ratio-by-direction {label_a}|{label_b}: trial {k} has fewer "
                             f"than {last} episodes")
        for e in range(first - 1, last):
            if not a[e]["episode"] == b[e]["episode"] == ref[e]["episode"] == e:
                raise SystemExit(f"--ratio-by-direction {label_a}|{label_b}: trial {k} does not "
                                 f"have every episode up to {last}")
            s = sums[direction(ref[e])]
            s[0] += 1
            s[1] += a[e]["return"]
            s[2] += b[e]["return"]
    rows = []
    for d in DIRECTIONS:
        n, sa, sb = sums[d]
        if n:
            rows.append({"a": label_a, "b": label_b, "first": first, "last": last,
                         "direction": d, "n": n, "mean_a": sa / n, "mean_b": sb / n,
                         "ratio": sa / sb if sb != 0 else float("nan"), "per_trial": []})
    return rows


def write_ratios(f, ratios):
    plain = [r for r in ratios if "direction" not in r and "cost" not in r]
    by_direction = [r for r in ratios if "direction" in r]
    short = [r for r in ratios if "cost" in r]
    if plain:
        f.write("\nReturns as a multiple of another series' on the same episodes (trial k against "
                "trial k; for the car's negative returns: the cost ratio, 1 = as good).\n\n")
        f.write("| series A | series B | episodes | trials | mean return A | mean return B | "
                "A / B (means) | A / B per trial |\n|---|---|---|---:|---:|---:|---:|---|\n")
        for r in plain:
            per = ", ".join(f"{x:.3f}" for x in r["per_trial"])
            f.write(f"| {r['a']} | {r['b']} | {r['first']}-{r['last']} | {r['n']} | "
                    f"{r['mean_a']:.1f} | {r['mean_b']:.1f} | {r['ratio']:.3f} | {per} |\n")
    if by_direction:
        f.write("\nThe same per kind of car episode (speed up, slow down, hold: the target above, "
                "below or at the start velocity), over every trial's episodes of the range: the "
                "summed returns' ratio.\n\n")
        f.write("| series A | series B | episodes | kind | episodes of the kind | "
                "mean return A | mean return B | A / B |\n|---|---|---|---|---:|---:|---:|---:|\n")
        for r in by_direction:
            f.write(f"| {r['a']} | {r['b']} | {r['first']}-{r['last']} | {r['direction']} | "
                    f"{r['n']} | {r['mean_a']:.1f} | {r['mean_b']:.1f} | {r['ratio']:.3f} |\n")
    if short:
        f.write("\nEpisodes in which A's return falls short of B's on the same episode by more "
                "than the given cost (trial k against trial k), per trial; their summed shortfall "
                "against the window's whole difference B - A (over the trials); A / B per trial "
                "with and without them.\n\n")
        f.write("| series A | series B | episodes | shortfall over | episodes short, per trial | "
                "their shortfall | whole difference | A / B per trial | A / B without them |\n"
                "|---|---|---|---:|---|---:|---:|---|---|\n")
        for r in short:
            counts = ", ".join(str(x) for x in r["short"])
            per = ", ".join(f"{x:.3f}" for x in r["per_trial"])
            without = ", ".join(f"{x:.3f}" for x in r["per_trial_without"])
            f.write(f"| {r['a']} | {r['b']} | {r['first']}-{r['last']} | {r['cost']:g} | "
                    f"{counts} | {r['excess']:.0f} | {r['difference']:.0f} | {per} | "
                    f"{without} |\n")


def write_outputs(args, summary_path, generator):
    """Loads the series, writes the summary and the per-episode CSV; returns load()'s tuple."""
    loaded = load(args)
    series, rows, data_dirs, provenance, bounds, comparisons, ratios = loaded
    os.makedirs(os.path.dirname(os.path.abspath(summary_path)), exist_ok=True)
    write_summary(summary_path, args.title, rows, data_dirs, provenance, bounds, comparisons,
                  generator)
    if ratios:
        with open(summary_path, "a", encoding="utf-8") as f:
            write_ratios(f, ratios)
    csv_path = args.csv or os.path.splitext(summary_path)[0].removesuffix(".summary") + \
        ".episodes.csv"
    write_csv(csv_path, series, args.window)
    return loaded, csv_path


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    add_arguments(ap)
    ap.add_argument("--summary", required=True, help="Markdown summary to write")
    args = ap.parse_args()
    _, csv_path = write_outputs(args, args.summary, "paperstats.py")
    print(f"wrote {args.summary} and {csv_path}")
    with open(args.summary, encoding="utf-8") as f:
        print(f.read(), end="")


if __name__ == "__main__":
    main()
