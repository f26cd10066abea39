# SPDX-License-Identifier: MIT
"""The module's API: environments and agents by their CLI names, the protocol calls, stats and
health, rtmba.run's records, and bad input as ValueError."""
import time

import numpy as np
import pytest

import rtmba
from envs import OneState, ParkTheCart

CLI_EPISODE_KEYS = ["type", "trial", "episode", "return", "steps", "terminal", "stopped",
                    "wall_seconds",
                    "act_latency", "deadline_misses", "held_steps", "late_answers",
                    "max_lateness", "clock_overruns", "stats"]


def test_import_and_names():
    assert rtmba.__version__
    # With the MuJoCo component (docs/mujoco.md) its tasks and baselines follow.
    mujoco = "mujoco" in rtmba.envs()
    assert rtmba.families() == ["qlearner", "dyna", "texplore", "rmax", "modelbased", "sarsa",
                                "pid", "savedpolicy"] + (["mjcontrol"] if mujoco else [])
    assert rtmba.envs() == ["mcar", "car2to7", "car7to2", "carrandom", "taxi", "tworooms",
                            "fourrooms", "energy", "fuelworld", "cartpole", "stocks",
                            "lightworld"] + (
        ["mujoco-pendulum", "mujoco-cartpole", "mujoco-cartpole-swingup", "mujoco-acrobot",
         "mujoco-reacher", "mujoco"] if mujoco else [])


def test_grid_domains_build_with_their_options():
    taxi = rtmba.make_env("taxi", seed=3, reference_rng=True)
    assert taxi.action_space.n == 6
    assert taxi.observation_space.low.tolist() == [0.0, 0.0, 0.0, 0.0]
    assert taxi.observation_space.high.tolist() == [4.0, 4.0, 4.0, 3.0]
    assert taxi.settings["reference_rng"] is True
    rooms = rtmba.make_env("tworooms", seed=1, deterministic=True, delay=2)
    assert rooms.settings["delay"] == 2 and rooms.settings["stochastic"] is False
    obs, _ = rooms.reset()
    _, r, terminated, _, _ = rooms.step(3)  # the delay's first step applies no action
    assert r == 0.0 and not terminated and rooms.observation.tolist() == obs.tolist()
    assert rtmba.make_env("energy").observation_space.high.tolist() == [10.0, 10.0, 20.0]
    assert rtmba.make_env("fourrooms").action_space.n == 4


def test_builtin_env_has_the_gymnasium_api():
    env = rtmba.make_env("mcar", seed=1, deterministic=True)
    assert env.action_space.n == 3
    assert env.observation_space.low.shape == (2,)
    obs, info = env.reset()
    assert obs.tolist() == [0.0, 0.0] and info == {}  # the deterministic start
    obs2, r, terminated, truncated, _ = env.step(2)
    assert r == -1.0 and not terminated and not truncated
    assert obs2.shape == (2,) and env.observation.tolist() == obs2.tolist()
    assert env.settings["stochastic"] is False


def test_agent_options_map_onto_the_cli_options():
    env = rtmba.make_env("mcar", deterministic=True)
    a = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=50, nmodels=3)
    assert not a.threaded
    assert a.options["planner"] == "uct" and a.options["rollouts"] == 50
    assert a.options["nmodels"] == 3
    assert a.settings["type"] == "SequentialAgent<RandomForest, UCT>"
    t = rtmba.make_agent("texplore", env, planner_threads=2)
    assert t.threaded and t.settings["planner_threads"] == 2
    assert t.settings["type"] == "ThreadedRTMBA<RandomForest, UCT>"
    q = rtmba.make_agent("qlearner", env, threaded=True, alpha=0.5)
    assert q.threaded and q.options["alpha"] == 0.5
    assert rtmba.make_agent("rmax", env).settings["type"] == "SequentialAgent<TabularModel, ValueIteration>"


def test_protocol_calls_take_arrays_and_sequences():
    env = rtmba.make_env("mcar", deterministic=True)
    for family in ["qlearner", "texplore"]:
        a = rtmba.make_agent(family, env, seed=2)
        act = a.first_action(np.array([-0.5, 0.0]))
        assert 0 <= act < 3
        act = a.next_action(-1.0, [-0.49, 0.001])
        assert 0 <= act < 3
        act = a.next_action(-1.0, (-0.48, 0.002))
        a.last_action(0.0)
        s = a.stats()
        assert isinstance(s, dict) and all(isinstance(v, float) for v in s.values())
        h = a.health()
        assert h["ok"] is True and h["threaded"] is a.threaded
        if a.threaded:
            assert h["running"] is True and h["background_errors"] == 0


