"""Shared fixtures: the paper scenario run once per test session (it is the costly one)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def paper_run():
    """The paper's Section V scenario, 60 s at dt = 1 ms, default settings."""
    from robotfb import simulate

    return simulate()
