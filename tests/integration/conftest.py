"""Fixtures of the integration tests: `becca` subprocesses that are always cleaned up."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import pytest
from becca_procs import BeccaProcess


@pytest.fixture
def becca() -> Iterator[type[BeccaProcess]]:
    """Starts `becca` subprocesses (`becca(["run", ...])`) and kills any that a test leaves behind."""
    started: list[BeccaProcess] = []

    def start(
        args: list[str], env: dict[str, str] | None = None, prefix: Sequence[str] = ()
    ) -> BeccaProcess:
        p = BeccaProcess(args, env, prefix)
        started.append(p)
        return p

    yield start  # type: ignore[misc]
    for p in started:
        p.cleanup()
