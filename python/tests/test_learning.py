# SPDX-License-Identifier: MIT
"""A Python environment (the example's cart, examples/python/park_the_cart.py, where reaching the
spot at any speed parks it) learned by the threaded TEXPLORE agent (RTMBA): its steps per episode
fall well below a random policy's (last 5 of 15 episodes 26-30 steps against 184, Release)."""
import numpy as np
import pytest

import rtmba
from envs import ParkTheCart, random_policy_steps

EPISODES = 15


@pytest.mark.slow
def test_threaded_texplore_learns_to_park_the_python_cart():
    env = ParkTheCart(park_speed=1.0)
    # As the example runs it, for fewer episodes; parking at rest needs more of them (some runs
    # still end at the 300-step cap after 15).
    agent = rtmba.make_agent("texplore", env, seed=1, nstates=25)
    assert agent.threaded
    recs = rtmba.run(env, agent, EPISODES, clock="fixed", hz=100.0, seed=1)
    steps = [r["steps"] for r in recs]
    random_steps = random_policy_steps(50, 1, park_speed=1.0)
    learned, chance = np.mean(steps[-5:]), np.mean(random_steps)
    print(f"texplore steps per episode {steps}; last 5 mean {learned:.1f}; "
          f"random policy mean {chance:.1f} over 50 episodes")
    assert learned < 0.4 * chance
    assert agent.health()["ok"]
