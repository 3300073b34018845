"""Fixtures of the MAVLink tests: the vehicle simulator as a real process on a free loopback port,
and the real autopilots (ArduCopter and PX4 SITL), each in its own directory and instance."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

import pytest
from sim_procs import SimProcess
from sitl_procs import ARDUCOPTER_ENV, PX4_ENV, ArduCopter, Px4Sih, sitl_binary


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


@pytest.fixture
def arducopter(tmp_path) -> Iterator[Callable[..., ArduCopter]]:
    """Starts ArduCopter SITL (`arducopter(("FS_GCS_ENABLE", 5))`), stopped by pid after.

    Safe to call from several threads at once (flights side by side): each gets its own directory.
    """
    binary = sitl_binary(ARDUCOPTER_ENV, "arducopter")
    started: list[ArduCopter] = []
    numbers = itertools.count()

    def start(*params: tuple[str, float]) -> ArduCopter:
        workdir = tmp_path / f"arducopter{next(numbers)}"
        workdir.mkdir()
        started.append(ArduCopter(binary, workdir, *params))
        return started[-1]

    yield start
    for sitl in started:
        sitl.stop()


@pytest.fixture
def px4(tmp_path) -> Iterator[Callable[[], Px4Sih]]:
    """Starts PX4 SIH (`px4()`), each in a fresh directory, stopped by pid after (thread-safe)."""
    folder = sitl_binary(PX4_ENV, "px4-sitl-sih")
    started: list[Px4Sih] = []
    numbers = itertools.count()

    def start() -> Px4Sih:
        workdir = tmp_path / f"px4-{next(numbers)}"
        workdir.mkdir()
        started.append(Px4Sih(folder, workdir))
        return started[-1]

    yield start
    for sitl in started:
        sitl.stop()
