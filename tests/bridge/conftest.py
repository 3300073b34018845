"""Fixtures of the bridge tests: the vehicle simulator as a real process on a free loopback port."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from sim_procs import SimProcess


@pytest.fixture
def vehicle_sim() -> Iterator[type[SimProcess]]:
    """Starts vehicle simulators (`vehicle_sim("tcp", "--estimator-delay-s", "1")`), stopped after."""
    started: list[SimProcess] = []

    def start(transport: str, *args: str) -> SimProcess:
        sim = SimProcess(transport, *args)
        started.append(sim)
        return sim

    yield start  # type: ignore[misc]
    for sim in started:
        sim.stop()
