# SPDX-License-Identifier: MIT
"""Unit tests of benchmarks/paper/paperstats.py (the summaries' statistics) and of sweep.py's
trial runner (complete outputs, atomic writes), against values computed by hand.

Run: python3 -m unittest discover -s tests/paper -p 'test_*.py' (ctest: paper:stats).
"""

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
PAPER = os.path.join(HERE, "..", "..", "benchmarks", "paper")
sys.path.insert(0, PAPER)
import paperstats  # noqa: E402
import sweep  # noqa: E402

SWEEP = os.path.join(PAPER, "sweep.py")


def t_sf(t, df, steps=20000):
    """P(T > t) for Student's t with df degrees of freedom, by Simpson's rule on the density
    over [0, t] (independent of scipy): 0.5 - integral."""
    c = math.exp(math.lgamma((df + 1) / 2) - math.lgamma(df / 2)) / math.sqrt(df * math.pi)

    def f(x):
        return c * (1 + x * x / df) ** (-(df + 1) / 2)

    h = t / steps
    s = f(0) + f(t) + sum((4 if i % 2 else 2) * f(i * h) for i in range(1, steps))
    return 0.5 - s * h / 3


def episodes(returns):
    return [{"type": "episode", "trial": 0, "episode": e, "return": r, "steps": 1,
             "wall_seconds": 0.0} for e, r in enumerate(returns)]


class ConfidenceInterval(unittest.TestCase):
    def test_ci_of_one_to_five(self):
        # mean 3, s = sqrt(2.5), t(0.975; 4) = 2.776445 (tables): half-width 2.776445 * s / sqrt(5)
        m, lo, hi, n = paperstats.mean_ci([1.0, 2.0, 3.0, 4.0, 5.0])
        half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)
        self.assertEqual(n, 5)
        self.assertAlmostEqual(m, 3.0, places=12)
        self.assertAlmostEqual(lo, 3.0 - half, places=5)
        self.assertAlmostEqual(hi, 3.0 + half, places=5)
        self.assertAlmostEqual(half, 1.963243, places=5)

    def test_one_value_has_no_interval(self):
        m, lo, hi, n = paperstats.mean_ci([7.0])
        self.assertEqual((m, n), (7.0, 1))
        self.assertTrue(math.isnan(lo) and math.isnan(hi))

    def test_per_episode_windows_each_trial(self):
        trials = [episodes([0, 2, 4]), episodes([2, 4, 6])]
        rows = paperstats.per_episode(trials, "return", window=2)
        # trial curves with a trailing window of 2: [0, 1, 3] and [2, 3, 5]
        self.assertEqual([(n, m) for n, m, _, _ in rows], [(2, 1.0), (2, 2.0), (2, 4.0)])
        # two values a +- 1: s = sqrt(2), t(0.975; 1) = 12.7062 -> half = 12.7062
        self.assertAlmostEqual(rows[0][3] - rows[0][1], 12.7062, places=3)


class WelchTest(unittest.TestCase):
    def test_p_value_equal_sizes_table(self):
        # means 3 and 5, variances 2.5, n = 5: t = -2, Welch df = 8; 2 P(T8 > 2) = 0.0805 (tables)
        t, df, p = paperstats.welch([1, 2, 3, 4, 5], [3, 4, 5, 6, 7])
        self.assertAlmostEqual(t, -2.0, places=12)
        self.assertAlmostEqual(df, 8.0, places=12)
        self.assertAlmostEqual(p, 0.0805, places=4)

    def test_p_value_unequal_variances_by_hand(self):
        a, b = [1, 2, 3, 4, 5], [3, 5, 7, 9, 11]
        # var a = 2.5, var b = 10: se^2 = 0.5 + 2 = 2.5, t = (3 - 7) / sqrt(2.5);
        # Welch df = 2.5^2 / (0.5^2 / 4 + 2^2 / 4) = 5.882...; the pooled test would use df = 8.
        t_hand = -4 / math.sqrt(2.5)
        df_hand = 2.5 ** 2 / (0.5 ** 2 / 4 + 2.0 ** 2 / 4)
        p_hand = 2 * t_sf(abs(t_hand), df_hand)
        t, df, p = paperstats.welch(a, b)
        self.assertAlmostEqual(t, t_hand, places=12)
        self.assertAlmostEqual(df, df_hand, places=12)
        self.assertAlmostEqual(p, p_hand, places=6)
        self.assertNotAlmostEqual(p, 2 * t_sf(abs(t_hand), 8.0), places=3)

    def test_too_few_trials_is_nan(self):
        self.assertTrue(all(math.isnan(x) for x in paperstats.welch([1.0], [2.0, 3.0])))
        self.assertTrue(all(math.isnan(x) for x in paperstats.welch([1.0, 1.0], [2.0, 2.0])))

    def test_compare_uses_exact_episodes(self):
        a = [episodes([10, 0, 0]), episodes([12, 0, 0])]
        b = [episodes([0, 0, 0, 0]), episodes([2, 0, 0, 0])]
        c = paperstats.compare("A", a, "B", b, 1, 5)
        # cut to the 3 episodes every trial has: per-trial means 10/3, 4 vs 0, 2/3
        self.assertEqual((c["first"], c["last"], c["n_a"], c["n_b"]), (1, 3, 2, 2))
        self.assertAlmostEqual(c["mean_a"], 11 / 3, places=12)
        self.assertAlmostEqual(c["mean_b"], 1 / 3, places=12)


