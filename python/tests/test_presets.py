# SPDX-License-Identifier: MIT
"""Presets through Python: preset="NAME" on make_env (the environment's part) and make_agent (the
agent's), the CLI's default for texplore on the car, explicit options over a preset's values, and
unknown names as ValueError."""
import pytest

import rtmba


def test_texplore_on_the_car_defaults_to_the_car_preset():
    car = rtmba.make_env("car2to7", seed=1)
    assert car.preset is None
    agent = rtmba.make_agent("texplore", car, seed=1, planner="uct", rollouts=5)
    options = agent.options
    assert options["preset"] == "car"
    assert options["known_reward"] is True
    assert options["preset_values"]["known_reward"] is True
    # The CLI's paper default elsewhere.
    mcar = rtmba.make_env("mcar", seed=1)
    assert rtmba.make_agent("texplore", mcar, seed=1).options["preset"] == "paper"
    assert rtmba.make_agent("qlearner", car, seed=1).options["preset"] == "paper"


def test_car_lag_sets_the_environment_and_the_agent():
    car = rtmba.make_env("carrandom", seed=2, lag=True, hz=2.0, preset="car-lag")
    assert car.preset == "car-lag"
    assert car.observation_space.low.shape == (5,)  # the brake's position observed
    agent = rtmba.make_agent("texplore", car, seed=2, planner="uct", rollouts=5, root_tries=2)
    options = agent.options
    assert options["preset"] == "car-lag"
    assert options["ucb_constant"] == 10.0
    assert options["max_depth"] == 20
    assert options["initial_values"] == "bound"
    assert options["root_tries"] == 2  # given: kept, and left out of preset_values
    assert "root_tries" not in options["preset_values"]
    assert options["preset_values"]["brake_position"] is True
    recs = rtmba.run(car, agent, 1, clock="lockstep")
    assert recs[0]["steps"] == 20


def test_paper_preset_and_explicit_false_flags():
    car = rtmba.make_env("car2to7", seed=3)
    paper = rtmba.make_agent("texplore", car, seed=3, preset="paper")
    assert paper.options["known_reward"] is False
    assert paper.options["preset_values"]["known_reward"] is False
    # known_reward=False given: the car preset leaves it.
    learned = rtmba.make_agent("texplore", car, seed=3, known_reward=False)
    assert learned.options["preset"] == "car"
    assert learned.options["known_reward"] is False
    assert "known_reward" not in learned.options["preset_values"]


def test_unknown_preset_is_a_value_error():
    with pytest.raises(ValueError, match="preset is 'fast', expected one of paper, car, car-lag, many-features"):
        rtmba.make_env("mcar", preset="fast")
    with pytest.raises(ValueError, match="preset is 'fast', expected one of paper, car, car-lag, many-features"):
        rtmba.make_agent("texplore", rtmba.make_env("mcar"), preset="fast")
    with pytest.raises(ValueError, match="preset is 3, expected a str"):
        rtmba.make_agent("texplore", rtmba.make_env("mcar"), preset=3)
