# SPDX-License-Identifier: MIT
"""Unit tests of benchmarks/paper/car_failures.py (failed car episodes and the pedal presses
against the error in them), on a hand-written trace.

Run: python3 -m unittest discover -s tests/paper -p 'test_*.py' (ctest: paper:stats).
"""

import gzip
import json
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "..", "benchmarks", "paper")
sys.path.insert(0, PAPER)
import car_failures  # noqa: E402

SCRIPT = os.path.join(PAPER, "car_failures.py")


def step(episode, i, target, velocity, action):
    return {"trial": 0, "episode": episode, "step": i, "state": [target, velocity, 0.0, 0.0],
            "action": action, "reward": -10 * abs(velocity - target),
            "next_state": [target, velocity, 0.0, 0.0], "terminal": False, "held": False}


def records(returns, stopped_last=False):
    lines = [{"type": "config"}]
    for e, r in enumerate(returns):
        lines.append({"type": "episode", "episode": e, "return": r,
                      "stopped": stopped_last and e == len(returns) - 1})
    return lines


class CarFailuresTest(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        d = self.dir.name
        # Episode 0 (target 7 from 2): two BRAKE_UP presses 5 and 4.8 m/s below the target, one
        # 0.4 below (inside the margin), one THROTTLE_UP below (not against the error).
        # Episode 1 (target 1 from 6): one THROTTLE_UP 5 m/s above. Episode 2: none.
        trace = [step(0, 1, 7, 2.2, 3), step(0, 0, 7, 2.0, 3), step(0, 2, 7, 6.6, 3),
                 step(0, 3, 7, 3.0, 1), step(1, 0, 1, 6.0, 1), step(1, 1, 1, 5.5, 4),
                 step(2, 0, 5, 5.0, 3)]
        self.trace = os.path.join(d, "run.trace.jsonl")
        self.write(self.trace, trace)
        self.write(os.path.join(d, "run.jsonl"), records([-3000, -900, -50]))
        self.reference = os.path.join(d, "pid.jsonl")
        self.write(self.reference, records([-500, -800, -40]))

    def tearDown(self):
        self.dir.cleanup()

    @staticmethod
    def write(path, lines):
        with open(path, "w", encoding="utf-8") as f:
            f.writelines(json.dumps(x) + "\n" for x in lines)

    def test_failed_episodes_and_presses_against_the_error(self):
        run = car_failures.returns_of(os.path.join(self.dir.name, "run.jsonl"))
        ref = car_failures.returns_of(self.reference)
        rows, totals = car_failures.failures(self.trace, run, ref, 1000.0, 0.5)
        # Episode 0 is 2500 short (failed), episode 1 100 short, episode 2 10 short.
        self.assertEqual(rows, [(0, 2.0, 7, 2500, 2, 0)])
        self.assertEqual(totals["failed"], [1, 2, 0])
        self.assertEqual(totals["other"], [2, 0, 1])
        # A lower cost fails episode 1 too; a shortfall equal to the cost does not fail.
        rows, totals = car_failures.failures(self.trace, run, ref, 100.0, 0.5)
        self.assertEqual([r[0] for r in rows], [0])
        rows, totals = car_failures.failures(self.trace, run, ref, 99.0, 0.5)
        self.assertEqual([r[0] for r in rows], [0, 1])
        self.assertEqual(totals["failed"], [2, 2, 1])

    def test_a_gzipped_trace_reads_the_same(self):
        with open(self.trace, "rb") as f, gzip.open(self.trace + ".gz", "wb") as g:
            g.write(f.read())
        plain = subprocess.run([sys.executable, SCRIPT, "--trace", self.trace, "--reference",
                                self.reference], capture_output=True, text=True, check=True)
        packed = subprocess.run([sys.executable, SCRIPT, "--trace", self.trace + ".gz",
                                 "--reference", self.reference], capture_output=True, text=True,
                                check=True)
        self.assertEqual(plain.stdout, packed.stdout)

    def test_a_stopped_episode_is_left_out(self):
        self.write(os.path.join(self.dir.name, "run.jsonl"),
                   records([-3000, -900, -50], stopped_last=True))
        run = car_failures.returns_of(os.path.join(self.dir.name, "run.jsonl"))
        _, totals = car_failures.failures(self.trace, run, car_failures.returns_of(self.reference),
                                          1000.0, 0.5)
        self.assertEqual(totals["other"][0], 1)

    def test_command_line_prints_the_tables_and_refuses_bad_input(self):
        out = subprocess.run([sys.executable, SCRIPT, "--trace", self.trace, "--reference",
                              self.reference], capture_output=True, text=True, check=True).stdout
        self.assertIn("| 0 | 2 | 7 | 2500 | 2 | 0 |", out)
        self.assertIn("| failed | 1 | 2 (2.00) | 0 (0.00) |", out)
        for bad in (["--cost", "-1"], ["--margin", "nan"]):
            r = subprocess.run([sys.executable, SCRIPT, "--trace", self.trace, "--reference",
                                self.reference, *bad], capture_output=True, text=True, check=False)
            self.assertNotEqual(r.returncode, 0)
            self.assertIn("must be >= 0", r.stderr)
        r = subprocess.run([sys.executable, SCRIPT, "--trace", self.reference, "--reference",
                            self.reference], capture_output=True, text=True, check=False)
        self.assertIn("wants X.trace.jsonl", r.stderr)


if __name__ == "__main__":
    unittest.main()
