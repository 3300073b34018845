"""Message types of the wire contract, and their msgpack codec.

Every message is a msgpack map with the same envelope (schema name and version, run id, step
index, sender, timestamp in ns, the sender's per-stream sequence number) around a `body`.
Arrays travel as raw little-endian bytes with dtype and shape. `decode` validates everything it
returns: a message from the bus that fails raises `MessageRejected` with a reason and a clear
detail, so a process logs it, counts it and carries on.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Any, ClassVar, TypeVar

import msgpack
import numpy as np

from .errors import MessageRejected
from .interface import Interface
from .scene import Scene
from .specs import SpecViolation

__all__ = [
    "Message",
    "Observation",
    "Sensors",
    "Reward",
    "Action",
    "Command",
    "Control",
    "Stats",
    "RunInterface",
    "WorldScene",
    "MESSAGE_TYPES",
    "REWARD_RANGE",
    "encode",
    "decode",
    "now_ns",
]

MAX_DIMS = 32
"""Most dimensions an array on the bus may have (numpy's own limit is 64)."""
REWARD_RANGE = (-1.0, 1.0)
"""The reward's bounds on the wire (the reward calculator's output)."""
CONTROL_KINDS = ("start", "stop", "reset", "done")
"""start: begin stepping; stop: finish and exit; reset: restart the world; done: world finished."""

M = TypeVar("M", bound="Message")


def now_ns() -> int:
    """Wall-clock time in ns, the timestamp every message carries."""
    return time.time_ns()


def _pack_array(arr: np.ndarray) -> dict[str, Any]:
    arr = np.asarray(arr)  # tobytes() writes C order; keeps 0-d arrays 0-d
    wire = _WIRE_NAMES.get(arr.dtype)
    if wire is not None:  # already little-endian: no conversion (the per-step case)
        return {"dtype": wire, "shape": list(arr.shape), "data": arr.tobytes()}
    if arr.dtype.kind not in "biuf":
        raise TypeError(f"only numeric arrays travel on the bus, got dtype {arr.dtype}")
    little = arr.dtype.newbyteorder("<")
    return {"dtype": little.str, "shape": list(arr.shape), "data": arr.astype(little).tobytes()}


_DTYPES: dict[str, np.dtype] = {
    np.dtype(t).newbyteorder("<").str: np.dtype(t).newbyteorder("<")
    for t in (
        "bool",
        "int8",
        "int16",
        "int32",
        "int64",
        "uint8",
        "uint16",
        "uint32",
        "uint64",
        "float16",
        "float32",
        "float64",
    )
}
"""The numeric dtypes allowed on the bus, by their little-endian wire name."""
_WIRE_NAMES: dict[np.dtype, str] = {dt: name for name, dt in _DTYPES.items()}
"""The wire name of each allowed dtype that needs no byte swap to travel."""


def _unpack_array(name: str, obj: Any) -> np.ndarray:
    if not isinstance(obj, dict) or not {"dtype", "shape", "data"} <= obj.keys():
        raise MessageRejected("bad_field", f"{name}: expected an array map with dtype, shape, data")
    wire_dtype, shape, data = obj["dtype"], obj["shape"], obj["data"]
    dtype = _DTYPES.get(wire_dtype) if isinstance(wire_dtype, str) else None
    if dtype is None:
        raise MessageRejected(
            "bad_field", f"{name}: dtype {obj['dtype']!r} is not an allowed numeric dtype"
        )
    if (
        not isinstance(shape, list)
        or len(shape) > MAX_DIMS
        or not all(type(d) is int and d >= 0 for d in shape)
    ):
        raise MessageRejected("bad_field", f"{name}: shape must be a list of sizes, got {shape!r}")
    if not isinstance(data, bytes):
        raise MessageRejected("bad_field", f"{name}: data must be bytes, got {type(data).__name__}")
    expected = math.prod(shape) * dtype.itemsize
    if len(data) != expected:
        raise MessageRejected(
            "wrong_length",
            f"{name}: shape {shape} of {dtype.str} needs {expected} bytes, got {len(data)}",
        )
    try:
        arr = np.frombuffer(data, dtype=dtype)  # read-only view of the message bytes
        if len(shape) != 1:
            arr = arr.reshape(shape)
    except ValueError as e:  # a shape numpy cannot build (e.g. a dimension past 2**63)
        raise MessageRejected("bad_field", f"{name}: shape {shape}: {e}") from None
    return arr if dtype.isnative else arr.astype(dtype.newbyteorder("="))


def _check_values(
    name: str, arr: np.ndarray, lo: float, hi: float, length: int | None
) -> np.ndarray:
    if arr.ndim != 1:
        raise MessageRejected("wrong_length", f"{name}: expected a vector, got shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise MessageRejected(
            "wrong_length", f"{name}: this run's interface has {length} values, got {arr.shape[0]}"
        )
    if arr.dtype != np.float64:
        arr = arr.astype(np.float64)
    if arr.size:
        low, high = arr.min(), arr.max()
        if not (low >= lo and high <= hi):  # also true for NaN, which compares false
            if not np.isfinite(arr).all():
                raise MessageRejected("nonfinite", f"{name}: contains NaN or inf")
            raise MessageRejected(
                "out_of_range",
                f"{name}: values must lie in [{lo:g}, {hi:g}], got min {low:g}, max {high:g}",
            )
    return arr


def _check_arrays(name: str, obj: Any, specs: dict[str, Any] | None) -> dict[str, np.ndarray]:
    if not isinstance(obj, dict) or not all(isinstance(k, str) for k in obj):
        raise MessageRejected("bad_field", f"{name}: expected a map of named arrays")
    arrays = {k: _unpack_array(f"{name}.{k}", v) for k, v in obj.items()}
    if specs is None:
        return arrays
    if arrays.keys() != specs.keys():
        raise MessageRejected(
            "bad_field",
            f"{name}: expected fields {sorted(specs)}, got {sorted(arrays)}",
        )
    try:
        return {k: specs[k].validate(v) for k, v in arrays.items()}
    except SpecViolation as e:
        raise MessageRejected(e.reason, f"{name}.{e}") from None


@dataclass(frozen=True, kw_only=True)
class Message:
    """Envelope fields shared by every message; subclasses add the body."""

    SCHEMA: ClassVar[str]
    VERSION: ClassVar[int] = 1

    run: str
    step: int
    sender: str
    stamp_ns: int = field(default_factory=now_ns)
    seq: int = 0

    def body(self) -> dict[str, Any]:
        """The message's payload as msgpack-ready values."""
        return {}

    @classmethod
    def from_body(
        cls: type[M], head: dict[str, Any], body: dict[str, Any], iface: Interface | None
    ) -> M:
        """Builds the message from a decoded body, validating it against `iface` when given."""
        return cls(**head)


@dataclass(frozen=True, kw_only=True)
class _NamedArrays(Message):
    """A body of named arrays, checked against one of the interface's specs."""

    _SPEC: ClassVar[str]
    """The `Interface` attribute holding this message's specs."""
    _LABEL: ClassVar[str]
    arrays: dict[str, np.ndarray]

    def body(self) -> dict[str, Any]:
        """Named arrays."""
        return {"arrays": {k: _pack_array(v) for k, v in self.arrays.items()}}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        specs = getattr(iface, cls._SPEC) if iface else None
        return cls(**head, arrays=_check_arrays(cls._LABEL, _field(body, "arrays"), specs))


@dataclass(frozen=True, kw_only=True)
class Observation(_NamedArrays):
    """World → preprocessing and reward: the world's raw state, in its own units."""

    SCHEMA = "becca.observation"
    _SPEC = "obs_spec"
    _LABEL = "obs"


@dataclass(frozen=True, kw_only=True)
class Command(_NamedArrays):
    """Preprocessing → world: the command for the world, in its own units."""

    SCHEMA = "becca.command"
    _SPEC = "command_spec"
    _LABEL = "command"


@dataclass(frozen=True, kw_only=True)
class Sensors(Message):
    """Preprocessing → agent: sensor values and optional basic features, all in [0, 1]."""

    SCHEMA = "becca.sensors"
    values: np.ndarray
    basic: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def body(self) -> dict[str, Any]:
        """Sensor and basic-feature vectors."""
        return {"values": _pack_array(self.values), "basic": _pack_array(self.basic)}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        n, nb = (iface.n_sensors, iface.n_basic) if iface else (None, None)
        values = _check_values("sensors", _unpack_array("sensors", _field(body, "values")), 0, 1, n)
        basic = _check_values("basic", _unpack_array("basic", _field(body, "basic")), 0, 1, nb)
        return cls(**head, values=values, basic=basic)


@dataclass(frozen=True, kw_only=True)
class Reward(Message):
    """Reward calculator → agent: the reward for step `step`, in [-1, 1]."""

    SCHEMA = "becca.reward"
    value: float

    def body(self) -> dict[str, Any]:
        """The scalar reward."""
        return {"value": float(self.value)}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        value = _field(body, "value")
        if not isinstance(value, float | int) or isinstance(value, bool):
            raise MessageRejected("bad_field", f"reward: expected a number, got {value!r}")
        if not math.isfinite(value):
            raise MessageRejected("nonfinite", f"reward: {value!r} is not finite")
        if not REWARD_RANGE[0] <= value <= REWARD_RANGE[1]:
            raise MessageRejected("out_of_range", f"reward: must lie in [-1, 1], got {value:g}")
        return cls(**head, value=float(value))


@dataclass(frozen=True, kw_only=True)
class Action(Message):
    """Agent → preprocessing: action magnitudes in [0, 1]."""

    SCHEMA = "becca.action"
    values: np.ndarray

    def body(self) -> dict[str, Any]:
        """The action vector."""
        return {"values": _pack_array(self.values)}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        n = iface.n_actions if iface else None
        values = _check_values("action", _unpack_array("action", _field(body, "values")), 0, 1, n)
        return cls(**head, values=values)


@dataclass(frozen=True, kw_only=True)
class Control(Message):
    """Supervisor → processes (and world → supervisor for `done`): run control.

    `start` carries the seed and step count; `step` is the first step index. `stop` asks every
    process to finish what it holds and exit. `reset` restarts the world from `seed`.
    """

    SCHEMA = "becca.control"
    kind: str
    seed: int | None = None
    steps: int | None = None
    reason: str = ""

    def body(self) -> dict[str, Any]:
        """Kind and its parameters."""
        return {"kind": self.kind, "seed": self.seed, "steps": self.steps, "reason": self.reason}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        kind = _field(body, "kind")
        if kind not in CONTROL_KINDS:
            raise MessageRejected(
                "bad_field", f"control: kind must be one of {CONTROL_KINDS}, got {kind!r}"
            )
        seed, steps, reason = body.get("seed"), body.get("steps"), body.get("reason", "")
        for name, v in (("seed", seed), ("steps", steps)):
            if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < 0):
                raise MessageRejected(
                    "bad_field", f"control: {name} must be a whole number ≥ 0, got {v!r}"
                )
        if not isinstance(reason, str):
            raise MessageRejected("bad_field", f"control: reason must be text, got {reason!r}")
        return cls(**head, kind=kind, seed=seed, steps=steps, reason=reason)


