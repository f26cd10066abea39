# SPDX-License-Identifier: MIT
"""pytest set-up of the rtmba module's tests: the `slow` marker (ctest python:slow) and the
small Python environments the tests drive."""
import os
import sys

sys.path.insert(0, os.path.dirname(__file__))


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "slow: learns or times against a wall clock, alone (ctest python:slow, the Release run)")
