# SPDX-License-Identifier: MIT
"""nstates per feature, the default grid of a many-feature environment and max_cells
(docs/python.md, docs/models.md#planning-memory)."""
from types import SimpleNamespace

import numpy as np
import pytest

import rtmba


class Reach:
    """A point in [-1, 1]^n moved by 2n + 1 actions (each coordinate up or down, or stay),
    reward -1 a step, done within 0.2 of the origin, truncated after 60 steps."""

    def __init__(self, n):
        self.n = n
        self.action_space = SimpleNamespace(n=2 * n + 1)
        self.observation_space = SimpleNamespace(low=-np.ones(n), high=np.ones(n))
        self.reward_range = (-1.0, -1.0)
        self.x = np.zeros(n)
        self.t = 0

    def reset(self, seed=None):
        self.x = np.full(self.n, 0.6)
        self.t = 0
        return self.x.copy(), {}

    def step(self, action):
        if action > 0:
            k = (action - 1) // 2
            self.x[k] = np.clip(self.x[k] + (0.2 if action % 2 else -0.2), -1.0, 1.0)
        self.t += 1
        done = bool(np.all(np.abs(self.x) < 0.2))
        return self.x.copy(), -1.0, done, not done and self.t >= 60, {}


def bins_of(agent):
    return [axis["bins"] for axis in agent.settings["state_space"]]


def test_nstates_takes_one_count_or_one_per_feature():
    env = rtmba.make_env("energy")
    assert bins_of(rtmba.make_agent("qlearner", env, nstates=[4, 5, 6])) == [4, 5, 6]
    assert bins_of(rtmba.make_agent("qlearner", env, nstates=7)) == [7, 7, 7]
    assert rtmba.make_agent("qlearner", env, nstates=[4, 5, 6]).options["nstates"] == [4, 5, 6]
    with pytest.raises(ValueError, match="2 bin counts, expected 1 or 3"):
        rtmba.make_agent("qlearner", env, nstates=[4, 5])
    with pytest.raises(ValueError, match="nstates"):
        rtmba.make_agent("qlearner", env, nstates=[4, 0, 6])
    with pytest.raises(ValueError, match="nstates"):
        rtmba.make_agent("qlearner", env, nstates=[4, "5", 6])


def test_a_many_feature_environment_gets_a_coarser_default_grid():
    assert bins_of(rtmba.make_agent("texplore", Reach(2), planner="uct", rollouts=5)) == [100] * 2
    assert bins_of(rtmba.make_agent("texplore", Reach(4), planner="uct", rollouts=5)) == [10] * 4
    assert bins_of(rtmba.make_agent("texplore", Reach(14), planner="uct", rollouts=5)) == [5] * 14


def test_max_cells_caps_the_planners_table_on_a_fine_14_feature_grid():
    env = Reach(14)
    agent = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=5, max_depth=10,
                             nstates=20, max_cells=200)
    assert agent.options["max_cells"] == 200
    recs = rtmba.run(env, agent, 1, clock="lockstep", seed=2)
    stats = recs[0]["stats"]
    assert stats["planner.table_cells"] <= 200
    assert stats["planner.table_evicted"] > 0


def test_max_new_cells_bounds_the_cells_added_per_step():
    env = Reach(14)
    agent = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=40, max_depth=20,
                             nstates=20, max_new_cells=2)
    assert agent.options["max_new_cells"] == 2
    recs = rtmba.run(env, agent, 1, clock="lockstep", seed=2)
    # At most 2 new cells per step, where 40 rollouts of up to 21 steps would write hundreds.
    assert recs[0]["stats"]["planner.table_cells"] <= 2 * recs[0]["steps"]
    with pytest.raises(ValueError, match=r"--max-new-cells is -1, expected a value in \[0, 1000000\]"):
        rtmba.make_agent("texplore", env, planner="uct", max_new_cells=-1)


def test_root_min_rollouts_is_an_option_no_preset_sets():
    env = Reach(6)
    agent = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=40, max_depth=20,
                             root_min_rollouts=3)
    assert agent.options["root_min_rollouts"] == 3
    recs = rtmba.run(env, agent, 1, clock="lockstep", seed=2)
    assert recs[0]["steps"] > 0
    many = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=40,
                            preset="many-features")
    assert many.options["preset_values"]["root_min_rollouts"] == 0
    assert many.options["preset_values"]["explore"] == "variancenovelty"
    assert many.options["preset_values"]["n"] == 0.05
    with pytest.raises(ValueError,
                       match=r"--root-min-rollouts is 1000001, expected a value in \[0, 1000000\]"):
        rtmba.make_agent("texplore", env, planner="uct", root_min_rollouts=1000001)


def test_plan_ahead_is_an_option_of_the_threaded_planners_no_preset_sets():
    env = Reach(6)
    agent = rtmba.make_agent("texplore", env, seed=1, planner="parallel-uct", plan_ahead=True)
    assert agent.options["plan_ahead"] is True
    assert agent.threaded
    many = rtmba.make_agent("texplore", env, seed=1, planner="parallel-uct",
                            preset="many-features")
    assert many.options["plan_ahead"] is False
    assert many.options["preset_values"]["plan_ahead"] is False
    with pytest.raises(ValueError, match=r"--plan-ahead applies only to the threaded UCT"):
        rtmba.make_agent("texplore", env, planner="uct", plan_ahead=True)
