# SPDX-License-Identifier: MIT
"""Ctrl-C (SIGINT to the process) during rtmba.run stops it within 100 ms, raises
KeyboardInterrupt, and leaves the agent usable."""
import os
import signal
import subprocess
import sys
import time

import pytest

HERE = os.path.dirname(__file__)


CASES = ["python-fixed", "python-realtime", "builtin-fixed"]


def _stop_after_sigint(case):
    """Runs sigint_child.py's `case`, interrupts it, checks that it raised KeyboardInterrupt and
    left the agent usable, and returns the seconds from the signal to the exception."""
    child = subprocess.Popen([sys.executable, os.path.join(HERE, "sigint_child.py"), case],
                             stdout=subprocess.PIPE, text=True, env=os.environ.copy())
    try:
        assert child.stdout.readline().strip() == "READY"
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        caught = child.stdout.readline().split()
        assert caught and caught[0] == "CAUGHT", caught
        stopped_after = float(caught[1]) - sent
        print(f"{case}: KeyboardInterrupt {1e3 * stopped_after:.1f} ms after SIGINT")
        assert child.stdout.readline().strip() == "USABLE"
        assert child.wait(timeout=30) == 0
        return stopped_after
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()


@pytest.mark.parametrize("case", CASES)
def test_sigint_stops_a_run_and_leaves_the_agent_usable(case):
    # Beside other tests on a loaded machine: only that the run stops promptly, not a hang
    # until the episode ends (the 100-ms target is checked alone, below).
    assert _stop_after_sigint(case) < 1.0


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES)
def test_sigint_stops_a_run_within_100_ms(case):
    # ctest python:slow runs alone.
    assert _stop_after_sigint(case) < 0.1
