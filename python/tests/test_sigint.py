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


@pytest.mark.parametrize("case", ["python-fixed", "python-realtime", "builtin-fixed"])
def test_sigint_stops_a_run_within_100_ms(case):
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
        assert stopped_after < 0.1
        assert child.stdout.readline().strip() == "USABLE"
        assert child.wait(timeout=30) == 0
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
