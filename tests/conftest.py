"""Shared test configuration."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: starts real processes on loopback (seconds each)")
    config.addinivalue_line(
        "markers",
        "early: a long test that mostly waits (real-time autopilots); it starts the run, so that "
        "the other tests run beside it on the second worker instead of after it",
    )


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Moves the `early` tests to the front: with two workers (`-n 2`), the suite then takes
    about as long as its longest test or half of the rest, whichever is more."""
    items.sort(key=lambda item: item.get_closest_marker("early") is None)


def _view_names(rrd: Path) -> set[str]:
    """The names of the views and tabs of the layout stored in the .rrd file `rrd` (none: empty)."""
    from rerun.chunk import RrdReader

    reader = RrdReader(rrd)
    names: set[str] = set()
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            batch = chunk.to_record_batch()
            for col in batch.schema.names:
                if col.endswith(":display_name"):
                    names.update(n for row in batch.column(col).to_pylist() if row for n in row)
    return names


@pytest.fixture
def view_names() -> Callable[[Path], set[str]]:
    """Reads the names of a recording's views and tabs: what a person sees in the viewer."""
    return _view_names
