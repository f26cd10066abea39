#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""The MuJoCo learning study's summary (benchmarks/mujoco/study.sh), from `rtmba run` JSON lines
RUNS/<task>/<family>.t<k>.jsonl, with the statistics of benchmarks/paper/paperstats.py.

The criterion "swings up and holds" (docs/mujoco.md#learning): an episode's return is at least
FRACTION (default 0.75) of the baseline's mean return on the task (--agent mjcontrol, its runs in
RUNS/<task>/mjcontrol.t*.jsonl); on the acrobot, where an arm left hanging earns 562.5, that
return plus FRACTION of the baseline's gain over it. On the pendulum and the cart-pole swing-up the reward is
0.5 + 0.5 cos(angle) (less small control and position costs), so a pole that only spins round
earns about 0.5 per step, 250 of a 500-step episode, and one that hangs earns about 0: 0.75 of the
baseline's ~400 (~300) needs the pole held near upright for most of the episode. A trial's
episodes to the criterion is the first episode (counted from 1) that meets it; its seconds of
interaction are the steps of the episodes up to and including that one over the control rate
(50 Hz); "held" is the fraction of the trial's later episodes that meet it too.

  summary.py table --runs RUNS --tasks pendulum,cartpole-swingup --out SUMMARY.md
      [--figures DIR] [--provenance FILE] [--fraction F]
    per task and family: trials, episodes, the mean return of episode 1, of the last 3 (with
    95 % CIs), episodes and seconds to the criterion (per trial and their median), held, deadline
    misses per episode and act() p99. Writes SUMMARY.md, SUMMARY.csv beside it and, with
    --figures, DIR/<task>.png (benchmarks/paper/plot.py: learning curves with 95 % CIs).

  summary.py faults --runs FAULT_RUNS --clean RUNS --out FAULTS.md [--figures DIR] [...]
    the same table for the faults runs (FAULT_RUNS/pendulum/<family>.t<k>.jsonl), the criterion
    the clean task's (0.75 of the baseline without faults), and each faulty family's median
    episodes to the criterion against the clean RTMBA's: within 2x or not, and by how much.
