"""The project's error base class and the wire contract's one decoding error."""

from __future__ import annotations

__all__ = ["BeccaError", "MessageRejected"]


class BeccaError(Exception):
    """Base of every error this project raises on purpose."""


class MessageRejected(BeccaError, ValueError):
    """A message from the bus failed decoding or validation; it is logged, counted and dropped."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason
        """Short machine-readable category (e.g. `not_msgpack`, `out_of_range`), used in counters."""
