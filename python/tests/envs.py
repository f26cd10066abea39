# SPDX-License-Identifier: MIT
"""Small environments with the Gymnasium API (duck-typed: no Gymnasium needed) for the tests.
The cart is the example's (examples/python/park_the_cart.py): one definition for both."""
import os
import sys
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..",
                                "examples", "python"))
from park_the_cart import ParkTheCart, random_policy_steps  # noqa: E402,F401  (re-exported)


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
