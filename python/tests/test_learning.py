# SPDX-License-Identifier: MIT
"""A Python environment learned by the threaded TEXPLORE agent (RTMBA): its steps per episode
fall well below a random policy's."""
import numpy as np
import pytest

import rtmba
from envs import Cart

EPISODES = 15


def random_policy_steps(episodes, seed):
    env, rng = Cart(), np.random.default_rng(seed)
    steps = []
    for e in range(episodes):
        env.reset(seed=seed + e)
        for t in range(1, env.max_steps + 1):
            _, _, terminated, truncated, _ = env.step(rng.integers(3))
            if terminated or truncated:
                break
        steps.append(t)
    return steps


@pytest.mark.slow
def test_threaded_texplore_learns_a_python_cart():
    env = Cart()
    agent = rtmba.make_agent("texplore", env, seed=1, nstates=20)
    assert agent.threaded
    recs = rtmba.run(env, agent, EPISODES, clock="fixed", hz=100.0, seed=1)
    steps = [r["steps"] for r in recs]
    random_steps = random_policy_steps(50, 1)
    learned, chance = np.mean(steps[-5:]), np.mean(random_steps)
    print(f"texplore steps per episode {steps}; last 5 mean {learned:.1f}; "
          f"random policy mean {chance:.1f} over 50 episodes")
    assert learned < 0.4 * chance
    assert agent.health()["ok"]