"""

import argparse
import csv
import glob
import math
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "paper")
sys.path.insert(0, PAPER)
import paperstats  # noqa: E402
from tasks import task_seconds  # noqa: E402  (beside this file)

FAMILIES = ("rtmba", "rtmba_history", "uct", "qlearner", "mjcontrol")
LABELS = {
    "rtmba": "RTMBA, real time 50 Hz",
    "rtmba_history": "RTMBA --history 2 --history-key none, real time 50 Hz",
    "uct": "Sequential UCT, real time 50 Hz",
    "qlearner": "Q-learning",
    "mjcontrol": "Baseline (mjcontrol)",
}
TASK_TITLES = {
    "pendulum": "MuJoCo pendulum swing-up (mujoco-pendulum)",
    "cartpole-swingup": "MuJoCo cart-pole swing-up (mujoco-cartpole-swingup)",
    "cartpole": "MuJoCo cart-pole balance (mujoco-cartpole)",
    "acrobot": "MuJoCo acrobot swing-up (mujoco-acrobot)",
    "reacher": "MuJoCo reacher (mujoco-reacher)",
}
# The return of doing nothing where it is not about 0, and what doing nothing is. The criterion
# there is this floor plus FRACTION of the baseline's gain over it.
# - The acrobot's reward 0.5 + 0.125 (tip height) pays an arm left hanging (tip at 0.5 m) 0.5625
#   per step, 562.5 per 1000-step episode.
# - The reacher's -(distance to the target) over 250 steps with both torques 0 (action 4) from
#   its random starts: -42.7 (mean of 200 episodes, seeds 1-200, standard error 1.4; Python:
#   rtmba.make_env("mujoco-reacher"), reset(seed=k), step(4) to the end).
TASK_FLOORS = {"acrobot": 562.5, "reacher": -42.7}
TASK_FLOOR_TEXT = {"acrobot": "the arm left hanging", "reacher": "the arm held still"}

PILCO_SECONDS = 20


def load(runs, task, family):
    pattern = os.path.join(runs, task, f"{family}.t*.jsonl")
    if not glob.glob(pattern):
        return None
    configs, trials = paperstats.read_trials(pattern)
    hz = 50.0
    for _, c in configs:
        if c:
            hz = float(c.get("settings", {}).get("env", {}).get("control_hz", hz))
            break
    return {"pattern": pattern, "trials": trials, "hz": hz, "configs": configs}


def baseline_return(data):
    vals = [r["return"] for t in data["trials"] for r in t]
    return sum(vals) / len(vals)


def to_criterion(trial, threshold, hz):
    """(episode from 1, seconds of interaction, held fraction) or (None, None, None)."""
    seconds = 0.0
    for i, r in enumerate(trial):
        seconds += r["steps"] / hz
        if r["return"] >= threshold:
            later = trial[i + 1:]
            held = (sum(1 for x in later if x["return"] >= threshold) / len(later)) if later else None
            return i + 1, seconds, held
    return None, None, None


def median_or_none(values, n_trials):
    """The median over all trials, an unreached trial counting as infinitely many episodes;
    None if the median is unreached."""
    vals = sorted(v if v is not None else math.inf for v in values)
    if len(vals) < n_trials:
        vals += [math.inf] * (n_trials - len(vals))
    m = statistics.median(vals)
    return None if math.isinf(m) else m


def fmt(x, digits=1):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    return f"{x:.{digits}f}"


def fmt_ci(m, lo, hi):
    if math.isnan(lo):
        return fmt(m)
    return f"{m:.1f} [{lo:.1f}, {hi:.1f}]"


def row_of(task, family, data, threshold):
    trials = data["trials"]
    eps = min(len(t) for t in trials)
    first = paperstats.mean_ci([t[0]["return"] for t in trials])
    k = min(3, eps)
    last = paperstats.mean_ci([sum(r["return"] for r in t[eps - k:eps]) / k for t in trials])
    crit = [to_criterion(t, threshold, data["hz"]) for t in trials]
    ep = [c[0] for c in crit]
    sec = [c[1] for c in crit]
    held = [c[2] for c in crit if c[2] is not None]
    misses = [r["deadline_misses"] for t in trials for r in t]
    p99 = [r["act_latency"]["p99"] for t in trials for r in t if r.get("act_latency")]
    return {
        "task": task, "family": family, "label": LABELS.get(family, family),
        "pattern": data["pattern"], "trials": len(trials), "episodes": eps,
        "first": first, "last": last, "last_k": k,
        "ep_to_crit": ep, "sec_to_crit": sec,
        "reached": sum(1 for e in ep if e is not None),
        "median_ep": median_or_none(ep, len(trials)),
        "median_sec": median_or_none(sec, len(trials)),
        "held": (sum(held) / len(held)) if held else None,
        "misses": sum(misses) / len(misses),
        "p99": statistics.median(p99) if p99 else float("nan"),
    }


def per_trial(values):
    return ", ".join("-" if v is None else (f"{v:g}" if isinstance(v, int) else f"{v:.0f}")
                     for v in values)


TABLE_HEAD = ("| family | trials | episodes | return, episode 1 | return, last 3 | "
              "episodes to criterion (per trial) | median episodes | median seconds | held | "
              "deadline misses / episode | act() p99 (us) |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|\n")


def table_line(r):
    return (f"| {r['label']} | {r['trials']} | {r['episodes']} | {fmt_ci(*r['first'][:3])} | "
            f"{fmt_ci(*r['last'][:3])} | {per_trial(r['ep_to_crit'])} ({r['reached']} of "
            f"{r['trials']}) | {fmt(r['median_ep'], 0) if r['median_ep'] is not None else 'not reached'} | "
            f"{fmt(r['median_sec'], 0) if r['median_sec'] is not None else '-'} | "
            f"{fmt(None if r['held'] is None else 100 * r['held'], 0)}{'' if r['held'] is None else ' %'} | "
            f"{r['misses']:.1f} | {fmt(1e6 * r['p99'])} |\n")


def write_csv(path, rows):
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["task", "family", "trials", "episodes", "threshold", "return_ep1_mean",
                    "return_last3_mean", "return_last3_ci_low", "return_last3_ci_high",
                    "episodes_to_criterion", "trials_reached", "median_episodes",
                    "median_seconds", "held_fraction", "deadline_misses_per_episode",
                    "act_p99_seconds"])
        for r in rows:
            w.writerow([r["task"], r["family"], r["trials"], r["episodes"], f"{r['threshold']:.2f}",
                        f"{r['first'][0]:.2f}", f"{r['last'][0]:.2f}", f"{r['last'][1]:.2f}",
                        f"{r['last'][2]:.2f}",
                        " ".join("-" if e is None else str(e) for e in r["ep_to_crit"]),
                        r["reached"], "" if r["median_ep"] is None else r["median_ep"],
                        "" if r["median_sec"] is None else f"{r['median_sec']:.1f}",
                        "" if r["held"] is None else f"{r['held']:.2f}", f"{r['misses']:.2f}",
                        f"{r['p99']:.3g}"])


def figure(figures, name, title, rows):
    os.makedirs(figures, exist_ok=True)
    cmd = [sys.executable, os.path.join(PAPER, "plot.py"), "--out",
           os.path.join(figures, f"{name}.png"), "--window", "1", "--title", title,
           "--ylabel", f"Return per {task_seconds(name):g}-s episode"]
    for r in rows:
        cmd += ["--series", f"{r['label']}={r['pattern']}"]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def header(f, title, args, provenance):
    f.write(f"# {title}\n\n")
    if provenance and os.path.exists(provenance):
        f.write("Provenance (" + paperstats.repo_relative(provenance) + "):\n\n```\n")
        f.write(open(provenance, encoding="utf-8").read())
        f.write("```\n\n")
    f.write(f"Criterion \"swings up and holds\": an episode's return at least {args.fraction:g} of "
            "the baseline's mean return (a spinning pole earns about 250 of 500, a hanging one "
            "about 0; on the acrobot: the hanging arm's return plus that share of the baseline's "
            "gain over it). Episodes to criterion: the first episode of a trial that meets it (\"-\": "
            "none did); seconds: the interaction up to the end of that episode (PILCO swings a "
            f"cart-pole up from about {PILCO_SECONDS} s); held: the share of the later episodes "
            "that meet it too. Returns: mean over the trials with its 95 % CI (Student's t). "
            "RTMBA: --agent texplore (threaded); sequential UCT: --planner uct --actrate 50 "
            "(1/50 s of planning per step after the model update), both --clock realtime; "
            "Q-learning and the baseline: --clock lockstep.\n\n")


def cmd_table(args):
    rows = []
    with open(args.out, "w", encoding="utf-8") as f:
        header(f, "MuJoCo learning study", args, args.provenance)
        for task in args.tasks.split(","):
            base = load(args.runs, task, "mjcontrol")
            if base is None:
                raise SystemExit(f"summary.py: no baseline runs {args.runs}/{task}/mjcontrol.t*.jsonl")
            b = baseline_return(base)
            floor = TASK_FLOORS.get(task, 0.0)
            threshold = floor + args.fraction * (b - floor)
            floor_text = f" ({TASK_FLOOR_TEXT[task]} earns {floor:g})" if floor else ""
            f.write(f"## {TASK_TITLES.get(task, task)}\n\nBaseline mean return {b:.1f}{floor_text}; "
                    f"criterion: return >= {threshold:.1f}.\n\n" + TABLE_HEAD)
            task_rows = []
            for fam in FAMILIES:
                data = load(args.runs, task, fam)
                if data is None:
                    continue
                r = row_of(task, fam, data, threshold)
                r["threshold"] = threshold
                task_rows.append(r)
                f.write(table_line(r))
            f.write("\n")
            if args.figures:
                figure(args.figures, task, TASK_TITLES.get(task, task), task_rows)
                f.write(f"Figure: {paperstats.repo_relative(os.path.join(args.figures, task + '.png'))}\n\n")
            rows += task_rows
    write_csv(os.path.splitext(args.out)[0] + ".csv", rows)


def cmd_faults(args):
    # The clean series run beside the faulty ones (study.sh --faults), else the clean study's.
    clean_base = load(args.runs, "pendulum", "mjcontrol_clean")
    clean_rtmba = load(args.runs, "pendulum", "rtmba_clean")
    where = args.runs + "/pendulum/{mjcontrol,rtmba}_clean"
    if clean_base is None or clean_rtmba is None:
        clean_base = load(args.clean, "pendulum", "mjcontrol")
        clean_rtmba = load(args.clean, "pendulum", "rtmba")
        where = args.clean + "/pendulum/{mjcontrol,rtmba}"
    if clean_base is None or clean_rtmba is None:
        raise SystemExit(f"summary.py: the clean runs {where}.t*.jsonl are missing")
    threshold = args.fraction * baseline_return(clean_base)
    clean = row_of("pendulum", "rtmba", clean_rtmba, threshold)
    clean["threshold"] = threshold
    clean["label"] = "RTMBA, no faults"
    rows = [clean]
    with open(args.out, "w", encoding="utf-8") as f:
        header(f, "MuJoCo pendulum with the faults of a real robot", args, args.provenance)
        f.write(f"Clean runs: {paperstats.repo_relative(where)}.t*.jsonl.\n\n")
        f.write(f"Faults: --sensor-noise {args.noise:g} (Gaussian, {100 * args.noise:g} % of each feature's "
                "range) --obs-delay 2 "
                "--drop-rate 0.05 (docs/faults.md), all three at once. The criterion is the clean "
                f"task's: return >= {threshold:.1f} ({args.fraction:g} of the baseline's mean "
                "return without faults).\n\n" + TABLE_HEAD + table_line(clean))
        for fam in FAMILIES:
            data = load(args.runs, "pendulum", fam)
            if data is None:
                continue
            r = row_of("pendulum", fam, data, threshold)
            r["threshold"] = threshold
            r["label"] = r["label"] + ", faults"
            r["family"] = fam + "_faults"
            rows.append(r)
            f.write(table_line(r))
        f.write("\n## Within 2x the clean episodes?\n\n")
        c = clean["median_ep"]
        for r in rows[1:]:
            if r["family"].startswith("mjcontrol"):
                continue
            if c is None:
                verdict = "the clean runs did not reach the criterion: no ratio"
            elif r["median_ep"] is None:
                verdict = (f"no: the median trial did not reach the criterion in {r['episodes']} "
                           f"episodes (more than {r['episodes'] / c:.1f}x the clean {c:g})")
            else:
                ratio = r["median_ep"] / c
                verdict = (f"{'yes' if ratio <= 2 else 'no'}: median {r['median_ep']:g} episodes "
                           f"against the clean {c:g} ({ratio:.2f}x; {r['reached']} of "
                           f"{r['trials']} trials reached it)")
            f.write(f"- {r['label']}: {verdict}\n")
        f.write("\n")
        if args.figures:
            os.makedirs(args.figures, exist_ok=True)
            figure(args.figures, args.figure_name,
                   f"MuJoCo pendulum: clean and with faults (noise {args.noise:g})", rows)
            f.write("Figure: " + paperstats.repo_relative(os.path.join(args.figures, args.figure_name + ".png"))
                    + "\n")
    write_csv(os.path.splitext(args.out)[0] + ".csv", rows)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("table", "faults"):
        p = sub.add_parser(name)
        p.add_argument("--runs", required=True)
        p.add_argument("--out", required=True)
        p.add_argument("--figures", default=None)
        p.add_argument("--provenance", default=None)
        p.add_argument("--fraction", type=float, default=0.75)
        if name == "table":
            p.add_argument("--tasks", default="pendulum,cartpole-swingup")
        else:
            p.add_argument("--clean", required=True)
            p.add_argument("--noise", type=float, default=0.01)
            p.add_argument("--figure-name", default="pendulum_faults")
    args = ap.parse_args()
    if not 0 < args.fraction <= 1:
        raise SystemExit(f"summary.py: --fraction must be in (0, 1], got {args.fraction}")
    (cmd_table if args.cmd == "table" else cmd_faults)(args)


if __name__ == "__main__":
    main()
