# SPDX-License-Identifier: MIT
"""Unit tests of how benchmarks/paper/paperstats.py reads the committed results: gzipped JSON
lines, the ticks held because the world thread ran late in the summary table, and the build of
every file of a series in the summary's provenance.

Run: python3 -m unittest discover -s tests/paper -p 'test_*.py' (ctest: paper:stats).
"""

import argparse
import gzip
import json
import os
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "benchmarks", "paper"))
import paperstats  # noqa: E402


def config(commit="c0ffee", dirty=False):
    return {"type": "config", "commit": commit, "dirty": dirty}


def episode(trial, e, ret, **extra):
    rec = {"type": "episode", "trial": trial, "episode": e, "return": ret, "steps": 10,
           "wall_seconds": 1.0, "deadline_misses": 1}
    rec.update(extra)
    return rec


def write(path, records):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "wt", encoding="utf-8") as f:
        f.writelines(json.dumps(r) + "\n" for r in records)


def summary_of(d, *series):
    """The summary paperstats writes for --series specs `series` (LABEL=GLOB) in directory d."""
    ap = argparse.ArgumentParser()
    paperstats.add_arguments(ap)
    args = ap.parse_args([x for spec in series for x in ("--series", spec)] + ["--title", "t"])
    path = os.path.join(d, "s.summary.md")
    paperstats.write_outputs(args, path, "test")
    with open(path, encoding="utf-8") as f:
        return f.read()


def row_of(summary, label):
    """The cells of the series table's row of `label`, with the header's names as keys."""
    lines = summary.splitlines()
    header = next(line for line in lines if line.startswith("| series | trials"))
    row = next(line for line in lines if line.startswith(f"| {label} |"))
    names = [c.strip() for c in header.strip("|").split("|")]
    cells = [c.strip() for c in row.strip("|").split("|")]
    return dict(zip(names, cells))


class GzippedOutputs(unittest.TestCase):
    def test_gzipped_files_are_read_like_plain_ones(self):
        with tempfile.TemporaryDirectory() as d:
            write(f"{d}/r.t0.jsonl", [config(), episode(0, 0, -1.0), episode(0, 1, -3.0)])
            write(f"{d}/r.t1.jsonl.gz", [config(), episode(1, 0, -5.0), episode(1, 1, -7.0)])
            configs, trials = paperstats.read_trials(f"{d}/r.t*.jsonl")
            self.assertEqual(configs, [(f"{d}/r.t0.jsonl", config()),
                                       (f"{d}/r.t1.jsonl.gz", config())])
            self.assertEqual([[r["return"] for r in t] for t in trials], [[-1.0, -3.0],
                                                                          [-5.0, -7.0]])

    def test_a_plain_file_stands_for_its_gzipped_copy(self):
        with tempfile.TemporaryDirectory() as d:
            write(f"{d}/r.t0.jsonl", [config(), episode(0, 0, -1.0)])
            write(f"{d}/r.t0.jsonl.gz", [config(), episode(0, 0, -9.0)])
            _, trials = paperstats.read_trials(f"{d}/r.t*.jsonl")
            self.assertEqual([[r["return"] for r in t] for t in trials], [[-1.0]])
            self.assertEqual(paperstats.series_files(f"{d}/r.t*.jsonl"), [f"{d}/r.t0.jsonl"])

    def test_no_file_names_both_patterns(self):
        with tempfile.TemporaryDirectory() as d:
            with self.assertRaises(SystemExit) as cm:
                paperstats.read_trials(f"{d}/none.t*.jsonl")
            self.assertIn("none.t*.jsonl.gz", str(cm.exception))


class HeldTicks(unittest.TestCase):
    def test_held_ticks_and_overruns_stand_beside_the_misses(self):
        with tempfile.TemporaryDirectory() as d:
            write(f"{d}/a.t0.jsonl", [config(), episode(0, 0, -1.0, held_steps=3, clock_overruns=0),
                                      episode(0, 1, -1.0, held_steps=1, clock_overruns=2)])
            write(f"{d}/b.t0.jsonl", [config(), episode(0, 0, -1.0), episode(0, 1, -1.0)])
            s = summary_of(d, f"A={d}/a.t*.jsonl", f"B={d}/b.t*.jsonl")
            a, b = row_of(s, "A"), row_of(s, "B")
            held = "ticks held (world thread late) per episode"
            self.assertEqual(a["deadline misses per episode"], "1.0")
            self.assertEqual(a[held], "2.0")
            self.assertEqual(a["clock overruns per episode"], "1.0")
            # Records from before the fields existed: not recorded, not 0.
            self.assertEqual((b[held], b["clock overruns per episode"]), ("-", "-"))


class Provenance(unittest.TestCase):
    def test_every_build_of_a_series_is_named_with_its_trials(self):
        with tempfile.TemporaryDirectory() as d:
            for k, (commit, dirty) in enumerate([("aaa", False), ("bbb", True), ("aaa", False)]):
                write(f"{d}/r.t{k}.jsonl.gz", [config(commit, dirty), episode(k, 0, -1.0)])
            configs, _ = paperstats.read_trials(f"{d}/r.t*.jsonl")
            phrase = paperstats.data_provenance(f"{d}/r.t*.jsonl", configs)
            self.assertEqual(phrase, "commit aaa, clean tree for t0, t2; commit bbb, dirty tree "
                             "(uncommitted changes) for t1 (rtmba binaries)")
            self.assertIn("dirty tree (uncommitted changes) for t1",
                          summary_of(d, f"R={d}/r.t*.jsonl"))

    def test_one_build_is_one_phrase(self):
        with tempfile.TemporaryDirectory() as d:
            for k in range(2):
                write(f"{d}/r.t{k}.jsonl", [config("aaa", False), episode(k, 0, -1.0)])
            configs, _ = paperstats.read_trials(f"{d}/r.t*.jsonl")
            self.assertEqual(paperstats.data_provenance(f"{d}/r.t*.jsonl", configs),
                             "commit aaa, clean tree (rtmba binary)")


if __name__ == "__main__":
    unittest.main()