_STAT_SCALARS = (int, float, str, bool, type(None))


@dataclass(frozen=True, kw_only=True)
class Stats(Message):
    """A process's health: step rate, last step, rejected-message counts, free-form numbers."""

    SCHEMA = "becca.stats"
    values: dict[str, Any]

    def body(self) -> dict[str, Any]:
        """A flat or one-level-nested map of scalars."""
        return {"values": self.values}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        values = _field(body, "values")

        def ok(v: Any, depth: int) -> bool:
            if isinstance(v, _STAT_SCALARS):
                return not isinstance(v, float) or math.isfinite(v)
            if isinstance(v, list) and depth < 2:
                return all(ok(x, depth + 1) for x in v)
            if isinstance(v, dict) and depth < 2:
                return all(isinstance(k, str) and ok(x, depth + 1) for k, x in v.items())
            return False

        if not isinstance(values, dict) or not ok(values, 0):
            raise MessageRejected(
                "bad_field", "stats: expected a map of finite scalars, nested at most twice"
            )
        return cls(**head, values=values)


@dataclass(frozen=True, kw_only=True)
class RunInterface(Message):
    """Preprocessing → whoever asks (the agent): the run's interface, as a query's reply.

    The agent knows no world: it learns the sensor, basic-feature and action counts and names,
    the world's specs and its family from this reply (`becca/<run>/preprocess/interface`).
    """

    SCHEMA = "becca.interface"
    interface: Interface

    def body(self) -> dict[str, Any]:
        """The interface's wire form (`Interface.to_wire`)."""
        return {"interface": self.interface.to_wire()}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        try:
            interface = Interface.from_wire(_field(body, "interface"))
        except ValueError as e:
            raise MessageRejected("bad_field", str(e)) from None
        return cls(**head, interface=interface)