def test_bad_input_raises_value_error_with_the_cpp_message():
    env = rtmba.make_env("mcar")
    with pytest.raises(ValueError, match="agent family is 'foo', expected one of qlearner"):
        rtmba.make_agent("foo", env)
    with pytest.raises(ValueError, match=r"--gamma is 1.5, expected a value in \[0, 1\]"):
        rtmba.make_agent("qlearner", env, gamma=1.5)
    with pytest.raises(ValueError, match="--planner is 'bogus', expected one of vi"):
        rtmba.make_agent("texplore", env, planner="bogus")
    with pytest.raises(ValueError, match="unknown option colour"):
        rtmba.make_agent("dyna", env, colour=3)
    with pytest.raises(ValueError, match="lambda applies only to"):
        rtmba.make_agent("rmax", env, **{"lambda": 0.5})
    with pytest.raises(ValueError, match="nmodels is 'x', expected an int"):
        rtmba.make_agent("texplore", env, nmodels="x")
    with pytest.raises(ValueError, match="pid is the car's PID baseline"):
        rtmba.make_agent("pid", env)
    with pytest.raises(ValueError, match="environment is 'moon'"):
        rtmba.make_env("moon")
    with pytest.raises(ValueError, match="deterministic and stochastic exclude each other"):
        rtmba.make_env("mcar", deterministic=True, stochastic=True)
    with pytest.raises(ValueError, match="seed is -1"):
        rtmba.make_env("mcar", seed=-1)
    a = rtmba.make_agent("qlearner", env)
    with pytest.raises(ValueError, match="3 features, expected 2"):
        a.first_action([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="2 dimensions"):
        a.first_action(np.zeros((2, 1)))
    with pytest.raises(ValueError, match="not finite|non-finite|finite"):
        a.first_action([float("nan"), 0.0])
    with pytest.raises(ValueError):
        env.step(7)
    with pytest.raises(ValueError, match="clock is 'sometimes'"):
        rtmba.run(env, a, 1, clock="sometimes")
    with pytest.raises(ValueError, match="speedup"):
        rtmba.run(env, a, 1, clock="lockstep", speedup=2.0)
    with pytest.raises(ValueError, match="no action_space.n"):
        rtmba.make_agent("texplore", object())
    no_rewards = ParkTheCart()
    del no_rewards.reward_range
    with pytest.raises(ValueError, match="no reward_range"):
        rtmba.make_agent("texplore", no_rewards)
    assert rtmba.make_agent("texplore", no_rewards, reward_range=(-1, 0)).num_features == 2
    # A refused call leaves the agent as it was.
    assert 0 <= a.first_action([-0.5, 0.0]) < 3


def test_pid_runs_on_the_car():
    car = rtmba.make_env("car2to7", seed=4)
    pid = rtmba.make_agent("pid", car)
    recs = rtmba.run(car, pid, 1, clock="lockstep")
    assert recs[0]["steps"] == 200 and not recs[0]["terminal"]


def test_run_returns_the_cli_episode_records():
    env = rtmba.make_env("mcar", seed=5, deterministic=True)
    agent = rtmba.make_agent("dyna", env, seed=5)
    seen = []
    recs = rtmba.run(env, agent, 2, on_episode=seen.append)
    assert seen == recs
    assert [r["episode"] for r in recs] == [0, 1]
    for r in recs:
        assert list(r)[:len(CLI_EPISODE_KEYS)] == CLI_EPISODE_KEYS
        assert r["type"] == "episode" and r["truncated"] is False and r["stopped"] is False
        assert set(r["act_latency"]) == {"p50", "p99", "max"}


@pytest.mark.parametrize("clock", ["lockstep", "fixed", "realtime"])
def test_a_python_environment_runs_under_every_clock(clock):
    env = ParkTheCart(max_steps=30)
    agent = rtmba.make_agent("qlearner", env, seed=1, nstates=10)
    recs = rtmba.run(env, agent, 2, clock=clock, hz=500.0 if clock != "lockstep" else None,
                     seed=3)
    assert len(recs) == 2
    for r in recs:
        assert r["steps"] <= 30
        assert r["terminal"] or (r["truncated"] and r["steps"] == 30)
        assert r["return"] == -float(r["steps"])
    for r in recs:
        if clock == "realtime":
            # Every miss is a held tick; a held tick applies no fresh answer.
            assert r["deadline_misses"] <= r["held_steps"] <= r["steps"]
        else:
            # The world waits for each answer: it never holds an action.
            assert r["held_steps"] == 0 and r["deadline_misses"] == 0


class LateCart(ParkTheCart):
    """The cart whose step() takes three control periods: the world thread runs late."""

    def __init__(self, period, **kwargs):
        super().__init__(**kwargs)
        self.period = period

    def step(self, action):
        time.sleep(3 * self.period)
        return super().step(action)


def test_ticks_a_late_world_ran_before_asking_are_held():
    hz = 100.0
    env = LateCart(1.0 / hz, max_steps=20)
    agent = rtmba.make_agent("qlearner", env, seed=1, nstates=10)
    r = rtmba.run(env, agent, 1, clock="realtime", hz=hz, seed=3)[0]
    # After each tick that applies an answer, step() takes three periods, so the world asks the
    # agent again only after the next tick's time: that tick holds the action (and is not the
    # agent's miss). So at least every other tick is held, and the world overran its clock.
    assert r["clock_overruns"] >= 1
    assert 2 * r["held_steps"] + 1 >= r["steps"]
    assert r["held_steps"] <= r["steps"]


def manual_episodes(env, agent, episodes):
    """The protocol of rtmba.run, written out: terminated -> last_action, truncated -> a final
    next_action whose action is discarded."""
    agent.seed([])
    for _ in range(episodes):
        obs, _ = env.reset()
        a = agent.first_action(obs)
        while True:
            obs, r, terminated, truncated, _ = env.step(a)
            if terminated:
                agent.last_action(r)
                break
            a = agent.next_action(r, obs)
            if truncated:
                break


@pytest.mark.parametrize("terminal", [True, False])
def test_terminated_and_truncated_follow_the_protocol(terminal):
    options = dict(seed=7, epsilon=0.0, alpha=1.0, gamma=1.0, nstates=1)
    ran, manual = OneState(terminal), OneState(terminal)
    recs = rtmba.run(ran, rtmba.make_agent("qlearner", ran, **options), 8, clock="lockstep")
    manual_episodes(manual, rtmba.make_agent("qlearner", manual, **options), 8)
    assert ran.actions == manual.actions
    assert all(r["terminal"] is terminal and r["truncated"] is (not terminal) for r in recs)


def test_truncation_teaches_no_terminal_transition():
    options = dict(seed=7, epsilon=0.0, alpha=1.0, gamma=1.0, nstates=1)
    term, trunc = OneState(True), OneState(False)
    rtmba.run(term, rtmba.make_agent("qlearner", term, **options), 8, clock="lockstep")
    rtmba.run(trunc, rtmba.make_agent("qlearner", trunc, **options), 8, clock="lockstep")
    # Terminal: Q(0) = -1 > Q(1) = -1.5 after both are tried, so action 0 from then on.
    # Truncated: the targets bootstrap from the same state and keep falling, so both alternate.
    assert term.actions[2:] == [0] * 6
    assert trunc.actions != term.actions


def test_the_episode_callback_may_use_the_agent():
    env = ParkTheCart(max_steps=5)
    agent = rtmba.make_agent("qlearner", env)
    stats = []
    rtmba.run(env, agent, 2, on_episode=lambda r: stats.append(agent.stats()))
    assert len(stats) == 2 and all(isinstance(s, dict) for s in stats)


def test_explore_options_map_onto_the_cli_options():
    env = rtmba.make_env("mcar", deterministic=True)
    a = rtmba.make_agent("texplore", env, seed=1, planner="uct", rollouts=20,
                         explore="variancenovelty", v=1.0, n=0.5, combo="best")
    assert a.options["explore"] == "variancenovelty" and a.options["v"] == 1.0
    assert a.options["n"] == 0.5 and a.options["combo"] == "best"
    assert a.settings["type"] == "SequentialAgent<Exploration<RandomForest>, UCT>"
    e = rtmba.make_agent("texplore", env, explore="epsilongreedy", epsilon=0.2)
    assert e.threaded and e.settings["type"] == "ThreadedRTMBA<RandomForest, UCT>"
    with pytest.raises(ValueError, match="--n applies only to --explore variancenovelty"):
        rtmba.make_agent("texplore", env, n=1.0)


def test_rt_priority_runs_the_real_time_world_under_sched_fifo_or_says_why_not():
    # make_env's rt_priority is the CLI's --rt-priority (docs/latency.md#real-time-priority).
    env = rtmba.make_env("car2to7", seed=1, rt_priority=20)
    agent = rtmba.make_agent("pid", env)
    try:
        records = rtmba.run(env, agent, episodes=1, speedup=50)
    except RuntimeError as e:  # no CAP_SYS_NICE or rtprio limit here: the OS's refusal, named
        assert "SCHED_FIFO priority 20 refused" in str(e)
    else:
        assert len(records) == 1 and records[0]["steps"] > 0
    with pytest.raises(ValueError, match="--rt-priority 20 applies only to --clock realtime"):
        mcar = rtmba.make_env("mcar", seed=1, rt_priority=20)
        rtmba.run(mcar, rtmba.make_agent("qlearner", mcar), episodes=1)
    with pytest.raises(ValueError, match=r"\[0, 99\]"):
        rtmba.make_env("car2to7", seed=1, rt_priority=100)
