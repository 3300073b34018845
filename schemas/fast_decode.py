"""Per-stream decoders built once per message type and interface: the loop's fast path.

`decode` checks every message in general terms (any dtype, any shape, each failure named);
on the per-step path that generality is most of a hop's Python time, and a woken process
runs it with cold caches. A decoder built here knows the one exact wire form a valid message
of its stream has under the run's interface (the dtype and shape of every array, the
vector lengths, the bounds), accepts a message in that form with a handful of comparisons
and one or two numpy reductions per array, and hands everything else to `decode`. So it
accepts exactly what `decode` accepts, returns the same message, and rejects with the same
reason and detail: it only skips work for messages that are already right.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, TypeVar

import msgpack
import numpy as np

from .interface import Interface
from .messages import (
    Action,
    Command,
    Message,
    Observation,
    Reward,
    Sensors,
    decode,
)
from .specs import ArraySpec, BoundedArraySpec

__all__ = ["build_decoder"]

M = TypeVar("M", bound=Message)

_ENVELOPE_INTS = ("step", "stamp_ns", "seq")
_F8 = np.dtype("<f8")


def _make(cls: type[M], obj: dict[str, Any], body: dict[str, Any]) -> M:
    """The message, without the dataclass constructor's per-field work (all fields checked)."""
    msg = object.__new__(cls)
    msg.__dict__.update(
        run=obj["run"],
        step=obj["step"],
        sender=obj["sender"],
        stamp_ns=obj["stamp_ns"],
        seq=obj["seq"],
        **body,
    )
    return msg


def _envelope_ok(obj: Any, schema: str, version: int) -> bool:
    """Whether `obj` is a map with this schema's envelope, every field of the exact type."""
    if type(obj) is not dict or obj.get("schema") != schema or obj.get("version") != version:
        return False
    if type(obj.get("run")) is not str or type(obj.get("sender")) is not str:
        return False
    for name in _ENVELOPE_INTS:
        v = obj.get(name)
        if type(v) is not int or v < 0:
            return False
    return type(obj.get("body")) is dict


def _unit_vector(wire: Any, length: int | None) -> np.ndarray | None:
    """A float64 vector of `length` with every value in [0, 1] in its exact wire form, else None."""
    if (
        type(wire) is not dict
        or wire.get("dtype") != "<f8"
        or type(data := wire.get("data")) is not bytes
    ):
        return None
    shape = wire.get("shape")
    if type(shape) is not list or len(shape) != 1 or type(n := shape[0]) is not int:
        return None
    if (length is not None and n != length) or len(data) != 8 * n:
        return None
    arr = np.frombuffer(data, dtype=_F8)
    if n and not (arr.min() >= 0.0 and arr.max() <= 1.0):  # NaN fails both
        return None
    return arr


class _ArrayCheck:
    """One named array of a spec, in the exact wire form `_pack_array` gives it."""

    __slots__ = ("dtype", "nbytes", "shape", "reshape", "finite", "bounds")

    def __init__(self, spec: ArraySpec) -> None:
        self.dtype = np.dtype(spec.dtype).newbyteorder("<")
        self.shape = list(spec.shape)
        self.nbytes = spec.nbytes()
        self.reshape = None if len(spec.shape) == 1 else tuple(spec.shape)
        self.finite = self.dtype.kind == "f" and not spec.allow_nonfinite
        self.bounds = (spec.minimum, spec.maximum) if isinstance(spec, BoundedArraySpec) else None

    def read(self, wire: Any) -> np.ndarray | None:
        """The array if `wire` is exactly right and its values pass the spec, else None."""
        if (
            type(wire) is not dict
            or wire.get("dtype") != self.dtype.str
            or wire.get("shape") != self.shape
            or type(data := wire.get("data")) is not bytes
            or len(data) != self.nbytes
        ):
            return None
        arr = np.frombuffer(data, dtype=self.dtype)
        if self.reshape is not None:
            arr = arr.reshape(self.reshape)
        if not self.dtype.isnative:
            arr = arr.astype(self.dtype.newbyteorder("="))
        if arr.size:
            if self.bounds is not None:
                lo, hi = self.bounds
                if not (arr.min() >= lo and arr.max() <= hi):  # NaN fails both
                    return None
            if self.finite and not math.isfinite(arr.sum()):  # a finite sum has no NaN or inf
                return None
        return arr


def build_decoder(cls: type[M], iface: Interface | None) -> Callable[[bytes], M]:
    """A decoder for stream messages of `cls` under `iface`, equivalent to `decode(data, cls, iface)`.

    Raises:
        MessageRejected: As `decode` does, for every message the fast path does not accept.
    """
    schema, version = cls.SCHEMA, cls.VERSION

    def slow(data: bytes) -> M:
        return decode(data, cls, iface)

    read_body = _body_reader(cls, iface)
    if read_body is None:
        return slow

    def fast(data: bytes) -> M:
        try:
            obj = msgpack.unpackb(data, raw=False, strict_map_key=True)
        except Exception:  # the general path names what is wrong
            return slow(data)
        if not _envelope_ok(obj, schema, version):
            return slow(data)
        body = read_body(obj["body"])
        return slow(data) if body is None else _make(cls, obj, body)

    return fast


def _body_reader(
    cls: type[Message], iface: Interface | None
) -> Callable[[dict[str, Any]], dict[str, Any] | None] | None:
    """The body check of `cls` under `iface` (None: no fast path for this type)."""
    if cls is Sensors:
        n, nb = (iface.n_sensors, iface.n_basic) if iface else (None, None)

        def sensors(body: dict[str, Any]) -> dict[str, Any] | None:
            values = _unit_vector(body.get("values"), n)
            basic = _unit_vector(body.get("basic"), nb)
            return None if values is None or basic is None else {"values": values, "basic": basic}

        return sensors
    if cls is Action:
        na = iface.n_actions if iface else None

        def action(body: dict[str, Any]) -> dict[str, Any] | None:
            values = _unit_vector(body.get("values"), na)
            return None if values is None else {"values": values}

        return action
    if cls is Reward:

        def reward(body: dict[str, Any]) -> dict[str, Any] | None:
            value = body.get("value")
            return {"value": value} if type(value) is float and -1.0 <= value <= 1.0 else None

        return reward
    if (cls is Observation or cls is Command) and iface is not None:
        specs = getattr(iface, cls._SPEC)
        checks = {name: _ArrayCheck(spec) for name, spec in specs.items()}
        names = set(checks)

        def arrays(body: dict[str, Any]) -> dict[str, Any] | None:
            wire = body.get("arrays")
            if type(wire) is not dict or wire.keys() != names:
                return None
            out = {}
            for name, value in wire.items():  # in the message's order, as `decode` keeps it
                arr = checks[name].read(value)
                if arr is None:
                    return None
                out[name] = arr
            return {"arrays": out}

        return arrays
    return None