@dataclass(frozen=True, kw_only=True)
class WorldScene(Message):
    """World → whoever draws it (recorder, viewers): its bodies, shapes, meshes and cameras.

    Published once when the run starts (and when a restarted world comes back) on
    `becca/<run>/world/scene`, where the world also answers queries for it (`schemas.scene`).
    """

    SCHEMA = "becca.scene"
    scene: Scene

    def body(self) -> dict[str, Any]:
        """The scene's wire form (`Scene.to_wire`), its mesh arrays as raw bytes."""
        return {"scene": self.scene.to_wire(_pack_array)}

    @classmethod
    def from_body(cls, head, body, iface):  # noqa: D102
        try:
            scene = Scene.from_wire(_field(body, "scene"), _unpack_array)
        except MessageRejected:  # a malformed mesh array
            raise
        except ValueError as e:
            raise MessageRejected("bad_field", str(e)) from None
        return cls(**head, scene=scene)


MESSAGE_TYPES: dict[str, type[Message]] = {
    t.SCHEMA: t
    for t in (
        Observation,
        Command,
        Sensors,
        Reward,
        Action,
        Control,
        Stats,
        RunInterface,
        WorldScene,
    )
}
"""Every message type by schema name."""

_HEAD = {f.name: f.type for f in fields(Message)}


