#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""The MuJoCo tasks' descriptions (data/mujoco/<task>.json) as the study reads them.

Shared by study.sh (the episode length it passes to each run) and summary.py (the figures'
axis labels), so the two read a task's length one way.

    tasks.py TASK    prints TASK's episode in seconds (max_steps / control_hz)
"""

import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
DESCRIPTIONS = os.path.join(HERE, "..", "..", "data", "mujoco")


def task_seconds(task):
    """The task's episode in seconds: its description's max_steps / control_hz (the task's
    name as the CLI spells it, its dashes underscores in the file's name)."""
    path = os.path.join(DESCRIPTIONS, task.replace("-", "_") + ".json")
    with open(path, encoding="utf-8") as f:
        d = json.load(f)
    return d["max_steps"] / d["control_hz"]


def main(argv):
    if len(argv) != 2:
        sys.stderr.write("usage: tasks.py TASK\n")
        return 2
    try:
        print("%g" % task_seconds(argv[1]))
    except (OSError, KeyError, ValueError, ZeroDivisionError) as e:
        sys.stderr.write(f"tasks.py: task {argv[1]!r}: {e}\n")
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
