"""`becca bench suite --ray [ADDRESS]`: the suite's runs as Ray tasks, on a cluster or a local one.

Each (task, policy, seed) is one Ray task of one CPU that calls the very `suite.run_job` the
local pool calls (handed in by `bench_suite`, which imports this module only for `--ray`), so a run's scores, curve and events are the same numbers wherever it ran, and
`bench_suite` merges them as it merges the local pool's: suite.json's scores are byte for byte
those of a local run. A run that dies with its Ray worker comes back as an error of that run.

ADDRESS is Ray's: none starts a local cluster on this machine (or joins `RAY_ADDRESS`); `auto`
joins the cluster this machine is a node of (`ray start --head`, `ray start --address HEAD:6379`);
`HEAD:6379` joins that cluster's head from one of its nodes. Every node needs becca installed
as here, with the environment packages its tasks need (`uv sync --extra ray --extra ...`), and
its Ray started from that environment: the workers import `launch.bench.suite` from it. Ray is
imported only here, only with `--ray`.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Callable, Iterator, Sequence
from dataclasses import asdict
from types import TracebackType
from typing import Any

from schemas.errors import BeccaError

__all__ = ["RayMissing", "RayPool", "RayUnreachable"]

CPUS_PER_RUN = 1
"""Ray CPUs each run asks for: a run steps one loop (over the bus, its processes take turns)."""
UV_HOOK = "RAY_ENABLE_UV_RUN_RUNTIME_ENV"
"""Ray's switch for re-running `uv run` in a copy of the working folder for each worker; off
here (unless set), so the workers use this environment, extras and all, as they are. Under
`uv run` with it on, the copy is synced without the extras and every worker dies on `import
ray`. Ray reads it when it is imported, so this module imports Ray only after setting it."""


class RayMissing(BeccaError, ImportError):
    """`--ray` was asked for, and Ray is not installed."""


class RayUnreachable(BeccaError, ConnectionError):
    """`--ray ADDRESS` names no running Ray cluster."""


class RayPool:
    """The suite's runs on a Ray cluster: `with RayPool(address) as pool: pool.results(jobs)`.

    Args:
        address: Ray's address of the cluster (None: a local one, or `RAY_ADDRESS`).
    """

    def __init__(self, address: str | None) -> None:
        self.address = address
        self.workers = 0
        """The cluster's CPUs: how many runs go at once."""
        self.nodes = 0
        """The cluster's live nodes."""

    def __enter__(self) -> RayPool:
        os.environ.setdefault(UV_HOOK, "0")
        try:
            import ray
        except ImportError:
            raise RayMissing(
                "--ray needs Ray: uv sync --extra ray (or pip install 'ray==2.61.0')"
            ) from None
        try:
            ray.init(address=self.address, include_dashboard=False, log_to_driver=False)
        except ConnectionError as e:
            raise RayUnreachable(f"--ray {self.address}: no Ray cluster to join: {e}") from None
        self.workers = int(ray.cluster_resources().get("CPU", 0))
        self.nodes = sum(1 for n in ray.nodes() if n.get("Alive"))
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        import ray

        ray.shutdown()

    def info(self) -> dict[str, Any]:
        """What suite.json records of the cluster."""
        return {"address": self.address or "local", "nodes": self.nodes, "cpus": self.workers}

    def results(
        self, run: Callable[[Any], dict[str, Any]], jobs: Sequence[Any]
    ) -> Iterator[dict[str, Any]]:
        """`run(job)` of every job (the suite's `run_job`), in the order they finish."""
        import ray

        remote = ray.remote(num_cpus=CPUS_PER_RUN, max_retries=0)(run)
        pending = {remote.remote(job): job for job in jobs}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            job = pending.pop(done[0])
            try:
                yield ray.get(done[0])
            except ray.exceptions.RayError as e:  # its worker died: the run failed, not the suite
                yield _failed(job, e)


def _failed(job: Any, error: BaseException) -> dict[str, Any]:
    """A run's result when Ray lost it, as `run_job` reports a run that raised."""
    return {
        "job": asdict(job),
        "score": None,
        "curve": None,
        "events": {},
        "bus": None,
        "error": {
            "type": type(error).__name__,
            "message": str(error),
            "traceback": "".join(traceback.format_exception(error)),
        },
        "wall_s": None,
    }
