# SPDX-License-Identifier: MIT
"""Run by test_sigint.py: rtmba.run in a long run until SIGINT; prints READY after the first
episode, then on KeyboardInterrupt the time it was caught (time.monotonic, comparable across
processes), then runs one more short episode and prints USABLE."""
import sys
import time

import rtmba
from envs import ParkTheCart

case = sys.argv[1]
if case == "python-fixed":
    env = ParkTheCart(max_steps=20)
    agent = rtmba.make_agent("texplore", env, seed=1, nstates=10)
    kwargs = dict(clock="fixed", hz=200.0)
elif case == "python-realtime":
    env = ParkTheCart(max_steps=20)
    agent = rtmba.make_agent("texplore", env, seed=1, nstates=10, planner="uct", rollouts=10)
    kwargs = dict(clock="realtime", hz=200.0)
else:  # a built-in environment run in C++, a sequential agent; paced, as the Python ones are,
    # so that a loaded machine's scheduling (not the run) does not decide when the process runs
    env = rtmba.make_env("mcar", seed=1)
    agent = rtmba.make_agent("qlearner", env, seed=1)
    kwargs = dict(clock="fixed", hz=1000.0, max_steps=50)


def ready(record):
    if record["episode"] == 0:
        print("READY", flush=True)


try:
    rtmba.run(env, agent, 1000000, on_episode=ready, **kwargs)
    print("FINISHED", flush=True)
except KeyboardInterrupt:
    print("CAUGHT", time.monotonic(), flush=True)
recs = rtmba.run(env, agent, 1, **kwargs)
assert recs[0]["steps"] <= 50
assert agent.health()["ok"]
print("USABLE", flush=True)
