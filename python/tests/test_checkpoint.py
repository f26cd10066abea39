# SPDX-License-Identifier: MIT
"""Checkpoints from Python: save/load and checkpoint/restore resume a reproducible agent exactly;
a corrupt or mismatched checkpoint raises rtmba.CheckpointError (a ValueError) with the C++
message and leaves the agent unchanged; an unreadable path raises OSError; an agent that cannot
be checkpointed raises TypeError."""
import os

import pytest

import rtmba

# Sequential agents with an iteration budget (reproducible bit for bit), small enough to be fast.
FAMILIES = [
    ("texplore", {"planner": "uct", "rollouts": 10, "nmodels": 2}),
    ("texplore", {"model": "m5tree", "planner": "uct", "rollouts": 10, "nmodels": 2}),
    ("rmax", {"nstates": 10}),
    ("dyna", {}),
    ("qlearner", {"epsilon": 0.2}),
    ("sarsa", {"epsilon": 0.2, "lambda": 0.5}),
]
SEED = 11


def mcar():
    # The deterministic task: every episode starts in the same state and the environment holds
    # nothing across episodes, so a fresh one continues a run as the old one would.
    return rtmba.make_env("mcar", seed=SEED, deterministic=True)


def make(family, options):
    return rtmba.make_agent(family, mcar(), seed=SEED, **options)


def returns(env, agent, episodes, max_steps=60, **kwargs):
    # Episodes capped (the same cap in every run): fast.
    return [(r["return"], r["steps"])
            for r in rtmba.run(env, agent, episodes, max_steps=max_steps, **kwargs)]


@pytest.mark.parametrize("family,options", FAMILIES)
def test_save_and_load_resume_exactly(tmp_path, family, options):
    uninterrupted = make(family, options)
    six = returns(mcar(), uninterrupted, 6)

    first = make(family, options)
    head = returns(mcar(), first, 3)
    path = tmp_path / "agent.ckpt"
    first.save(path)
    assert path.stat().st_size > 0
    assert [p.name for p in tmp_path.iterdir()] == ["agent.ckpt"]  # no temporary file left

    resumed = make(family, options)
    resumed.load(str(path))  # a str or a path-like
    # The agent was seeded with the task's experiences in its first run: not again.
    tail = returns(mcar(), resumed, 3, seed_agent=False)
    assert head + tail == six
    counts = lambda stats: {k: v for k, v in stats.items() if "seconds" not in k}  # no timings
    assert counts(resumed.stats()) == counts(uninterrupted.stats())


def test_checkpoint_and_restore_bytes():
    family, options = FAMILIES[0]
    a = make(family, options)
    returns(mcar(), a, 1, max_steps=20)
    data = a.checkpoint()
    assert isinstance(data, bytes)
    b = make(family, options)
    assert b.checkpoint() != data
    b.restore(data)
    assert b.checkpoint() == data
    c = make(family, options)
    c.restore(bytearray(data))  # any bytes-like object
    c.restore(memoryview(data))
    assert returns(mcar(), b, 1, max_steps=20, seed_agent=False) == returns(
        mcar(), c, 1, max_steps=20, seed_agent=False)

    info = rtmba.checkpoint_info(data)
    assert info["agent"] == "SequentialAgent"
    assert (info["model"], info["planner"]) == ("RandomForest", "UCT")
    assert (info["num_features"], info["num_actions"]) == (2, 3)
    assert info["format_version"] >= 1 and info["library_version"] == rtmba.__version__
    assert info["payload_bytes"] < len(data)


