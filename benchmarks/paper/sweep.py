#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A sweep of the paper-figure scripts as a job list, one (series, trial) per line.

Each line of a job list (written by a fig_*.sh script with --jobs-file FILE) is a shell command:

    .../sweep.py trial --series NAME --trial K --cores C --est-seconds S --episodes N \\
        --out DIR/NAME.tK.jsonl [--trace DIR/NAME.tK.trace.jsonl] -- RTMBA run ARGS...

so the list runs as it is under GNU parallel (`parallel --jobs N --joblog LOG --resume
[--sshloginfile FILE] < LIST`) or as a Slurm job array (`sweep.py slurm LIST`). Subcommands:

  trial   run one trial: skip it if its output is already complete (a config line with the
          command's --agent, --env and --seed, then exactly --episodes episode lines of trial
          0), else run RTMBA with --out (and --trace)
          pointed at temporary files beside the outputs and rename them into place only once the
          run has succeeded and its output is complete (the trace first, the output last), so a
          killed run never looks complete and a rerun of the list resumes the sweep.
  status  count the complete and missing trials of a job list (exit 1 if any is missing).
  cost    the CPU-hours and wall time a job list needs, from each line's --est-seconds (the
          estimated wall time of the trial) and --cores (the cores it needs: 2 or more for the
          threaded agents).
  slurm   write a Slurm batch script per --cores value of a job list: a job array with one
          (series, trial) per task and --cpus-per-task set to the cores those trials need.

