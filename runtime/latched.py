"""A message sent once and kept for whoever joins later: a put on its key, and a queryable there.

What a run says once (the world's scene) must reach a recorder or viewer that starts after it
went out, as well as one that was listening. The sender puts it once and answers queries on the
same key with the same bytes; a receiver that starts late asks once (`fetch_latched`). The bytes
carry the same sequence number both ways, so a recorder that gets both writes it once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import zenoh

from schemas.messages import Message

from .node import Node, Publisher

__all__ = ["FETCH_TIMEOUT_S", "LatchedPublisher", "fetch_latched"]

FETCH_TIMEOUT_S = 5.0
"""Longest a late joiner's query waits for its answers (they arrive on Zenoh's thread)."""


class LatchedPublisher:
    """Publishes a message on `key` and answers every later query on `key` with it.

    Args:
        node: The process's node (its session and envelope).
        key: The key of the message and of its queryable.
    """

    def __init__(self, node: Node, key: str) -> None:
        self.key = key
        self._out: Publisher = node.publisher(key)
        self._data: bytes | None = None
        self._queryable = node.session.declare_queryable(key, self._reply)  # held: lives as long

    def _reply(self, query: zenoh.Query) -> None:
        data = self._data  # one reference read: no lock needed
        if data is not None:
            query.reply(self.key, data)

    @property
    def sent(self) -> bool:
        """Whether the message went out (and queries are answered)."""
        return self._data is not None

    def send(self, cls: type[Message], step: int, **body: Any) -> None:
        """Publishes the message now and keeps its bytes for the queries to come."""
        self._data = self._out.send(cls, step, **body)


def fetch_latched(
    session: zenoh.Session,
    key: str,
    on_data: Callable[[str, bytes], None],
    timeout_s: float = FETCH_TIMEOUT_S,
) -> None:
    """Asks for the latched message on `key`, not waiting; `on_data(key, bytes)` gets each answer.

    Call it once the subscriber that would receive a later put is declared, so that whatever
    the sender does meanwhile reaches the caller one way or the other.
    """

    def on_reply(reply: zenoh.Reply) -> None:
        if reply.ok is not None:
            on_data(str(reply.ok.key_expr), reply.ok.payload.to_bytes())

    session.get(key, on_reply, timeout=timeout_s)
