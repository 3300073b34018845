"""The envelope of a recorded message, and the JSON Schemas the log stores for each type.

The recorder keeps the raw bytes of every message it receives. It reads only the envelope
(schema, version, run, step, sender, stamp_ns, seq), which gives MCAP its `publish_time` and
`sequence` and the gap checker its per-sender counter. The body is never validated here:
a log holds what was on the bus, and validation belongs to whoever reads it back.
"""

from __future__ import annotations

import json
import struct
from typing import Any, NamedTuple

import msgpack

from schemas.layout import envelope_head
from schemas.messages import MESSAGE_TYPES

__all__ = ["Envelope", "HeadReader", "peek", "json_schema", "LIVELINESS_SCHEMA"]

LIVELINESS_SCHEMA = "becca.liveliness"
"""Schema of the recorder's own liveliness records (a token appearing or going away)."""


class Envelope(NamedTuple):
    """The head of one message, as far as the recorder needs it."""

    schema: str
    version: int
    run: str
    step: int
    sender: str
    stamp_ns: int
    seq: int
    body: Any


def peek(data: bytes) -> Envelope | None:
    """The envelope of `data`, or None when it is not a message of a known schema.

    Only the head is checked (types of the envelope fields, schema name known); the body is
    returned as decoded msgpack, unvalidated.
    """
    try:
        obj = msgpack.unpackb(data, raw=False, strict_map_key=False)
    except Exception:  # msgpack raises several unrelated types for bad input
        return None
    if not isinstance(obj, dict):
        return None
    try:
        env = Envelope(
            obj["schema"],
            obj["version"],
            obj["run"],
            obj["step"],
            obj["sender"],
            obj["stamp_ns"],
            obj["seq"],
            obj.get("body"),
        )
    except KeyError:
        return None
    ints_ok = all(
        isinstance(v, int) and not isinstance(v, bool) and v >= 0
        for v in (env.version, env.step, env.stamp_ns, env.seq)
    )
    strs_ok = all(isinstance(v, str) for v in (env.schema, env.run, env.sender))
    if not (ints_ok and strs_ok) or env.schema not in MESSAGE_TYPES:
        return None
    return env


_NUMBER = struct.Struct(">Q")
"""A fixed-width envelope number: msgpack's uint 64 (after its 0xcf marker), big-endian."""


class _Head:
    """The bytes around a fixed-width envelope's three numbers, and its constant fields."""

    def __init__(self, env: Envelope) -> None:
        self.before_step, self.before_stamp, self.before_seq, self.before_body = envelope_head(
            env.schema, env.version, env.run, env.sender
        )
        self.at_step = len(self.before_step)
        self.at_stamp = self.at_step + 8 + len(self.before_stamp)
        self.at_seq = self.at_stamp + 8 + len(self.before_seq)
        self.fields = env.schema, env.version, env.run, env.sender

    def read(self, data: bytes) -> Envelope | None:
        """`data`'s envelope (body None) if it has this head, else None."""
        if not (
            data.startswith(self.before_step)
            and data.startswith(self.before_stamp, self.at_step + 8)
            and data.startswith(self.before_seq, self.at_stamp + 8)
            and data.startswith(self.before_body, self.at_seq + 8)
        ):
            return None
        schema, version, run, sender = self.fields
        (step,), (stamp,), (seq,) = (
            _NUMBER.unpack_from(data, self.at_step),
            _NUMBER.unpack_from(data, self.at_stamp),
            _NUMBER.unpack_from(data, self.at_seq),
        )
        return Envelope(schema, version, run, step, sender, stamp, seq, None)


