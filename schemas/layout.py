"""The one byte layout a per-step stream's messages have, packed and checked as a single struct.

Under a run's interface, a per-step message of one sender (sensors, action, reward,
observation, command) has the same shape every step: the same keys in the same order, the same
schema, run and sender strings, arrays of one dtype and shape. Only the step, stamp and
sequence numbers, the array bytes and the reward's value change. Written with those three
numbers as fixed-width msgpack integers (`0xcf`, still plain msgpack that any reader takes),
the message is a fixed sequence of constant bytes and variable fields, so one `struct` packs it
and one unpacks it: no dicts built, no key looked up, no per-field Python. A publisher writes
its messages this way; a subscriber checks the constants, the length and the values in a few
C calls, and hands anything else to `decode`, which judges it in general terms.
"""

from __future__ import annotations

import math
import struct
import sys
from collections.abc import Callable
from operator import itemgetter
from typing import Any

import msgpack
import numpy as np

from .interface import Interface
from .messages import REWARD_RANGE, Action, Command, Message, Observation, Reward, Sensors
from .specs import ArraySpec, BoundedArraySpec

__all__ = ["LAYOUT_TYPES", "Layout", "envelope_head", "layout_for"]

LAYOUT_TYPES = (Sensors, Action, Reward, Observation, Command)
"""The per-step message types that have a fixed layout under an interface."""


