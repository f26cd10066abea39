#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""Checks the summary and the per-episode CSV of the tiny sweep (fig_tiny_sweep.sh, 2 series x
3 trials x 3 episodes): the series and their trials, each mean inside its 95 % CI, the Welch
comparison's episodes, trials and p-value, and a finite CI for every episode.

Usage: check_summary.py TINY.summary.md TINY.episodes.csv (used by sweep_test.sh, slurm_test.sh)
"""
import csv
import math
import re
import sys

summary, csv_path = sys.argv[1:]
text = open(summary, encoding="utf-8").read()
tables = [b.strip().splitlines() for b in re.split(r"\n\s*\n", text) if b.lstrip().startswith("|")]
def table(header_word):
    t = next(t for t in tables if header_word in t[0])
    head = [c.strip() for c in t[0].strip("|").split("|")]
    return [dict(zip(head, (c.strip() for c in row.strip("|").split("|")))) for row in t[2:]]
rows = table("95 % CI ep 1-5")
assert [r["series"] for r in rows] == ["Q-learning", "Dyna (k=100)"], rows
for r in rows:
    assert r["trials"] == "3" and r["episodes"] == "3", r
    m = float(r["return ep 1-5"])
    lo, hi = (float(x) for x in r["95 % CI ep 1-5"].strip("[]").split(","))
    assert lo < m < hi, r
cmp_rows = table("p-value")
assert len(cmp_rows) == 1, cmp_rows
c = cmp_rows[0]
assert c["episodes"] == "1-3" and c["trials A"] == "3" and c["trials B"] == "3", c
p = float(c["p-value"])
assert 0.0 < p <= 1.0, c
assert c["p < 0.05"] in ("yes", "no"), c
eps = list(csv.DictReader(open(csv_path, encoding="utf-8")))
assert len(eps) == 6, eps
for e in eps:
    assert e["trials"] == "3", e
    m, lo, hi = float(e["mean_return"]), float(e["ci95_low"]), float(e["ci95_high"])
    assert lo <= m <= hi and not math.isnan(lo), e
print(f"summary ok: p = {p}, {len(eps)} episode rows")
