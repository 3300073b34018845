"""What a launcher follows of its run on the bus: liveliness tokens and every process's stats.

Both launchers (the supervisor and `MachineLauncher`) hold a `RunWatch` on their session: it
tracks which processes are alive (and ever were), the latest and the final stats of each, and
counts the messages it could not decode. It never sits on the per-step path.
"""

from __future__ import annotations

import collections
import threading
from typing import Any, TypeVar

import zenoh

from schemas.errors import MessageRejected
from schemas.keys import RunKeys
from schemas.messages import Message, Stats, decode

__all__ = ["RunWatch"]

M = TypeVar("M", bound=Message)


class RunWatch:
    """The processes of run `keys.run` as its liveliness tokens and stats show them."""

    def __init__(self, keys: RunKeys) -> None:
        self.keys = keys
        self.lock = threading.Lock()
        self.alive: set[str] = set()
        self.ever_alive: set[str] = set()
        self.latest_stats: dict[str, dict[str, Any]] = {}
        self.final_stats: dict[str, dict[str, Any]] = {}
        self.rejected: collections.Counter[str] = collections.Counter()
        """Messages of the run this launcher could not decode, by reason."""

    def follow(self, session: zenoh.Session) -> None:
        """Subscribes to the run's liveliness tokens (with their history) and stats."""
        session.liveliness().declare_subscriber(self.keys.all_alive, self._on_alive, history=True)
        session.declare_subscriber(self.keys.all_stats, self._on_stats)

    def decode(self, sample: zenoh.Sample, cls: type[M]) -> M | None:
        """The sample as a `cls` message of this run; a bad one is counted and gives None."""
        try:
            msg = decode(sample.payload.to_bytes(), cls)
        except MessageRejected as e:
            self.rejected[e.reason] += 1
            return None
        return msg if msg.run == self.keys.run else None

    def _on_alive(self, sample: zenoh.Sample) -> None:
        name = self.keys.process_of_alive(str(sample.key_expr))
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.alive.add(name)
                self.ever_alive.add(name)
            else:
                self.alive.discard(name)

    def _on_stats(self, sample: zenoh.Sample) -> None:
        msg = self.decode(sample, Stats)
        if msg is None:
            return
        with self.lock:
            self.latest_stats[msg.sender] = msg.values
            if msg.values.get("final"):
                self.final_stats[msg.sender] = msg.values

    def missing(self, names: set[str]) -> set[str]:
        """Which of `names` have no liveliness token now."""
        with self.lock:
            return names - self.alive

    def steps(self) -> dict[str, Any]:
        """The last step each process reported."""
        with self.lock:
            return {n: s.get("last_step") for n, s in self.latest_stats.items()}

    def stats_of(self, name: str) -> dict[str, Any]:
        """Process `name`'s final stats, else its latest, else {}."""
        with self.lock:
            return self.final_stats.get(name) or self.latest_stats.get(name, {})
