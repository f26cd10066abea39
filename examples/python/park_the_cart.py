#!/usr/bin/env python3
# SPDX-License-Identifier: MIT
"""A custom environment written in Python, learned by RTMBA (the threaded TEXPLORE agent), and
its learning curve.

The task: park a cart. It starts at rest near x = -0.5 on the track [-1, 1]; each step it pushes
left, coasts or pushes right (velocity change 0.005 per step, at most 0.05 either way, with a
little friction), and the episode ends when it stands still (|v| < 0.01) within 0.05 of x = 0.5.
Reward -1 per step; an episode is truncated after 300 steps. The environment has the Gymnasium
API (duck-typed: Gymnasium itself is not needed), so rtmba.run() drives it at a fixed control
rate while the agent learns and plans in background threads. The tests in python/tests/ import
ParkTheCart and random_policy_steps from here: one definition of the cart for both.

    PYTHONPATH=build/release/python/package python3 examples/python/park_the_cart.py \\
        --episodes 40 --out park_the_cart.png
"""
import argparse
from types import SimpleNamespace

import numpy as np

import rtmba


class ParkTheCart:
    """The cart to park at x = 0.5 (see the module's docstring): parked within 0.05 of it at a
    speed below `park_speed` (0.01; a larger one makes the task easier: above 0.05, reaching the
    spot is enough)."""

    def __init__(self, max_steps=300, park_speed=0.01):
        self.action_space = SimpleNamespace(n=3)
        self.observation_space = SimpleNamespace(low=np.array([-1.0, -0.05]),
                                                 high=np.array([1.0, 0.05]))
        self.reward_range = (-1.0, -1.0)
        self.max_steps = max_steps
        self.park_speed = park_speed
        self.rng = np.random.default_rng()
        self.x = self.v = 0.0
        self.t = 0

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.x, self.v, self.t = -0.5 + self.rng.uniform(-0.05, 0.05), 0.0, 0
        return np.array([self.x, self.v]), {}

    def parked(self):
        return abs(self.x - 0.5) < 0.05 and abs(self.v) < self.park_speed

    def step(self, action):
        self.v = float(np.clip(0.98 * self.v + 0.005 * (int(action) - 1), -0.05, 0.05))
        self.x += self.v
        if abs(self.x) >= 1.0:  # the ends of the track stop it dead
            self.x, self.v = float(np.sign(self.x)), 0.0
        self.t += 1
        terminated = self.parked()
        return (np.array([self.x, self.v]), -1.0, terminated,
                not terminated and self.t >= self.max_steps, {})

    def seed_experiences(self):
        """One parking transition, so the agent knows the goal exists (as rtmba seeds Mountain
        Car's agent with one goal transition)."""
        return [(np.array([0.5, 0.004]), 1, -1.0, np.array([0.504, 0.0039]), True)]


def random_policy_steps(episodes, seed, **env_options):
    env, rng, steps = ParkTheCart(**env_options), np.random.default_rng(seed), []
    for e in range(episodes):
        env.reset(seed=seed + e)
        for t in range(1, env.max_steps + 1):
            _, _, terminated, truncated, _ = env.step(rng.integers(3))
            if terminated or truncated:
                break
        steps.append(t)
    return steps


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=40)
    p.add_argument("--hz", type=float, default=100.0, help="control rate (fixed clock)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--out", default="park_the_cart.png", help="the learning curve (PNG)")
    args = p.parse_args()

    env = ParkTheCart()
    agent = rtmba.make_agent("texplore", env, seed=args.seed, nstates=25)
    print(f"{agent}: {agent.settings['type']}")
    records = rtmba.run(env, agent, args.episodes, clock="fixed", hz=args.hz, seed=args.seed,
                        on_episode=lambda r: print(f"episode {r['episode']:3d}: {r['steps']:3d} "
                                                   f"steps, act() p99 "
                                                   f"{1e6 * r['act_latency']['p99']:.0f} us"))
    steps = [r["steps"] for r in records]
    chance = random_policy_steps(100, args.seed)
    print(f"last 10 episodes: {np.mean(steps[-10:]):.1f} steps on average; a random policy: "
          f"{np.mean(chance):.1f}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(range(len(steps)), steps, marker="o", ms=3, label="RTMBA (threaded TEXPLORE)")
    ax.axhline(np.mean(chance), color="grey", ls="--", label="random policy (mean)")
    ax.set_xlabel("episode")
    ax.set_ylabel("steps to park (cap 300)")
    ax.set_title(f"Park the cart at {args.hz:g} Hz")
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