def test_corrupt_and_mismatched_checkpoints_raise_and_change_nothing(tmp_path):
    family, options = FAMILIES[0]
    a = make(family, options)
    returns(mcar(), a, 1, max_steps=20)
    data = a.checkpoint()
    b = make(family, options)
    returns(mcar(), b, 1, max_steps=10)
    before = b.checkpoint()
    assert issubclass(rtmba.CheckpointError, ValueError)

    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x10
    with pytest.raises(rtmba.CheckpointError, match="payload checksum is .* \\(corrupt file\\)"):
        b.restore(bytes(flipped))
    with pytest.raises(rtmba.CheckpointError, match="bad magic number"):
        b.restore(b"not a checkpoint at all")
    with pytest.raises(rtmba.CheckpointError, match="truncated"):
        b.restore(data[:len(data) - 7])
    bad = tmp_path / "bad.ckpt"
    bad.write_bytes(bytes(flipped))
    with pytest.raises(ValueError, match=f"checkpoint '{bad}': payload checksum"):
        b.load(bad)
    with pytest.raises(rtmba.CheckpointError):
        rtmba.checkpoint_info(bad)

    # Another planner, another model, other settings, another task size.
    other_planner = make("texplore", {"planner": "vi", "nmodels": 2})
    with pytest.raises(rtmba.CheckpointError,
                       match="planner type is 'UCT' in the checkpoint but 'ValueIteration' in "
                             "the agent it is loaded into"):
        other_planner.restore(data)
    with pytest.raises(rtmba.CheckpointError, match="model type is 'RandomForest'"):
        make("rmax", {}).restore(data)
    with pytest.raises(rtmba.CheckpointError, match="in the checkpoint but .* in the agent"):
        rtmba.make_agent(family, mcar(), seed=SEED + 1, **options).restore(data)
    car = rtmba.make_env("car2to7", seed=SEED)
    with pytest.raises(rtmba.CheckpointError, match="state size is 2 in the checkpoint but"):
        rtmba.make_agent(family, car, seed=SEED, **options).restore(data)

    assert b.checkpoint() == before  # every refused load left it as it was
    # ... and it goes on as a twin restored from its state before the refused loads.
    assert returns(mcar(), b, 1, max_steps=10, seed_agent=False) == returns(
        mcar(), b_twin(before), 1, max_steps=10, seed_agent=False)


def b_twin(data):
    """A fresh agent of FAMILIES[0] restored from `data`."""
    family, options = FAMILIES[0]
    t = make(family, options)
    t.restore(data)
    return t


def test_unreadable_and_unwritable_paths_raise_os_error(tmp_path):
    a = make("qlearner", {})
    before = a.checkpoint()
    with pytest.raises(OSError, match="cannot open .*missing.ckpt.*No such file"):
        a.load(tmp_path / "missing.ckpt")
    with pytest.raises(OSError):
        a.load(tmp_path)  # a directory
    with pytest.raises(OSError, match="cannot create"):
        a.save(tmp_path / "no" / "such" / "dir" / "a.ckpt")
    with pytest.raises(OSError, match="cannot open"):
        rtmba.checkpoint_info(tmp_path / "missing.ckpt")
    assert a.checkpoint() == before
    assert os.listdir(tmp_path) == []


def test_an_agent_that_cannot_be_checkpointed_raises_type_error(tmp_path):
    car = rtmba.make_env("car2to7", seed=SEED)
    pid = rtmba.make_agent("pid", car)
    assert not pid.checkpointable
    for call in (lambda: pid.save(tmp_path / "pid.ckpt"), pid.checkpoint,
                 lambda: pid.restore(b""), lambda: pid.load(tmp_path / "pid.ckpt")):
        with pytest.raises(TypeError, match="a pid agent .* cannot be checkpointed"):
            call()
    assert not (tmp_path / "pid.ckpt").exists()
    assert all(make(f, o).checkpointable for f, o in FAMILIES)


def test_a_threaded_agent_restores_what_it_learned():
    # ThreadedRTMBA's checkpoint is a consistent cut taken while its threads run.
    def threaded():
        return rtmba.make_agent("texplore", mcar(), seed=SEED, threaded=True, nstates=10)

    a = threaded()
    assert a.checkpointable
    returns(mcar(), a, 2, max_steps=40, clock="fixed", hz=200.0)  # 0.4 s of ticks
    learned = a.stats()["experiences_learned"]  # before the cut: its count can only be larger
    assert learned > 0
    data = a.checkpoint()
    fresh = threaded()
    assert fresh.checkpoint() != data  # what a learned is in its checkpoint

    b = threaded()
    b.restore(data)
    # b's threads were never started, so nothing has changed it since: its whole state is a's
    # cut, byte for byte, and its stats count what a had learned; a fresh agent's count nothing.
    assert b.checkpoint() == data
    assert b.stats()["experiences_learned"] >= learned
    assert b.stats()["act_calls"] == a.stats()["act_calls"] > 0
    assert fresh.stats()["experiences_learned"] == 0 and fresh.stats()["act_calls"] == 0
    assert rtmba.checkpoint_info(b.checkpoint())["agent"] == "ThreadedRTMBA"
    c = threaded()
    c.restore(b.checkpoint())
    assert c.checkpoint() == data
    assert a.health()["ok"]


def test_restore_refuses_a_buffer_that_is_not_bytes():
    import numpy as np
    a = make("qlearner", {})
    with pytest.raises(ValueError, match="expected bytes"):
        a.restore(np.zeros(4))
    with pytest.raises(TypeError):
        a.restore("a string")
    with pytest.raises(TypeError, match="expected a path"):
        rtmba.checkpoint_info(3)