class PairedTest(unittest.TestCase):
    def test_pairs_trial_k_with_trial_k(self):
        # Trials whose episodes differ a lot (-100 vs -10) but where A is 1 better in each:
        # Welch's test over the trial means sees no difference, the paired test a sure one.
        a = [episodes([-99.0, -99.0]), episodes([-9.0, -9.0]), episodes([-49.5, -49.5])]
        b = [episodes([-100.0, -100.0]), episodes([-10.0, -10.0]), episodes([-50.0, -50.0])]
        c = paperstats.paired("A", a, "B", b, 1, 2)
        self.assertEqual((c["test"], c["n_a"], c["n_b"], c["df"]), ("paired", 3, 3, 2.0))
        # differences 1, 1, 0.5: mean 5/6, sd sqrt(1/12), t = (5/6) / (sd / sqrt(3)) = 5
        self.assertAlmostEqual(c["t"], 5.0, places=9)
        self.assertAlmostEqual(c["p"], 0.0377489, places=5)
        self.assertGreater(paperstats.compare("A", a, "B", b, 1, 2)["p"], 0.9)

    def test_only_the_trials_both_have_and_nan_without_variance(self):
        a = [episodes([-1.0]), episodes([-2.0]), episodes([-3.0])]
        b = [episodes([-2.0]), episodes([-3.0])]
        c = paperstats.paired("A", a, "B", b, 1, 1)
        self.assertEqual((c["n_a"], c["n_b"]), (2, 2))
        self.assertTrue(math.isnan(c["t"]) and math.isnan(c["p"]))  # both differences 1
        self.assertTrue(math.isnan(paperstats.paired("A", a[:1], "B", b[:1], 1, 1)["p"]))


class SignificantFromTest(unittest.TestCase):
    @staticmethod
    def window(first, p, a, b):
        return {"first": first, "p": p, "mean_a": a, "mean_b": b}

    def test_first_window_of_the_last_run_of_significant_leads(self):
        w = self.window
        # ahead but not significant, significant, behind (significant), then two significant
        # leads: the run that lasts to the end starts at episode 151
        ws = [w(1, 0.2, -5, -6), w(51, 0.01, -5, -6), w(101, 0.01, -7, -6),
              w(151, 0.04, -5, -6), w(201, 0.001, -4, -6)]
        self.assertEqual(paperstats.significant_from(ws), 151)

    def test_none_unless_the_last_window_is_a_significant_lead(self):
        w = self.window
        self.assertIsNone(paperstats.significant_from([w(1, 0.01, -5, -6), w(51, 0.06, -5, -6)]))
        self.assertIsNone(paperstats.significant_from([w(1, float("nan"), -5, -6)]))
        self.assertIsNone(paperstats.significant_from([w(1, 0.01, -7, -6)]))
        self.assertIsNone(paperstats.significant_from([]))


class RatioTest(unittest.TestCase):
    def test_ratio_pairs_trial_k_with_trial_k(self):
        a = [episodes([-20, -40]), episodes([-30, -30])]
        b = [episodes([-10, -10]), episodes([-20, -10])]
        r = paperstats.ratio("A", a, "B", b, 1, 2)
        # per trial: -30 / -10 = 3, -30 / -15 = 2; means -30 / -12.5
        self.assertEqual(r["n"], 2)
        self.assertEqual(r["per_trial"], [3.0, 2.0])
        self.assertAlmostEqual(r["ratio"], 30 / 12.5, places=12)

    def test_ratio_compares_only_the_trials_both_have(self):
        a = [episodes([-20, -40])]
        b = [episodes([-10, -10]), episodes([-100, -100])]
        r = paperstats.ratio("A", a, "B", b, 1, 2)
        # trial 0 only: -30 / -10; B's second trial (other episodes) is not in B's mean
        self.assertEqual(r["n"], 1)
        self.assertEqual(r["mean_b"], -10)
        self.assertAlmostEqual(r["ratio"], 3.0, places=12)


