# SPDX-License-Identifier: MIT
"""Small environments with the Gymnasium API (duck-typed: no Gymnasium needed) for the tests."""
from types import SimpleNamespace

import numpy as np


class Cart:
    """A 1-D cart on the track [-1, 1]: push left, coast or push right (actions 0, 1, 2), which
    changes its velocity by 0.01 per step (at most 0.1 either way); it stops dead at the left
    end. An episode starts near x = -0.5 at rest and ends (terminated) when x >= 0.9, or is
    truncated after `max_steps` steps. Reward -1 per step. Pushing right all the way takes 19
    steps; a random policy takes about 100 (half its episodes run out of steps)."""

    def __init__(self, max_steps=200):
        self.action_space = SimpleNamespace(n=3)
        self.observation_space = SimpleNamespace(low=np.array([-1.0, -0.1]),
                                                 high=np.array([1.0, 0.1]))
        self.reward_range = (-1.0, -1.0)
        self.max_steps = max_steps
        self.rng = np.random.default_rng(0)
        self.x = self.v = 0.0
        self.t = 0

    def _obs(self):
        return np.array([self.x, self.v])

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.x = -0.5 + self.rng.uniform(-0.05, 0.05)
        self.v = 0.0
        self.t = 0
        return self._obs(), {}

    def seed_experiences(self):
        """One goal transition, as Mountain Car seeds its agent: the agent knows the goal
        exists before it first reaches it."""
        return [(np.array([0.85, 0.08]), 2, -1.0, np.array([0.94, 0.09]), True)]

    def step(self, action):
        self.v = min(0.1, max(-0.1, self.v + 0.01 * (int(action) - 1)))
        self.x += self.v
        if self.x <= -1.0:
            self.x, self.v = -1.0, 0.0
        self.x = min(self.x, 1.0)
        self.t += 1
        terminated = self.x >= 0.9
        truncated = not terminated and self.t >= self.max_steps
        return self._obs(), -1.0, terminated, truncated, {}


class OneState:
    """One state, two actions with rewards -1 and -1.5, episodes of one step that end
    terminated (terminal=True) or truncated: what the agent learns depends on which."""

    def __init__(self, terminal):
        self.action_space = SimpleNamespace(n=2)
        self.observation_space = SimpleNamespace(low=np.array([0.0]), high=np.array([1.0]))
        self.reward_range = (-1.5, -1.0)
        self.terminal = terminal
        self.actions = []

    def reset(self, seed=None):
        return np.array([0.5]), {}

    def step(self, action):
        self.actions.append(int(action))
        r = -1.0 if action == 0 else -1.5
        return np.array([0.5]), r, self.terminal, not self.terminal, {}