def _field(body: dict[str, Any], name: str) -> Any:
    try:
        return body[name]
    except KeyError:
        raise MessageRejected("missing_field", f"body has no field {name!r}") from None


def encode(msg: Message) -> bytes:
    """The message as msgpack bytes."""
    return msgpack.packb(
        {
            "schema": msg.SCHEMA,
            "version": msg.VERSION,
            "run": msg.run,
            "step": msg.step,
            "sender": msg.sender,
            "stamp_ns": msg.stamp_ns,
            "seq": msg.seq,
            "body": msg.body(),
        },
        use_bin_type=True,
    )


def decode(data: bytes, expect: type[M] | None = None, iface: Interface | None = None) -> M:
    """Decodes and validates one message.

    Args:
        data: The bytes received.
        expect: The message type this stream carries; another schema is rejected.
        iface: The run's interface; when given, array lengths and fields are checked against it.

    Raises:
        MessageRejected: with `reason` one of not_msgpack, not_a_message, unknown_schema,
            wrong_schema, wrong_version, missing_field, bad_field, wrong_length, nonfinite,
            out_of_range.
    """
    try:
        obj = msgpack.unpackb(data, raw=False, strict_map_key=True)
    except Exception as e:  # msgpack raises several unrelated types for bad input
        raise MessageRejected("not_msgpack", f"{type(e).__name__}: {e}") from None
    if not isinstance(obj, dict):
        raise MessageRejected("not_a_message", f"expected a msgpack map, got {type(obj).__name__}")
    schema = _field(obj, "schema")
    cls = MESSAGE_TYPES.get(schema) if isinstance(schema, str) else None
    if cls is None:
        raise MessageRejected(
            "unknown_schema", f"schema {schema!r} is not one of {sorted(MESSAGE_TYPES)}"
        )
    if expect is not None and cls is not expect:
        raise MessageRejected("wrong_schema", f"expected {expect.SCHEMA}, got {schema}")
    version = _field(obj, "version")
    if version != cls.VERSION:
        raise MessageRejected(
            "wrong_version", f"{schema} version {version!r}, this build speaks {cls.VERSION}"
        )
    head = {name: _field(obj, name) for name in _HEAD}
    for name, want in (
        ("run", str),
        ("sender", str),
        ("step", int),
        ("stamp_ns", int),
        ("seq", int),
    ):
        v = head[name]
        if not isinstance(v, want) or isinstance(v, bool) or (want is int and v < 0):
            raise MessageRejected(
                "bad_field",
                f"{name} must be {'a whole number ≥ 0' if want is int else 'text'}, got {v!r}",
            )
    body = _field(obj, "body")
    if not isinstance(body, dict):
        raise MessageRejected("bad_field", f"body must be a map, got {type(body).__name__}")
    return cls.from_body(head, body, iface)  # type: ignore[return-value]