class RatioByDirectionTest(unittest.TestCase):
    @staticmethod
    def car(returns, starts_targets=None):
        eps = episodes(returns)
        for e, st in zip(eps, starts_targets or []):
            e["start_velocity"], e["target_velocity"] = st
        return eps

    def test_episodes_grouped_by_the_reference_start_and_target(self):
        kinds = [(2, 7), (7, 2), (5, 5), (0, 11)]  # up, down, hold, up
        ref = [self.car([-1, -1, -1, -1], kinds), self.car([-1, -1], [(9, 1), (3, 4)])]
        a = [self.car([-30, -20, -4, -90]), self.car([-50, -10])]
        b = [self.car([-10, -20, -2, -30]), self.car([-25, -10])]
        rows = paperstats.ratio_by_direction("A", a, "B", b, ref, 1, 2)
        # episodes 1-2: trial 0 up (-30 / -10), down (-20 / -20); trial 1 down (-50 / -25),
        # up (-10 / -10)
        by = {r["direction"]: r for r in rows}
        self.assertEqual(sorted(by), ["slow down", "speed up"])
        self.assertEqual(by["speed up"]["n"], 2)
        self.assertAlmostEqual(by["speed up"]["ratio"], 40 / 20, places=12)
        self.assertAlmostEqual(by["slow down"]["ratio"], 70 / 45, places=12)
        self.assertAlmostEqual(by["slow down"]["mean_a"], -35, places=12)
        # Trial 0 alone, episodes 1-4 (trial 1 is too short: refused).
        rows = paperstats.ratio_by_direction("A", a[:1], "B", b[:1], ref[:1], 1, 4)
        by = {r["direction"]: r for r in rows}
        self.assertAlmostEqual(by["speed up"]["ratio"], 120 / 40, places=12)
        self.assertAlmostEqual(by["hold"]["ratio"], 2.0, places=12)
        with self.assertRaises(SystemExit):
            paperstats.ratio_by_direction("A", a, "B", b, ref, 1, 4)

    def test_specs_are_split_and_malformed_ones_refused(self):
        self.assertEqual(paperstats.labels_and_range("--x", "A|B|REF|51-100", "A|B|REF"),
                         (["A", "B", "REF"], 51, 100))
        for bad in ("A|B|51-100", "A|B|C|x", "A|B|C|100-51", "A|B|C|0-5", "A|B|C|D|1-2"):
            with self.assertRaises(SystemExit):
                paperstats.labels_and_range("--x", bad, "A|B|REF")

    def test_a_reference_without_velocities_is_refused(self):
        a = [self.car([-1, -2])]
        with self.assertRaises(SystemExit) as cm:
            paperstats.ratio_by_direction("A", a, "B", a, a, 1, 2)
        self.assertIn("start_velocity", str(cm.exception))


class ShortfallTest(unittest.TestCase):
    def test_episodes_short_by_more_than_the_cost_are_counted_and_left_out(self):
        a = [episodes([-10, -500, -20, -30]), episodes([-10, -10, -10, -10])]
        b = [episodes([-12, -100, -20, -10]), episodes([-20, -20, -10, -10])]
        r = paperstats.shortfalls("A", a, "B", b, 1, 4, 100.0)
        # trial 0: episode 2 is 400 short (counted), episode 4 only 20; trial 1 none
        self.assertEqual(r["short"], [1, 0])
        self.assertEqual(r["excess"], 400.0)
        self.assertEqual(r["difference"], (142 - 560) * -1 + (60 - 40) * -1)
        self.assertAlmostEqual(r["per_trial"][0], 560 / 142, places=12)
        self.assertAlmostEqual(r["per_trial_without"][0], 60 / 42, places=12)
        self.assertAlmostEqual(r["per_trial_without"][1], 40 / 60, places=12)
        # A shortfall of exactly the cost is not counted.
        self.assertEqual(paperstats.shortfalls("A", a, "B", b, 1, 4, 400.0)["short"], [0, 0])

    def test_specs_are_split_and_malformed_ones_refused(self):
        self.assertEqual(paperstats.shortfall_spec("A|B|1000|50"), (["A", "B"], 1000.0, 50))
        for bad in ("A|B|50", "A|B|-1|50", "A|B|nan|50", "A|B|10|0", "A|B|x|5", "A|B|C|1|2"):
            with self.assertRaises(SystemExit) as cm:
                paperstats.shortfall_spec(bad)
            self.assertIn("--shortfalls wants A|B|COST|W", str(cm.exception))


