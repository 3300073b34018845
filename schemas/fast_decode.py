"""Per-stream decoders: each message in its sender's fixed layout is checked by one struct.

`decode` checks every message in general terms (any dtype, any shape, each failure named); on
the per-step path that generality was most of a hop's Python time, and a woken process runs it
with cold caches. A publisher writes its per-step messages in a fixed layout
(`schemas.layout`). A decoder built here learns that layout from the first valid message of
each sender (a stream has one or two) and checks every later message against it: the length,
the constant bytes and the values, in a few C calls. A message in any other form, and one
whose values fail, goes to `decode`, which accepts, returns and rejects it with its reason. So
the decoder accepts exactly what `decode` accepts and returns the same message: it only skips
work for messages that are already right.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

from .interface import Interface
from .layout import Layout, layout_for
from .messages import Message, decode

__all__ = ["MAX_LAYOUTS", "build_decoder"]

M = TypeVar("M", bound=Message)

MAX_LAYOUTS = 4
"""Senders' layouts one decoder keeps: a stream has one sender, two around a restart; a flood of
valid messages from made-up senders only ever costs the general path."""


def build_decoder(cls: type[M], iface: Interface | None) -> Callable[[bytes], M]:
    """A decoder for stream messages of `cls` under `iface`, equivalent to `decode(data, cls, iface)`.

    Raises:
        MessageRejected: As `decode` does, for every message it rejects.
    """
    make = layout_for(cls, iface)
    if make is None:
        return lambda data: decode(data, cls, iface)
    layouts: list[Layout] = []

    def fast(data: bytes) -> M:
        for layout in layouts:
            msg = layout.unpack(data)
            if msg is not None:
                return msg  # type: ignore[return-value]
        msg = decode(data, cls, iface)
        if len(layouts) < MAX_LAYOUTS and not any(
            lay.run == msg.run and lay.sender == msg.sender for lay in layouts
        ):
            layouts.append(make(msg.run, msg.sender))
        return msg

    return fast
