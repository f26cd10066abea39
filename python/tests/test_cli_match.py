# SPDX-License-Identifier: MIT
"""Mountain Car through the Python API gives the CLI's episodes for the same seed (a sequential
agent with an iteration budget is reproducible bit for bit)."""
import json
import os
import subprocess

import pytest

import rtmba

CLI = os.environ.get("RTMBA_CLI")


def cli_episodes(tmp_path, args):
    out = tmp_path / "run.jsonl"
    subprocess.run([CLI, "run", *args, "--out", str(out)], check=True)
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    return lines[0], lines[1:]


@pytest.mark.skipif(not CLI, reason="RTMBA_CLI (the rtmba command) not given")
@pytest.mark.parametrize("family,env_options,agent_options,episodes", [
    ("dyna", {"deterministic": True}, {}, 4),
    ("qlearner", {}, {"epsilon": 0.2}, 3),  # the stochastic task: the env seed matters too
    ("sarsa", {}, {"epsilon": 0.2, "lambda": 0.5}, 3),
    ("texplore", {"deterministic": True}, {"planner": "uct", "rollouts": 10, "nmodels": 2}, 2),
    # A real robot's faults (docs/faults.md), seeded from the environment's seed as in the CLI.
    ("dyna", {"deterministic": True, "sensor_noise": 0.01, "obs_delay": 2, "drop_rate": 0.05}, {}, 3),
])
def test_mountain_car_matches_the_cli(tmp_path, family, env_options, agent_options, episodes):
    seed = 11
    args = ["--agent", family, "--env", "mcar", "--episodes", str(episodes), "--seed", str(seed)]
    for k, v in {**env_options, **agent_options}.items():
        opt = "--" + k.replace("_", "-")
        args += [opt] if v is True else [opt, str(v)]
    config, cli = cli_episodes(tmp_path, args)
    env = rtmba.make_env("mcar", seed=seed, **env_options)
    agent = rtmba.make_agent(family, env, seed=seed, **agent_options)
    assert agent.settings == config["settings"]["agent"]
    py = rtmba.run(env, agent, episodes)
    assert [r["return"] for r in py] == [r["return"] for r in cli]
    assert [r["steps"] for r in py] == [r["steps"] for r in cli]
    assert [r.get("dropped_readings") for r in py] == [r.get("dropped_readings") for r in cli]
    counts = lambda stats: {k: v for k, v in stats.items() if "seconds" not in k}  # no timings
    assert [counts(r["stats"]) for r in py] == [counts(r["stats"]) for r in cli]


@pytest.mark.skipif(not CLI, reason="RTMBA_CLI (the rtmba command) not given")
@pytest.mark.parametrize("planner", ["vi", "pi", "sweeping"])
def test_exact_planners_match_the_cli_and_learn_two_rooms(tmp_path, planner):
    seed = 5
    _, cli = cli_episodes(tmp_path, ["--agent", "modelbased", "--env", "tworooms", "--planner",
                                     planner, "--episodes", "2", "--seed", str(seed)])
    env = rtmba.make_env("tworooms", seed=seed)
    agent = rtmba.make_agent("modelbased", env, seed=seed, planner=planner)
    assert agent.settings["planner"] == planner
    py = rtmba.run(env, agent, 2)
    assert [(r["steps"], r["return"]) for r in py] == [(r["steps"], r["return"]) for r in cli]
    # The room's shortest path is 8 steps; the stochastic moves add a few.
    assert py[1]["steps"] <= 20