class HeadReader:
    """Envelopes of the loop's messages, read from their fixed-width heads, key by key.

    A lockstep message comes from its sender's fixed layout (`schemas.layout`): the same bytes
    on its key up to its step, then the step, stamp and sequence number at fixed places.
    `peek` decodes the whole message: 8–14 µs a message over the 50,000 lockstep messages of a
    recorded grid1d run, here. Reading the three numbers where the key's first message had
    them took 1.7–2.4 µs over the same messages. The body is not decoded, so it is None and
    its msgpack is not checked: this is for the loop's messages, which come in their senders'
    batches and whose bodies the recorder never reads. A message that does not fit its key's
    head is peeked in full; so is every message on a key whose first had no fixed-width head.
    """

    def __init__(self) -> None:
        self._heads: dict[str, _Head | None] = {}
        """Key → the head its first message had (None: it had none)."""

    def read(self, key: str, data: bytes) -> Envelope | None:
        """`data`'s envelope (body None where read from its head), or None if it is none."""
        head = self._heads.get(key)
        if head is not None and (env := head.read(data)) is not None:
            return env
        env = peek(data)
        if env is not None and key not in self._heads:
            head = _Head(env)
            self._heads[key] = head if head.read(data) == env._replace(body=None) else None
        return env


_ARRAY = {
    "type": "object",
    "description": "A numeric array: raw little-endian bytes (msgpack bin) with dtype and shape.",
    "properties": {
        "dtype": {"type": "string", "description": "numpy dtype string, e.g. '<f8'"},
        "shape": {"type": "array", "items": {"type": "integer", "minimum": 0}},
        "data": {"description": "msgpack bin: prod(shape) * itemsize bytes"},
    },
    "required": ["dtype", "shape", "data"],
}
_NAMED_ARRAYS = {"type": "object", "additionalProperties": _ARRAY}
_BODIES: dict[str, dict[str, Any]] = {
    "becca.observation": {"arrays": _NAMED_ARRAYS},
    "becca.command": {"arrays": _NAMED_ARRAYS},
    "becca.sensors": {"values": _ARRAY, "basic": _ARRAY},
    "becca.reward": {"value": {"type": "number", "minimum": -1, "maximum": 1}},
    "becca.action": {"values": _ARRAY},
    "becca.control": {
        "kind": {"enum": ["start", "stop", "reset", "done"]},
        "seed": {"type": ["integer", "null"]},
        "steps": {"type": ["integer", "null"]},
        "reason": {"type": "string"},
    },
    "becca.stats": {"values": {"type": "object"}},
    "becca.interface": {"interface": {"type": "object"}},
    "becca.scene": {
        "scene": {
            "type": "object",
            "description": "bodies (name, geoms), fixed geoms, meshes (vertices, faces arrays), "
            "cameras: see schemas/scene.py",
            "properties": {
                "bodies": {"type": "array"},
                "fixed": {"type": "array"},
                "meshes": {"type": "object", "additionalProperties": {"type": "object"}},
                "cameras": {"type": "array"},
            },
            "required": ["bodies", "fixed", "meshes", "cameras"],
        }
    },
}


def json_schema(name: str) -> bytes:
    """The JSON Schema (draft 2020-12) of message type `name`, as the log stores it.

    Raises:
        KeyError: `name` is neither a message type nor the liveliness record.
    """
    if name == LIVELINESS_SCHEMA:
        doc: dict[str, Any] = {
            "title": name,
            "description": "A process's liveliness token appeared (alive) or went away.",
            "type": "object",
            "properties": {"process": {"type": "string"}, "alive": {"type": "boolean"}},
            "required": ["process", "alive"],
        }
    else:
        cls = MESSAGE_TYPES[name]
        body = _BODIES.get(name, {})
        doc = {
            "title": name,
            "description": (cls.__doc__ or "").strip().splitlines()[0],
            "type": "object",
            "properties": {
                "schema": {"const": name},
                "version": {"const": cls.VERSION},
                "run": {"type": "string"},
                "step": {"type": "integer", "minimum": 0},
                "sender": {"type": "string"},
                "stamp_ns": {"type": "integer", "minimum": 0},
                "seq": {"type": "integer", "minimum": 0},
                "body": {"type": "object", "properties": body, "required": sorted(body)},
            },
            "required": ["schema", "version", "run", "step", "sender", "stamp_ns", "seq", "body"],
        }
    doc = {"$schema": "https://json-schema.org/draft/2020-12/schema", **doc}
    return json.dumps(doc, indent=1).encode()
