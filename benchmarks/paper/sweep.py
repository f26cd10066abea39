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
          With --checkpoint-every M the trial runs in segments of M episodes, each an `rtmba
          run --save` (the later ones `--load` the one before's checkpoint), so a trial killed
          (a Slurm time limit, a reboot) resumes from its last whole segment instead of from
          episode 0, and a complete trial can be extended (rerun with a larger --episodes).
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
import shutil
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


def same_job(config, command):
    """True iff an output's config record has the values `command` gives for the
    CHECKED_OPTIONS (the same agent, env and seed)."""
    return all(str(config.get(name)) == value for name, value in command_options(command).items())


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
    if not same_job(config, command or []):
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
    p.add_argument("--checkpoint-every", type=int, default=0)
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
    if ns.checkpoint_every:
        return run_segments(ns, command, name)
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


# Segmented trials (sweep.py trial --checkpoint-every M). Beside OUT (NAME.tK.jsonl) a trial keeps
#   NAME.tK.ckpt            the run's checkpoint after its last whole segment (rtmba run --save;
#                           kept when the trial is complete, so that it can be extended), and
#   OUT.partial (+ TRACE.partial)  the output (and trace) lines of the episodes before it,
# updated after each segment before the checkpoint is (OUT.partial replaced atomically, as its
# config line changes; TRACE.partial appended to and synced): the checkpoint's episode count
# (rtmba checkpoint-info) is the truth, longer or torn partial files are cut back to it on resume.
# A segment's own checkpoint goes to NAME.tK.ckpt.next and replaces the kept one only once the
# segment has ended well, so a segment stopped by a signal (whose checkpoint holds the stopped,
# partial episode) or killed leaves the last whole segment to resume from.
MANAGED_OPTIONS = ("--save", "--load", "--checkpoint-every", "--out", "--trace")


def checkpoint_path(out):
    return (out[:-len(".jsonl")] if out.endswith(".jsonl") else out) + ".ckpt"


def checkpoint_episodes(binary, path):
    """The episodes done that `rtmba checkpoint-info` reads from the checkpoint at `path`, or
    None if there is none or rtmba refuses it (corrupt, another version)."""
    if not os.path.exists(path):
        return None
    r = subprocess.run([binary, "checkpoint-info", path], capture_output=True, text=True,
                       check=False)
    if r.returncode != 0:
        return None
    try:
        info = json.loads(r.stdout)
    except json.JSONDecodeError:
        return None
    episodes = info.get("episodes")
    return episodes if isinstance(episodes, int) and info.get("trial") == 0 else None


def read_lines(path):
    """The whole JSON lines at the start of `path` as (text, record) pairs (none if it is
    missing; reading stops at the first torn or unparsable line)."""
    try:
        with open(path, encoding="utf-8") as f:
            raw = f.read()
    except OSError:
        return []
    out = []
    for line in raw.split("\n")[:-1]:  # a last line without its newline is torn
        try:
            out.append((line, json.loads(line)))
        except json.JSONDecodeError:
            break
    return out


def episodes_prefix(lines, k, first=0):
    """The config line and the lines of k episodes first..first+k-1 (trial 0, none stopped) at
    the start of an output's `lines`, or None if they are not all there."""
    if len(lines) < k + 1 or lines[0][1].get("type") != "config":
        return None
    for e, (_, r) in enumerate(lines[1:k + 1], start=first):
        if r.get("type") != "episode" or r.get("trial") != 0 or r.get("episode") != e or \
                r.get("stopped"):
            return None
    return lines[:k + 1]


def write_whole(path, lines):
    """Writes the text lines to `path` through a temporary file renamed into place."""
    tmp = f"{path}.tmp-{os.getpid()}"
    with open(tmp, "w", encoding="utf-8") as f:
        f.writelines(line + "\n" for line in lines)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def append_whole(path, source):
    """Appends the file `source` to `path` (created if missing) and syncs it: the trace partial
    grows by each segment's lines instead of being rewritten whole (a torn tail is cut by
    read_lines on resume)."""
    with open(path, "ab") as out, open(source, "rb") as src:
        shutil.copyfileobj(src, out)
        out.flush()
        os.fsync(out.fileno())


def with_episodes(command, n):
    """`command` with the value of its --episodes replaced by n."""
    out = list(command)
    out[out.index("--episodes") + 1] = str(n)
    return out


def check_segment_command(ns, command):
    if len(command) < 2 or command[1] != "run":
        raise SystemExit("sweep.py trial: --checkpoint-every needs an `rtmba run` command, got "
                         f"{shlex.join(command[:2])!r}")
    if not 1 <= ns.checkpoint_every <= 1000000:
        raise SystemExit(f"sweep.py trial: --checkpoint-every {ns.checkpoint_every} is outside "
                         "[1, 1000000]")
    given = [w for w in command if w in MANAGED_OPTIONS]
    if given:
        raise SystemExit(f"sweep.py trial: --checkpoint-every: the command must not give "
                         f"{given[0]} (the sweep sets it for each segment)")
    values = [command[i + 1] for i, w in enumerate(command[:-1]) if w == "--episodes"]
    if values != [str(ns.episodes)]:
        raise SystemExit(f"sweep.py trial: the command must give --episodes {ns.episodes} once "
                         f"(as the job's --episodes), got {values}")


def resume_point(ns, command):
    """(episodes done, output lines so far, trace lines so far) of a segmented trial: from its
    checkpoint and the partial output (or an earlier complete output for fewer episodes) that
    holds at least those episodes; (0, [], []) when there is nothing to resume."""
    ckpt = checkpoint_path(ns.out)
    k = checkpoint_episodes(command[0], ckpt)
    if not k:
        return 0, [], []
    for source, trace_source in ((ns.out + ".partial", (ns.trace or "") + ".partial"),
                                 (ns.out, ns.trace or "")):
        lines = episodes_prefix(read_lines(source), k)
        if lines is None:
            continue
        if not same_job(lines[0][1], command):
            continue
        trace = []
        if ns.trace:
            trace = [(t, r) for t, r in read_lines(trace_source) if r.get("episode", k) < k]
            if not trace or trace[-1][1].get("episode") != k - 1:
                continue
        return k, [t for t, _ in lines], [t for t, _ in trace]
    return 0, [], []


def joined_config(first, segments, episodes):
    """The config line of a segmented trial: the first segment's, for all its episodes, with the
    segments listed (each resumed one's "loaded_from")."""
    config = json.loads(first)
    config["episodes"] = episodes
    config["segments"] = segments
    return json.dumps(config, separators=(",", ":"))


def run_segments(ns, command, name):
    check_segment_command(ns, command)
    ckpt = checkpoint_path(ns.out)
    done, lines, trace = resume_point(ns, command)
    partials = [ns.out + ".partial"] + ([ns.trace + ".partial"] if ns.trace else [])
    if done == 0:
        for p in [ckpt] + partials:
            if os.path.exists(p):
                os.remove(p)
    elif done > ns.episodes:
        print(f"  {name:<32} FAILED (its checkpoint {ckpt} holds {done} episodes, more than "
              f"--episodes {ns.episodes})", file=sys.stderr)
        return 1
    else:
        print(f"  {name:<32} resumed after episode {done} ({ckpt})")
        if ns.trace:
            # Cut back once to the checkpoint's episodes; each segment appends its own.
            write_whole(ns.trace + ".partial", trace)
    del trace
    segments = [g for g in (json.loads(lines[0]).get("segments", []) if lines else [])
                if g["first_episode"] + g["episodes"] <= done]
    tag = f".part-{os.uname().nodename}-{os.getpid()}"
    log = os.path.splitext(ns.out)[0] + ".log"
    wall = 0.0
    while done < ns.episodes:
        n = min(ns.checkpoint_every, ns.episodes - done)
        tmp_out, tmp_trace = ns.out + tag, (ns.trace + tag if ns.trace else None)
        full = with_episodes(command, n) + ["--save", ckpt + ".next", "--out", tmp_out]
        full += ["--load", ckpt] if done else []
        full += ["--trace", tmp_trace] if tmp_trace else []
        with open(log, "w", encoding="utf-8") as err:
            rc = subprocess.run(full, stderr=err, check=False).returncode
        seg = read_lines(tmp_out)
        ok = rc == 0 and len(seg) == n + 1 and episodes_prefix(seg, n, first=done) is not None \
            and os.path.exists(ckpt + ".next")
        if ok and tmp_trace:
            append_whole(ns.trace + ".partial", tmp_trace)  # before the checkpoint moves on
        for p in (tmp_out, tmp_trace):
            if p and os.path.exists(p):
                os.remove(p)
        if not ok:
            if os.path.exists(ckpt + ".next"):
                os.remove(ckpt + ".next")
            why = f"exit status {rc}" if rc != 0 else f"output is not {n} episodes"
            print(f"  {name:<32} FAILED in the segment after episode {done} ({why}; see {log}; "
                  f"a rerun resumes after episode {done})", file=sys.stderr)
            return 1
        config = seg[0][1]
        segments.append({"first_episode": done, "episodes": n,
                         "loaded_from": config.get("loaded_from")})
        first = lines[0] if lines else seg[0][0]
        lines = [joined_config(first, segments, done + n)] + lines[1:] + [t for t, _ in seg[1:]]
        wall += sum(r.get("wall_seconds", 0.0) for _, r in seg[1:])
        write_whole(ns.out + ".partial", lines)
        os.replace(ckpt + ".next", ckpt)
        done += n
    lines[0] = joined_config(lines[0], segments, ns.episodes)
    # The trace first, the output last (as an unsegmented trial).
    if ns.trace:
        os.replace(ns.trace + ".partial", ns.trace)
    write_whole(ns.out, lines)
    for p in partials + [log]:
        if os.path.exists(p):
            os.remove(p)
    print(f"  {name:<32} done: {ns.episodes} episodes in {len(segments)} segment(s), {wall:.1f} s "
          f"of episodes this run; checkpoint kept: {ckpt}")
    return 0


def cmd_status(argv):
    ap = argparse.ArgumentParser(prog="sweep.py status")
    ap.add_argument("jobs")
    a = ap.parse_args(argv)
    jobs = read_jobs(a.jobs)
    missing = [j for _, j in jobs if not output_complete(j.out, j.episodes, j.command)]
    print(f"{len(jobs) - len(missing)} of {len(jobs)} trials complete")
    for j in missing:
        done = episodes_done(j)
        resumes = f"; resumes after episode {done} of {j.episodes}" if done else ""
        print(f"  missing: {j.series} trial {j.trial} ({j.out}{resumes})")
    return 1 if missing else 0


def episodes_done(job):
    """The episodes a missing segmented trial resumes after (0 for an unsegmented one)."""
    if not job.checkpoint_every or len(job.command) < 2:
        return 0
    return min(resume_point(job, job.command)[0], job.episodes)


def remaining(job):
    """The job with its --est-seconds scaled to the episodes it has left to run."""
    done = episodes_done(job)
    if done:
        job = argparse.Namespace(**vars(job))
        job.est_seconds *= (job.episodes - done) / job.episodes
    return job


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
    todo = [remaining(j) for j in all_jobs if not output_complete(j.out, j.episodes, j.command)]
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