Only the Python standard library is used (the job lines run on any host with python3).
"""

import argparse
import json
import math
import os
import shlex
import subprocess
import sys


# The options of a job's `rtmba run` command that its output's config line records under the
# same name: an output whose config line disagrees (another seed or agent) is not this job's.
CHECKED_OPTIONS = ("agent", "env", "seed")


def command_options(command):
    """{name: value} of the CHECKED_OPTIONS given as `--name value` in `command`."""
    out = {}
    for i, word in enumerate(command[:-1]):
        if word.startswith("--") and word[2:] in CHECKED_OPTIONS:
            out[word[2:]] = command[i + 1]
    return out


def output_complete(path, episodes, command=None):
    """True iff `path` holds a config line for `episodes` episodes and 1 trial (and, given the
    job's command, the same agent, env and seed as its options), then exactly `episodes` episode
    lines of trial 0 (episodes 0..episodes-1, in order)."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = [line for line in f.read().splitlines() if line.strip()]
    except OSError:
        return False
    if len(lines) != episodes + 1:
        return False
    try:
        records = [json.loads(line) for line in lines]
    except json.JSONDecodeError:
        return False
    config, rest = records[0], records[1:]
    if config.get("type") != "config" or config.get("episodes") != episodes:
        return False
    if config.get("trials", 1) != 1:
        return False
    for name, value in command_options(command or []).items():
        if str(config.get(name)) != value:
            return False
    return all(r.get("type") == "episode" and r.get("trial") == 0 and r.get("episode") == e
               for e, r in enumerate(rest))


def parse_job_line(line):
    """The options of one `sweep.py trial` job line, as a dict (None for a blank line)."""
    words = shlex.split(line)
    if not words:
        return None
    try:
        start = words.index("trial") + 1
        end = words.index("--")
    except ValueError:
        raise SystemExit(f"sweep.py: not a `sweep.py trial ... -- CMD` job line: {line!r}")
    ns = trial_parser().parse_args(words[start:end])
    ns.command = words[end + 1:]
    return ns


def read_jobs(path):
    with open(path, encoding="utf-8") as f:
        lines = [line.rstrip("\n") for line in f if line.strip()]
    return [(line, parse_job_line(line)) for line in lines]


def trial_parser():
    p = argparse.ArgumentParser(prog="sweep.py trial", add_help=False)
    p.add_argument("--series", required=True)
    p.add_argument("--trial", type=int, required=True)
    p.add_argument("--cores", type=int, default=1)
    p.add_argument("--est-seconds", type=float, default=0.0)
    p.add_argument("--episodes", type=int, required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--trace", default=None)
    return p


def cmd_trial(argv):
    if "--" not in argv:
        raise SystemExit("sweep.py trial: missing `-- RTMBA run ARGS...`")
    split = argv.index("--")
    ns = trial_parser().parse_args(argv[:split])
    command = argv[split + 1:]
    if not command:
        raise SystemExit("sweep.py trial: empty command after --")
    name = f"{ns.series} trial {ns.trial}"
    if output_complete(ns.out, ns.episodes, command):
        print(f"  {name:<32} complete, skipped ({ns.out})")
        return 0
    os.makedirs(os.path.dirname(os.path.abspath(ns.out)), exist_ok=True)
    tag = f".part-{os.uname().nodename}-{os.getpid()}"
    tmp_out = ns.out + tag
    tmp_trace = ns.trace + tag if ns.trace else None
    log = os.path.splitext(ns.out)[0] + ".log"
    full = command + ["--out", tmp_out] + (["--trace", tmp_trace] if tmp_trace else [])
    with open(log, "w", encoding="utf-8") as err:
        rc = subprocess.run(full, stderr=err, check=False).returncode
    ok = rc == 0 and output_complete(tmp_out, ns.episodes, command)
    if not ok:
        for p in (tmp_out, tmp_trace):
            if p and os.path.exists(p):
                os.remove(p)
        why = f"exit status {rc}" if rc != 0 else f"output is not {ns.episodes} episodes"
        print(f"  {name:<32} FAILED ({why}; see {log})", file=sys.stderr)
        return 1
    if tmp_trace:
        os.replace(tmp_trace, ns.trace)
    os.replace(tmp_out, ns.out)
    os.remove(log)
    with open(ns.out, encoding="utf-8") as f:
        wall = sum(json.loads(line).get("wall_seconds", 0.0) for line in f.read().splitlines()[1:])
    print(f"  {name:<32} done: {ns.episodes} episodes, {wall:.1f} s of episodes")
    return 0


def cmd_status(argv):
    ap = argparse.ArgumentParser(prog="sweep.py status")
    ap.add_argument("jobs")
    a = ap.parse_args(argv)
    jobs = read_jobs(a.jobs)
    missing = [j for _, j in jobs if not output_complete(j.out, j.episodes, j.command)]
    print(f"{len(jobs) - len(missing)} of {len(jobs)} trials complete")
    for j in missing:
        print(f"  missing: {j.series} trial {j.trial} ({j.out})")
    return 1 if missing else 0


def hms(seconds):
    seconds = int(math.ceil(seconds))
    return f"{seconds // 3600}:{seconds % 3600 // 60:02d}:{seconds % 60:02d}"


def cost(jobs, slots):
    """(cpu_hours, wall_seconds on `slots` job slots, longest trial s) of the given jobs."""
    est = [j.est_seconds for j in jobs]
    cpu_hours = sum(j.est_seconds * j.cores for j in jobs) / 3600.0
    wall = max(sum(est) / slots, max(est)) if est else 0.0
    return cpu_hours, wall, max(est) if est else 0.0


def cmd_cost(argv):
    ap = argparse.ArgumentParser(prog="sweep.py cost")
    ap.add_argument("jobs")
    ap.add_argument("--jobs", dest="slots", type=int, default=1,
                    help="trials run at once on this machine (as parallel --jobs)")
    ap.add_argument("--cores", type=int, default=os.cpu_count() or 1,
                    help="cores of this machine (default: os.cpu_count())")
    a = ap.parse_args(argv)
    all_jobs = [j for _, j in read_jobs(a.jobs)]
    todo = [j for j in all_jobs if not output_complete(j.out, j.episodes, j.command)]
    cpu_hours, wall, longest = cost(todo, a.slots)
    series = {}
    for j in todo:
        s = series.setdefault(j.series, [0, 0.0, j.cores])
        s[0] += 1
        s[1] += j.est_seconds
    print(f"cost estimate: {len(todo)} of {len(all_jobs)} trials to run, "
          f"{cpu_hours:.2f} CPU-hours (estimated wall time of each trial x its cores)")
    for name, (n, secs, cores) in series.items():
        print(f"  {name:<24} {n:3d} trials x {secs / n / 60:8.1f} min, {cores} core(s) each")
    need = max((j.cores for j in todo), default=1) * a.slots
    over = f"; {need} cores wanted, {a.cores} here: slower" if need > a.cores else ""
    print(f"  wall time here with --jobs {a.slots}: about {hms(wall)}{over}; "
          f"with one trial per core set (a cluster): {hms(longest)} (the longest trial)")
    return 0


SBATCH_TEMPLATE = """#!/bin/bash
# Generated by benchmarks/paper/sweep.py slurm from {jobs}:
# a Slurm job array running the {n} trial(s) of that list that need {cores} core(s), one
# (series, trial) per array task: task i runs line i of {sub}
# (each line: sweep.py trial ... -- rtmba run ...; a trial whose output is already complete is
# skipped, so resubmitting the script resumes the sweep). Estimated: {cpu_hours:.2f} CPU-hours,
# longest trial {longest}. Edit the #SBATCH lines (partition, account, time) for your cluster.
# Submit: sbatch {script}
#SBATCH --job-name={name}
#SBATCH --array=1-{n}{throttle}
#SBATCH --cpus-per-task={cores}
#SBATCH --ntasks=1
#SBATCH --time={time}
#SBATCH --output={logdir}/%x-%A_%a.out
{extra}set -euo pipefail
line="$(sed -n "${{SLURM_ARRAY_TASK_ID}}p" {sub_q})"
[[ -n "${{line}}" ]] || {{ echo "no job line ${{SLURM_ARRAY_TASK_ID}} in {sub}" >&2; exit 1; }}
echo "task ${{SLURM_ARRAY_TASK_ID}} on $(hostname): ${{line}}"
eval "${{line}}"
"""


def cmd_slurm(argv):
    ap = argparse.ArgumentParser(prog="sweep.py slurm")
    ap.add_argument("jobs")
    ap.add_argument("--prefix", default=None,
                    help="output files PREFIX.c<cores>.jobs and PREFIX.c<cores>.sbatch "
                         "(default: the job list's path without its extension)")
    ap.add_argument("--name", default=None, help="Slurm job name (default: the prefix's name)")
    ap.add_argument("--partition", default=None)
    ap.add_argument("--max-running", type=int, default=None,
                    help="at most this many array tasks at once (sbatch --array=...%%N)")
    ap.add_argument("--time-factor", type=float, default=2.0,
                    help="--time is the longest trial's estimate times this (default 2)")
    ap.add_argument("--min-minutes", type=float, default=10.0,
                    help="smallest --time in minutes (default 10)")
    a = ap.parse_args(argv)
    jobs = read_jobs(a.jobs)
    if not jobs:
        raise SystemExit(f"sweep.py slurm: no job lines in {a.jobs}")
    prefix = a.prefix or os.path.splitext(a.jobs)[0]
    name = a.name or os.path.basename(prefix)
    logdir = os.path.abspath(os.path.dirname(prefix) or ".")
    scripts = []
    for cores in sorted({j.cores for _, j in jobs}):
        group = [(line, j) for line, j in jobs if j.cores == cores]
        sub = os.path.abspath(f"{prefix}.c{cores}.jobs")
        script = os.path.abspath(f"{prefix}.c{cores}.sbatch")
        with open(sub, "w", encoding="utf-8") as f:
            f.writelines(line + "\n" for line, _ in group)
        cpu_hours, _, longest = cost([j for _, j in group], 1)
        limit = max(longest * a.time_factor, a.min_minutes * 60.0)
        extra = f"#SBATCH --partition={a.partition}\n" if a.partition else ""
        with open(script, "w", encoding="utf-8") as f:
            f.write(SBATCH_TEMPLATE.format(
                jobs=a.jobs, n=len(group), cores=cores, sub=sub, sub_q=shlex.quote(sub),
                cpu_hours=cpu_hours, longest=hms(longest), script=script,
                name=f"{name}-c{cores}",
                throttle=f"%{a.max_running}" if a.max_running else "", time=hms(limit),
                logdir=logdir, extra=extra))
        os.chmod(script, 0o755)
        scripts.append(script)
        print(f"wrote {script} ({len(group)} tasks, --cpus-per-task={cores}) and {sub}")
    print("submit: " + " && ".join(f"sbatch {shlex.quote(s)}" for s in scripts))
    return 0


def main():
    commands = {"trial": cmd_trial, "status": cmd_status, "cost": cmd_cost, "slurm": cmd_slurm}
    if len(sys.argv) < 2 or sys.argv[1] not in commands:
        print(__doc__, file=sys.stderr)
        print(f"usage: sweep.py {{{'|'.join(commands)}}} ...", file=sys.stderr)
        return 2
    return commands[sys.argv[1]](sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