def _packb(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def envelope_head(
    schema: str, version: int, run: str, sender: str
) -> tuple[bytes, bytes, bytes, bytes]:
    """The constant bytes of a fixed-width envelope, in `encode`'s key order.

    They come before the step, before the stamp, before the sequence number (each a msgpack
    uint 64 after its 0xcf marker), and before the body. The recorder reads a message's three
    numbers between them (`recorder.envelope.HeadReader`).
    """
    return (
        b"\x88"  # the envelope's 8 keys
        + b"".join(_packb(v) for v in ("schema", schema, "version", version, "run", run, "step"))
        + b"\xcf",
        _packb("sender") + _packb(sender) + _packb("stamp_ns") + b"\xcf",
        _packb("seq") + b"\xcf",
        _packb("body"),
    )


def _map_header(n: int) -> bytes:
    """The msgpack header of a map of `n` entries."""
    if n < 16:
        return bytes([0x80 | n])
    return b"\xde" + n.to_bytes(2, "big") if n < 1 << 16 else b"\xdf" + n.to_bytes(4, "big")


def _bin_header(n: int) -> bytes:
    """The msgpack header of `n` bytes of binary data."""
    if n < 1 << 8:
        return b"\xc4" + n.to_bytes(1, "big")
    return b"\xc5" + n.to_bytes(2, "big") if n < 1 << 16 else b"\xc6" + n.to_bytes(4, "big")


SMALL = 64
"""Arrays of at most this many numbers are checked as a Python tuple from one struct read:
for a sensor or action vector that is a third of the time of numpy's min and max."""
_STRUCT_CODES = {"f2": "e", "f4": "f", "f8": "d", "i1": "b", "i2": "h", "i4": "i", "i8": "q"}
_STRUCT_CODES |= {"u" + k[1]: v.upper() for k, v in _STRUCT_CODES.items() if k[0] == "i"}


class _Array:
    """One array field: its wire header, and the checks `decode` would make of its values."""

    __slots__ = (
        "name",
        "dtype",
        "count",
        "shape",
        "nbytes",
        "bounds",
        "float",
        "finite",
        "small",
        "offset",
    )

    def __init__(self, name: str, spec: ArraySpec) -> None:
        self.name = name
        self.dtype = np.dtype(spec.dtype).newbyteorder("<")
        self.shape = tuple(spec.shape)
        self.nbytes = spec.nbytes()
        self.count = self.nbytes // self.dtype.itemsize
        self.bounds = (spec.minimum, spec.maximum) if isinstance(spec, BoundedArraySpec) else None
        self.float = self.dtype.kind == "f"
        self.finite = self.float and not spec.allow_nonfinite
        code = _STRUCT_CODES.get(f"{self.dtype.kind}{self.dtype.itemsize}")
        self.small = (
            struct.Struct(f"<{self.count}{code}") if code and 0 < self.count <= SMALL else None
        )
        self.offset = 0
        """Where its bytes start in the message (set when the layout is built)."""

    def header(self) -> bytes:
        """The msgpack array map up to the data's bytes: dtype, shape, then `data`'s bin header."""
        return (
            b"\x83"
            + _packb("dtype")
            + _packb(self.dtype.str)
            + _packb("shape")
            + _packb(list(self.shape))
            + _packb("data")
            + _bin_header(self.nbytes)
        )

    def raw(self, value: Any) -> bytes | None:
        """The array's bytes, if `value` already has this dtype and shape."""
        arr = np.asarray(value)
        if arr.dtype != self.dtype or arr.shape != self.shape:
            return None
        return arr.tobytes()

    def read(self, data: bytes) -> np.ndarray | None:
        """The array at its offset in `data`, or None if `decode` might judge its values otherwise.

        None is always safe (the general path then decides), so the checks may be stricter
        than the spec's but never looser: a sum that overflows to inf returns None.
        """
        if self.small is not None:
            values = self.small.unpack_from(data, self.offset)
            if self.bounds is not None and not (
                self.bounds[0] <= min(values) and max(values) <= self.bounds[1]
            ):
                return None
            if self.float:  # min and max may step over a NaN; the sum never does
                total = sum(values)
                if total != total or (self.finite and not math.isfinite(total)):
                    return None
        arr = np.frombuffer(data, self.dtype, self.count, self.offset)
        if len(self.shape) != 1:
            arr = arr.reshape(self.shape)
        if self.small is None and arr.size:
            if self.bounds is not None:
                lo, hi = self.bounds
                if not (arr.min() >= lo and arr.max() <= hi):  # NaN fails both
                    return None
            if self.finite and not math.isfinite(arr.sum()):  # a finite sum has no NaN or inf
                return None
        return arr


class Layout:
    """Messages of one type, one run, one sender, under one interface, as a single struct."""

    def __init__(self, cls: type[Message], iface: Interface | None, run: str, sender: str) -> None:
        self.cls = cls
        self.run = run
        self.sender = sender
        self._arrays, self._scalar = _fields(cls, iface)
        self._nested = cls in (Observation, Command)
        """The arrays sit in the body's `arrays` map (else each is a body field of its own)."""
        self._array_names = frozenset(a.name for a in self._arrays)
        step, stamp, seq, body = envelope_head(cls.SCHEMA, cls.VERSION, run, sender)
        pieces: list[bytes | tuple[str, str]] = [
            step,
            ("Q", "step"),
            stamp,
            ("Q", "stamp_ns"),
            seq,
            ("Q", "seq"),
            body,
        ]
        if self._scalar is not None:
            pieces += [b"\x81" + _packb(self._scalar) + b"\xcb", ("d", self._scalar)]
        else:
            if self._nested:
                pieces.append(b"\x81" + _packb("arrays"))
            pieces.append(_map_header(len(self._arrays)))
            for arr in self._arrays:
                pieces += [_packb(arr.name) + arr.header(), ("array", arr.name)]
        merged: list[bytes | tuple[str, str]] = []
        for piece in pieces:  # adjacent constants are one field
            if isinstance(piece, bytes) and merged and isinstance(merged[-1], bytes):
                merged[-1] += piece
            else:
                merged.append(piece)
        pack_fmt, unpack_fmt = [">"], [">"]
        self._template: list[Any] = []
        """The packed values, constants in place, variable fields to fill."""
        self._slot: dict[str | tuple[str, str], int] = {}
        """Variable field → its index among the packed values (an array's key is ("array", name),
        apart from the envelope's: grid1d's command has an array called `step`)."""
        got: dict[str, int] = {}
        """Number field → its index in the unpacked tuple (an array has none there: numpy reads
        it in place, never copied)."""
        consts: list[tuple[int, bytes]] = []
        """(index in the unpacked tuple, bytes) of every constant."""
        at = unpacked = 0  # bytes so far, and fields the unpack struct yields so far
        for piece in merged:
            if isinstance(piece, bytes):
                consts.append((unpacked, piece))
                unpacked += 1
                pack_fmt.append(f"{len(piece)}s")
                unpack_fmt.append(f"{len(piece)}s")
                self._template.append(piece)
                at += len(piece)
                continue
            code, name = piece
            self._slot[piece if code == "array" else name] = len(self._template)
            self._template.append(None)
            if code == "array":
                arr = next(a for a in self._arrays if a.name == name)
                arr.offset = at
                pack_fmt.append(f"{arr.nbytes}s")
                unpack_fmt.append(f"{arr.nbytes}x")
                at += arr.nbytes
            else:
                got[name] = unpacked
                unpacked += 1
                pack_fmt.append(code)
                unpack_fmt.append(code)
                at += 8
        self._pack = struct.Struct("".join(pack_fmt))
        self._unpack = struct.Struct("".join(unpack_fmt))
        self.size = self._pack.size
        assert self.size == at == self._unpack.size
        self._consts = tuple(c for _, c in consts)
        self._get_consts = itemgetter(*(i for i, _ in consts))  # at least two: never one item
        self._i_step, self._i_stamp, self._i_seq = got["step"], got["stamp_ns"], got["seq"]
        self._i_scalar = got.get(self._scalar) if self._scalar is not None else None

    def pack(self, step: int, stamp_ns: int, seq: int, body: dict[str, Any]) -> bytes | None:
        """The message's bytes, or None when `body` is not in this layout (the general encoder's job)."""
        values = self._template.copy()
        slot = self._slot
        values[slot["step"]], values[slot["stamp_ns"]], values[slot["seq"]] = step, stamp_ns, seq
        if self._scalar is not None:
            if body.keys() != {self._scalar}:
                return None
            try:
                values[slot[self._scalar]] = float(body[self._scalar])
            except (TypeError, ValueError):
                return None
        else:
            given = body.get("arrays") if self._nested else body
            if type(given) is not dict or (self._nested and body.keys() != {"arrays"}):
                return None
            if self.cls is Sensors and "basic" not in given:
                given = given | {"basic": np.zeros(0)}  # the field's default
            if given.keys() != self._array_names:
                return None
            for arr in self._arrays:
                raw = arr.raw(given[arr.name])
                if raw is None:
                    return None
                values[slot["array", arr.name]] = raw
        try:
            return self._pack.pack(*values)
        except (struct.error, TypeError, OverflowError):  # a step or stamp outside [0, 2**64)
            return None

    def unpack(self, data: bytes) -> Message | None:
        """The message, if `data` has exactly this layout and every value passes; else None."""
        if len(data) != self.size:
            return None
        v = self._unpack.unpack(data)
        if self._get_consts(v) != self._consts:
            return None
        if self._scalar is not None:
            x = v[self._i_scalar]
            if not REWARD_RANGE[0] <= x <= REWARD_RANGE[1]:  # NaN fails
                return None
            body: dict[str, Any] = {self._scalar: x}
        else:
            arrays = {}
            for arr in self._arrays:
                a = arr.read(data)
                if a is None:
                    return None
                arrays[arr.name] = a
            body = {"arrays": arrays} if self._nested else arrays
        msg = object.__new__(self.cls)  # every field is checked: skip the constructor's work
        msg.__dict__.update(
            run=self.run,
            step=v[self._i_step],
            sender=self.sender,
            stamp_ns=v[self._i_stamp],
            seq=v[self._i_seq],
            **body,
        )
        return msg


def _fields(cls: type[Message], iface: Interface | None) -> tuple[list[_Array], str | None]:
    """The body's arrays in wire order, and its one scalar field (the reward's), if any."""
    if cls is Reward:
        return [], "value"
    assert iface is not None
    if cls is Sensors:
        n, nb = iface.n_sensors, iface.n_basic
        return [_Array("values", _unit_vector(n)), _Array("basic", _unit_vector(nb))], None
    if cls is Action:
        return [_Array("values", _unit_vector(iface.n_actions))], None
    specs = getattr(iface, cls._SPEC)
    return [_Array(name, spec) for name, spec in specs.items()], None


def _unit_vector(n: int) -> BoundedArraySpec:
    """Sensor and action vectors: `n` float64 values, each in [0, 1]."""
    return BoundedArraySpec("unit", (n,), "float64", minimum=0.0, maximum=1.0)


def layout_for(cls: type[Message], iface: Interface | None) -> Callable[[str, str], Layout] | None:
    """A maker of `cls`'s layout for a run and sender under `iface`; None where there is none.

    None for the types without a fixed form (control, stats), for the array types without an
    interface, and on a big-endian host (the wire's arrays are little-endian).
    """
    if sys.byteorder != "little" or cls not in LAYOUT_TYPES:
        return None
    if iface is None and cls is not Reward:
        return None
    return lambda run, sender: Layout(cls, iface, run, sender)