class WindowedSpecs(unittest.TestCase):
    def load(self, *specs):
        """load() of series A (5 episodes of -2) and B (4 of -1) with the given options."""
        with tempfile.TemporaryDirectory() as d:
            for name, returns in (("a", [-2.0] * 5), ("b", [-1.0] * 4)):
                with open(os.path.join(d, name + ".jsonl"), "w", encoding="utf-8") as f:
                    f.writelines(json.dumps(r) + "\n" for r in episodes(returns))
            ap = argparse.ArgumentParser()
            paperstats.add_arguments(ap)
            args = ap.parse_args(["--series", f"A={d}/a.jsonl", "--series", f"B={d}/b.jsonl",
                                  "--title", "t", *specs])
            return paperstats.load(args)

    def test_windows_cover_the_episodes_both_series_have(self):
        *_, comparisons, ratios = self.load("--ratio-windows", "A|B|2",
                                            "--compare-windows", "B|A|2")
        self.assertEqual([(r["a"], r["first"], r["last"], r["ratio"]) for r in ratios],
                         [("A", 1, 2, 2.0), ("A", 3, 4, 2.0)])
        self.assertEqual([(c["a"], c["first"], c["last"], c["window"]) for c in comparisons],
                         [("B", 1, 2, 2), ("B", 3, 4, 2)])
        *_, comparisons, _ = self.load("--paired-windows", "A|B|2")
        self.assertEqual([(c["test"], c["first"], c["last"]) for c in comparisons],
                         [("paired", 1, 2), ("paired", 3, 4)])

    def test_malformed_specs_and_unknown_labels_are_refused(self):
        self.assertEqual(paperstats.labels_and_window("--x", "A|B|50"), (["A", "B"], 50))
        for option in ("--ratio-windows", "--compare-windows", "--paired-windows"):
            for bad in ("A|B|0", "A|B", "A|B|x", "A|B|-1", "A|B|C|2"):
                with self.assertRaises(SystemExit) as cm:
                    self.load(option, bad)
                self.assertIn(option + " wants A|B|W", str(cm.exception))
            with self.assertRaises(SystemExit) as cm:
                self.load(option, "A|C|2")
            self.assertIn("no series labelled 'C'", str(cm.exception))


class SweepTrial(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.TemporaryDirectory()
        self.out = os.path.join(self.dir.name, "s.t0.jsonl")

    def tearDown(self):
        self.dir.cleanup()

    def trial(self, script):
        """Runs `sweep.py trial` on a shell script standing in for rtmba (it gets --out TMP)."""
        cmd = [sys.executable, SWEEP, "trial", "--series", "s", "--trial", "0", "--episodes",
               "2", "--out", self.out, "--", "sh", "-c", script, "sh"]
        return subprocess.run(cmd, capture_output=True, text=True, check=False)

    def write_ok(self):
        lines = [{"type": "config", "episodes": 2, "trials": 1}] + episodes([1, 2])
        return "printf '%s\\n' " + " ".join(
            "'" + json.dumps(x) + "'" for x in lines) + ' > "$2"'

    def test_complete_output_is_renamed_into_place_then_skipped(self):
        r = self.trial(self.write_ok())
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("done", r.stdout)
        self.assertEqual(os.listdir(self.dir.name), ["s.t0.jsonl"])
        r = self.trial("echo must not run >&2; exit 7")
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("complete, skipped", r.stdout)

    def test_killed_run_leaves_nothing_that_looks_complete(self):
        partial = self.write_ok().replace(' > "$2"', ' | head -n 2 > "$2"') + "; kill -9 $$"
        r = self.trial(partial)
        self.assertEqual(r.returncode, 1)
        self.assertFalse(os.path.exists(self.out))
        self.assertEqual([f for f in os.listdir(self.dir.name) if "part" in f], [])

    def test_output_of_another_seed_or_agent_is_not_complete(self):
        with open(self.out, "w", encoding="utf-8") as f:
            for rec in [{"type": "config", "episodes": 2, "trials": 1, "seed": 1,
                         "agent": "dyna"}] + episodes([1, 2]):
                f.write(json.dumps(rec) + "\n")
        run = ["rtmba", "run", "--agent", "dyna", "--episodes", "2"]
        self.assertTrue(sweep.output_complete(self.out, 2, run + ["--seed", "1"]))
        self.assertFalse(sweep.output_complete(self.out, 2, run + ["--seed", "2"]))
        self.assertFalse(sweep.output_complete(self.out, 3, run + ["--seed", "1"]))
        self.assertFalse(sweep.output_complete(
            self.out, 2, ["rtmba", "run", "--agent", "qlearner", "--seed", "1"]))

    def test_short_output_of_a_successful_run_fails(self):
        r = self.trial(self.write_ok().replace(' > "$2"', ' | head -n 2 > "$2"'))
        self.assertEqual(r.returncode, 1)
        self.assertIn("not 2 episodes", r.stderr)
        self.assertFalse(os.path.exists(self.out))


if __name__ == "__main__":
    unittest.main()
