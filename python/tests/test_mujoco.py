# SPDX-License-Identifier: MIT
"""The MuJoCo environments through make_env (docs/mujoco.md): a task under its baseline, and a
user's own model by its description file; skipped when the module was built without MuJoCo."""
import json
import os

import pytest

import rtmba

pytestmark = pytest.mark.skipif("mujoco" not in rtmba.envs(),
                                reason="built without the MuJoCo component")


def test_the_pendulum_swings_up_under_its_baseline():
    env = rtmba.make_env("mujoco-pendulum", seed=2)
    assert env.action_space.n == 5
    assert env.settings["control_hz"] == 50
    agent = rtmba.make_agent("mjcontrol", env)
    recs = rtmba.run(env, agent, 1, clock="lockstep")
    assert recs[0]["steps"] == 500 and recs[0]["return"] > 350


def test_a_users_own_model_by_its_description(tmp_path):
    data = os.path.dirname(rtmba.make_env("mujoco-pendulum").settings["model"])
    desc = json.load(open(os.path.join(data, "pendulum.json")))
    desc["actions"]["levels"]["torque"] = [-2, 2]
    del desc["model"]
    path = tmp_path / "mine.json"
    path.write_text(json.dumps(desc))
    env = rtmba.make_env("mujoco", seed=1, mjdesc=str(path),
                         mjcf=os.path.join(data, "pendulum.xml"))
    assert env.action_space.n == 2
    obs, _ = env.reset()
    obs2, r, terminated, truncated, _ = env.step(1)
    assert obs2.shape == (2,) and not terminated
    with pytest.raises(ValueError, match="--env mujoco needs --mjdesc"):
        rtmba.make_env("mujoco")
