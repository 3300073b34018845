"""The wire contract: every message type round-trips, and `decode` rejects each kind of bad input
with `MessageRejected` and the right `.reason`."""

from __future__ import annotations

import dataclasses
import math
import re
from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from schemas.errors import BeccaError, MessageRejected
from schemas.messages import (
    CONTROL_KINDS,
    MESSAGE_TYPES,
    Action,
    Command,
    Control,
    Message,
    Observation,
    Reward,
    RunInterface,
    Sensors,
    Stats,
    WorldScene,
    decode,
    encode,
)
from schemas.scene import CameraPlacement, GeomShape, Mesh, Scene
from schemas.specs import ArraySpec, BoundedArraySpec
from world_procs.registry import make

IFACE = make("grid1d").interface()
ENVELOPE = ("schema", "version", "run", "step", "sender", "stamp_ns", "seq", "body")
HEAD = dict(run="demo", step=7, sender="tester", stamp_ns=123_456_789, seq=3)


SCENE = Scene(
    bodies={
        "arm": (
            GeomShape("link", "capsule", (0.02, 0.2, 0.0), (0.2, 0, 0), (1, 0, 0, 0), (1, 0, 0, 1)),
        ),
        "hand": (GeomShape("tet", "mesh", (0, 0, 0), (0, 0, 0), (1, 0, 0, 0), (0, 1, 0, 1), "t"),),
    },
    fixed=(
        GeomShape(
            "floor", "box", (1.0, 1.0, 0.01), (0, 0, -0.01), (1, 0, 0, 0), (0.5, 0.5, 0.5, 1)
        ),
    ),
    meshes={
        "t": Mesh(
            np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float32),
            np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]], dtype=np.uint32),
        )
    },
    cameras=(
        CameraPlacement("eye", "hand", (0, 0, 0.1), (1, 0, 0, 0), 45.0, (64, 48)),
        CameraPlacement("side", "", (1, 1, 1), (0.5, 0.5, 0.5, 0.5), 60.0),
    ),
)
"""A scene with a shape of every kind of body, a mesh, and cameras on a body and in the world."""


def one_hot(n: int, i: int) -> np.ndarray:
    out = np.zeros(n)
    out[i] = 1.0
    return out


VALID: dict[str, Message] = {
    "obs": Observation(
        **HEAD, arrays={"position": np.array([4], dtype=np.int64), "effort": np.array([2.0])}
    ),
    "command": Command(
        **HEAD, arrays={"step": np.array([-3], dtype=np.int64), "effort": np.array([3.0])}
    ),
    "sensors": Sensors(**HEAD, values=one_hot(9, 4)),
    "reward": Reward(**HEAD, value=-0.25),
    "action": Action(**HEAD, values=one_hot(8, 6)),
    "control": Control(**HEAD, kind="start", seed=5, steps=1000, reason="go"),
    "interface": RunInterface(**HEAD, interface=IFACE),
    "scene": WorldScene(**HEAD, scene=SCENE),
    "stats": Stats(
        **HEAD,
        values={
            "pid": 12,
            "steps_per_s": 1.5,
            "final": True,
            "host": "h",
            "none": None,
            "rejected": {"not_msgpack": 2},
            "list": [1, 2.5, "x"],
        },
    ),
}
"""One valid message of each type for the grid1d interface."""


def assert_same(a: Message, b: Message) -> None:
    """Field-by-field equality, arrays compared by value and dtype."""
    assert type(a) is type(b)
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            assert isinstance(y, np.ndarray), f.name
            np.testing.assert_array_equal(y, x, err_msg=f.name)
        elif f.name == "arrays":
            assert x.keys() == y.keys()
            for k in x:
                assert y[k].dtype == x[k].dtype and y[k].shape == x[k].shape, k
                np.testing.assert_array_equal(y[k], x[k], err_msg=k)
        else:
            assert y == x, f.name


def unpacked(msg: Message) -> dict[str, Any]:
    return msgpack.unpackb(encode(msg), raw=False)


def packed(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def reason_of(data: bytes, expect: type[Message] | None = None, iface=IFACE) -> str:
    with pytest.raises(MessageRejected) as e:
        decode(data, expect, iface)
    assert str(e.value).startswith(f"{e.value.reason}: ")
    return e.value.reason


def tampered(name: str, path: tuple, value: Any = None, *, delete: bool = False) -> bytes:
    """The valid message `name` with the item at `path` in its envelope replaced or deleted."""
    obj = unpacked(VALID[name])
    node = obj
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return packed(obj)


def array_map(arr: np.ndarray) -> dict[str, Any]:
    arr = np.ascontiguousarray(arr)
    return {"dtype": arr.dtype.str, "shape": list(arr.shape), "data": arr.tobytes()}


# --- round trips ------------------------------------------------------------------------------


def test_every_message_type_has_a_valid_sample():
    assert {type(m) for m in VALID.values()} == set(MESSAGE_TYPES.values())
    assert set(MESSAGE_TYPES) == {t.SCHEMA for t in MESSAGE_TYPES.values()}


@pytest.mark.parametrize("name", VALID)
@pytest.mark.parametrize("with_iface", [True, False], ids=["iface", "no-iface"])
def test_round_trip(name, with_iface):
    msg = VALID[name]
    back = decode(encode(msg), type(msg), IFACE if with_iface else None)
    assert_same(msg, back)
    assert_same(msg, decode(encode(msg)))  # no expected type: the schema picks it


@pytest.mark.parametrize("name", VALID)
def test_envelope_layout(name):
    msg = VALID[name]
    obj = unpacked(msg)
    assert tuple(obj) == ENVELOPE
    assert obj["schema"] == msg.SCHEMA and obj["schema"].startswith("becca.")
    assert obj["version"] == 1
    assert (obj["run"], obj["step"], obj["sender"], obj["stamp_ns"], obj["seq"]) == tuple(
        HEAD.values()
    )


def test_arrays_travel_as_little_endian_bytes_with_dtype_and_shape():
    values = np.linspace(0, 1, 9)
    body = unpacked(Sensors(**HEAD, values=values))["body"]
    assert body["values"] == {"dtype": "<f8", "shape": [9], "data": values.astype("<f8").tobytes()}
    big = values.astype(">f8")
    body = unpacked(Sensors(**HEAD, values=big))["body"]
    assert body["values"]["dtype"] == "<f8"
    np.testing.assert_array_equal(
        decode(encode(Sensors(**HEAD, values=big)), Sensors, IFACE).values, values
    )


def test_stamp_defaults_to_now_and_seq_to_zero():
    import time

    t0 = time.time_ns()
    msg = Reward(run="r", step=0, sender="s", value=0.0)
    assert t0 <= msg.stamp_ns <= time.time_ns() and msg.seq == 0


def test_decoding_against_the_interface_converts_to_spec_dtypes():
    # position travels as float but whole: the obs spec says int64
    msg = Observation(
        **HEAD, arrays={"position": np.array([4.0]), "effort": np.array([2], dtype=np.int32)}
    )
    back = decode(encode(msg), Observation, IFACE)
    assert back.arrays["position"].dtype == np.int64 and back.arrays["effort"].dtype == np.float64
    assert back.arrays["position"][0] == 4 and back.arrays["effort"][0] == 2.0


def test_zero_dimensional_arrays_keep_their_shape():
    msg = Observation(**HEAD, arrays={"temperature": np.array(21.5)})
    assert decode(encode(msg), Observation).arrays["temperature"].shape == ()


def test_encode_refuses_non_numeric_arrays():
    with pytest.raises(TypeError, match="numeric"):
        encode(Observation(**HEAD, arrays={"x": np.array(["a"])}))


RUN_NAMES = st.from_regex(r"[A-Za-z0-9_.\-]{1,16}", fullmatch=True)
HEADS = st.fixed_dictionaries(
    {
        "run": RUN_NAMES,
        "step": st.integers(0, 2**63 - 1),
        "sender": st.text(max_size=12),
        "stamp_ns": st.integers(0, 2**64 - 1),
        "seq": st.integers(0, 2**63 - 1),
    }
)
DTYPES = st.sampled_from(
    [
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
    ]
)
NAMED_ARRAYS = st.dictionaries(
    st.text(min_size=1, max_size=8),
    DTYPES.flatmap(
        lambda dt: hnp.arrays(
            dt,
            hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4),
            elements={"allow_nan": False} if dt.startswith("float") else None,
        )
    ),
    max_size=4,
)


def unit_vectors(max_size: int = 16):
    return hnp.arrays(np.float64, st.integers(0, max_size), elements=st.floats(0.0, 1.0))


SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**63), 2**64 - 1),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=8),
)
STATS_VALUES = st.dictionaries(
    st.text(max_size=8),
    st.one_of(
        SCALARS,
        st.lists(SCALARS, max_size=4),
        st.dictionaries(st.text(max_size=8), SCALARS, max_size=4),
    ),
    max_size=6,
)


@settings(max_examples=60, suppress_health_check=[HealthCheck.too_slow])
@given(head=HEADS, data=st.data())
def test_round_trip_property(head, data):
    """Any well-formed message of any type comes back unchanged."""
    cls = data.draw(st.sampled_from(sorted(MESSAGE_TYPES.values(), key=lambda c: c.SCHEMA)))
    if cls in (Observation, Command):
        msg = cls(**head, arrays=data.draw(NAMED_ARRAYS))
    elif cls is Sensors:
        msg = cls(**head, values=data.draw(unit_vectors()), basic=data.draw(unit_vectors(4)))
    elif cls is Reward:
        msg = cls(**head, value=data.draw(st.floats(-1.0, 1.0)))
    elif cls is Action:
        msg = cls(**head, values=data.draw(unit_vectors()))
    elif cls is Control:
        maybe_int = st.none() | st.integers(0, 2**63 - 1)
        msg = cls(
            **head,
            kind=data.draw(st.sampled_from(CONTROL_KINDS)),
            seed=data.draw(maybe_int),
            steps=data.draw(maybe_int),
            reason=data.draw(st.text(max_size=20)),
        )
    elif cls is RunInterface:
        msg = cls(**head, interface=IFACE)
    elif cls is WorldScene:
        msg = cls(**head, scene=SCENE)
    else:
        msg = cls(**head, values=data.draw(STATS_VALUES))
    back = decode(encode(msg), cls)
    assert_same(msg, back)


@pytest.mark.parametrize("name", ["grid1d", "handeye", "gym:FrozenLake-v1"])
def test_a_task_interface_round_trips_on_the_wire(name):
    iface = make(name).interface()
    back = decode(encode(RunInterface(**HEAD, interface=iface)), RunInterface)
    assert back.interface == iface


def test_bounded_specs_and_labels_round_trip_in_an_interface():
    from schemas.interface import Interface

    iface = Interface(
        n_sensors=2,
        n_actions=1,
        n_basic=1,
        obs_spec={
            "b": BoundedArraySpec("b", (2,), "float32", minimum=-2.0, maximum=3.0),
            "p": ArraySpec("p", (2, 3), "float32", labels=("x", "y")),
        },
        command_spec={"c": ArraySpec("c", (1,), "int64")},
        sensor_names=("s0", "s1"),
        action_names=("a",),
        family="f",
    )
    assert Interface.from_wire(iface.to_wire()) == iface


@pytest.mark.parametrize(
    "change",
    [
        {"n_sensors": "9"},
        {"obs_spec": [1, 2]},
        {"sensor_names": "position_0"},
        {"family": None},
    ],
    ids=["count", "specs", "names", "family"],
)
def test_a_malformed_interface_is_rejected(change):
    obj = unpacked(VALID["interface"])
    obj["body"]["interface"].update(change)
    assert reason_of(packed(obj), RunInterface) == "bad_field"


@pytest.mark.parametrize(
    ("path", "value", "says"),
    [
        (("bodies",), {"arm": []}, "bodies must be a list"),
        (("bodies", 0, "geoms", 0, "kind"), "plane", "kind must be one of"),
        (("bodies", 0, "geoms", 0, "pos"), [0.0, float("nan"), 0.0], "3 finite numbers"),
        (("bodies", 0, "geoms", 0, "rgba"), [2.0, 0, 0, 1], "colours in [0, 1]"),
        (("bodies", 1, "geoms", 0, "mesh"), "nosuchmesh", "names one of the scene's meshes"),
        (
            ("meshes", "t", "faces"),
            array_map(np.array([[0, 1, 9]], dtype=np.uint32)),
            "index vertex 9",
        ),
        (
            ("meshes", "t", "vertices"),
            array_map(np.zeros((2, 2), dtype=np.float32)),
            "(n, 3) floats",
        ),
        (("cameras", 0, "body"), "leg", "rides on body 'leg'"),
        (("cameras", 0, "fovy"), 200.0, "fovy must lie in (0, 180)"),
        (("cameras", 1, "resolution"), [64], "resolution must be [] or [width, height]"),
    ],
    ids=[
        "bodies",
        "kind",
        "nan",
        "colour",
        "mesh",
        "face",
        "vertices",
        "camera-body",
        "fovy",
        "res",
    ],
)
def test_a_malformed_scene_is_rejected_saying_what(path, value, says):
    obj = unpacked(VALID["scene"])
    node = obj["body"]["scene"]
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(MessageRejected, match=re.escape(says)) as e:
        decode(packed(obj), WorldScene)
    assert e.value.reason == "bad_field"


def test_a_scene_without_its_parts_is_rejected():
    obj = unpacked(VALID["scene"])
    del obj["body"]["scene"]["cameras"]
    with pytest.raises(MessageRejected, match="scene has no cameras"):
        decode(packed(obj), WorldScene)


@settings(max_examples=40)
@given(values=hnp.arrays(np.float32, 9, elements=st.floats(0.0, 1.0, width=32)))
def test_sensors_of_any_float_dtype_arrive_as_float64(values):
    back = decode(encode(Sensors(**HEAD, values=values)), Sensors, IFACE)
    assert back.values.dtype == np.float64
    np.testing.assert_array_equal(back.values, values.astype(np.float64))


# --- rejections: one test per reason ------------------------------------------------------------


def test_message_rejected_is_a_becca_value_error():
    e = MessageRejected("out_of_range", "x")
    assert isinstance(e, BeccaError) and isinstance(e, ValueError)
    assert e.reason == "out_of_range" and str(e) == "out_of_range: x"


@pytest.mark.parametrize(
    "data",
    [
        b"",
        b"\xc1",
        b"\x93\x01",
        encode(VALID["reward"])[:-2],
        encode(VALID["reward"]) + b"\x00",
        b"hello, world",
        bytes(range(256)),
        msgpack.packb({"schema": "becca.reward", 1: 2}),
    ],
    ids=[
        "empty",
        "reserved-byte",
        "short-array",
        "truncated",
        "trailing-bytes",
        "text",
        "all-bytes",
        "int-map-key",
    ],
)
def test_not_msgpack(data):
    assert reason_of(data) == "not_msgpack"


@pytest.mark.parametrize("obj", [[1, 2], 5, "becca.reward", None, 1.5, b"\x00"], ids=repr)
def test_not_a_map(obj):
    assert reason_of(packed(obj)) == "not_a_message"


@pytest.mark.parametrize(
    "schema", ["becca.nope", "becca.Reward", "", 5, None, ["becca.reward"]], ids=repr
)
def test_unknown_schema(schema):
    assert reason_of(tampered("reward", ("schema",), schema)) == "unknown_schema"


@pytest.mark.parametrize("name", VALID)
def test_wrong_schema_for_the_stream(name):
    msg = VALID[name]
    others = [t for t in MESSAGE_TYPES.values() if t is not type(msg)]
    for other in others:
        assert reason_of(encode(msg), other) == "wrong_schema"
    decode(encode(msg), type(msg), IFACE)  # and the right stream takes it


@pytest.mark.parametrize("version", [0, 2, 99, "1", 1.5, None], ids=repr)
@pytest.mark.parametrize("name", ["sensors", "control"])
def test_wrong_version(name, version):
    assert reason_of(tampered(name, ("version",), version)) == "wrong_version"


@pytest.mark.parametrize("field", ENVELOPE)
def test_missing_envelope_field(field):
    assert reason_of(tampered("action", (field,), delete=True)) == "missing_field"


@pytest.mark.parametrize(
    "name,field",
    [
        ("obs", "arrays"),
        ("command", "arrays"),
        ("sensors", "values"),
        ("sensors", "basic"),
        ("reward", "value"),
        ("action", "values"),
        ("control", "kind"),
        ("stats", "values"),
    ],
)
def test_missing_body_field(name, field):
    assert reason_of(tampered(name, ("body", field), delete=True)) == "missing_field"


@pytest.mark.parametrize(
    "field,value",
    [
        ("run", 5),
        ("run", None),
        ("sender", b"agent"),
        ("sender", 1),
        ("step", -1),
        ("step", 1.5),
        ("step", True),
        ("step", "7"),
        ("stamp_ns", -5),
        ("stamp_ns", "now"),
        ("seq", -1),
        ("seq", None),
        ("body", [1, 2]),
        ("body", "x"),
    ],
    ids=repr,
)
def test_bad_envelope_field_types(field, value):
    assert reason_of(tampered("sensors", (field,), value)) == "bad_field"


@pytest.mark.parametrize(
    "path,value",
    [
        (("body", "values"), [0.0] * 9),  # a list of floats, not an array map
        (("body", "values"), {"dtype": "<f8", "shape": [9]}),  # no data
        (("body", "values", "dtype"), "<U8"),
        (("body", "values", "dtype"), ">f8"),  # only little-endian travels
        (("body", "values", "dtype"), "|O"),
        (("body", "values", "dtype"), 8),
        (("body", "values", "shape"), "9"),
        (("body", "values", "shape"), [-9]),
        (("body", "values", "shape"), [9.0]),
        (("body", "values", "data"), "text"),
    ],
    ids=repr,
)
def test_bad_array_fields(path, value):
    assert reason_of(tampered("sensors", path, value)) == "bad_field"


@pytest.mark.parametrize(
    "name,path,value",
    [
        ("reward", ("body", "value"), "0.5"),
        ("reward", ("body", "value"), True),
        ("reward", ("body", "value"), None),
        ("reward", ("body", "value"), [0.5]),
        ("control", ("body", "kind"), "explode"),
        ("control", ("body", "kind"), 3),
        ("control", ("body", "seed"), -1),
        ("control", ("body", "seed"), 1.0),
        ("control", ("body", "seed"), True),
        ("control", ("body", "steps"), "10"),
        ("control", ("body", "reason"), 5),
        ("stats", ("body", "values"), [1, 2]),
        ("stats", ("body", "values"), {"a": {"b": {"c": 1}}}),
        ("stats", ("body", "values"), {"a": b"bytes"}),
        ("obs", ("body", "arrays"), [1, 2]),
        ("obs", ("body", "arrays", "extra"), array_map(np.zeros(1))),  # a field the interface lacks
        ("command", ("body", "arrays", "effort"), None),
    ],
    ids=repr,
)
def test_bad_body_fields(name, path, value):
    assert reason_of(tampered(name, path, value)) == "bad_field"


def test_obs_missing_an_interface_field_is_bad_field():
    assert reason_of(tampered("obs", ("body", "arrays", "effort"), delete=True)) == "bad_field"
    # without an interface the same message is fine: there is nothing to compare with
    decode(tampered("obs", ("body", "arrays", "effort"), delete=True), Observation)


def test_fractional_value_for_an_integer_field_is_bad_field_not_wrong_length():
    assert (
        reason_of(tampered("command", ("body", "arrays", "step"), array_map(np.array([1.5]))))
        == "bad_field"
    )


@pytest.mark.parametrize(
    "name,path,value",
    [
        ("sensors", ("body", "values"), array_map(np.zeros(8))),  # grid1d has 9 sensors
        ("sensors", ("body", "values"), array_map(np.zeros(10))),
        ("sensors", ("body", "values"), array_map(np.zeros((3, 3)))),
        ("sensors", ("body", "basic"), array_map(np.zeros(1))),  # and no basic features
        ("action", ("body", "values"), array_map(np.zeros(9))),  # and 8 actions
        ("action", ("body", "values"), array_map(np.zeros(0))),
        ("action", ("body", "values"), array_map(np.float64(0.5))),
        ("obs", ("body", "arrays", "position"), array_map(np.array([1, 2]))),
        ("command", ("body", "arrays", "effort"), array_map(np.zeros((1, 1)))),
        ("sensors", ("body", "values", "data"), bytes(71)),  # bytes don't fill the shape
        ("action", ("body", "values", "data"), bytes(72)),
    ],
    ids=repr,
)
def test_wrong_array_length_for_the_interface(name, path, value):
    assert reason_of(tampered(name, path, value)) == "wrong_length"


def test_lengths_are_free_without_an_interface():
    msg = Sensors(**HEAD, values=np.zeros(3), basic=np.ones(2))
    assert decode(encode(msg), Sensors).values.shape == (3,)
    assert reason_of(encode(msg), Sensors, IFACE) == "wrong_length"


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf], ids=["nan", "inf", "-inf"])
@pytest.mark.parametrize(
    "name,path,n",
    [
        ("sensors", ("body", "values"), 9),
        ("sensors", ("body", "basic"), 0),
        ("action", ("body", "values"), 8),
        ("obs", ("body", "arrays", "effort"), 1),
        ("command", ("body", "arrays", "effort"), 1),
    ],
)
def test_nonfinite_arrays(name, path, n, bad):
    if n == 0:
        value = np.array([bad])
        assert reason_of(tampered(name, path, array_map(value)), iface=None) == "nonfinite"
        return
    value = np.full(n, 0.5)
    value[-1] = bad
    assert reason_of(tampered(name, path, array_map(value))) == "nonfinite"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf], ids=["nan", "inf", "-inf"])
def test_nonfinite_reward_and_stats(bad):
    assert reason_of(tampered("reward", ("body", "value"), bad)) == "nonfinite"
    assert reason_of(tampered("stats", ("body", "values"), {"rate": bad})) == "bad_field"


@pytest.mark.parametrize(
    "name,path,bad",
    [
        ("sensors", ("body", "values"), 1.5),
        ("sensors", ("body", "values"), -0.001),
        ("action", ("body", "values"), 1.0001),
        ("action", ("body", "values"), -1.0),
    ],
)
@pytest.mark.parametrize("with_iface", [True, False], ids=["iface", "no-iface"])
def test_out_of_range_vectors(name, path, bad, with_iface):
    n = 9 if name == "sensors" else 8
    value = np.full(n, 0.5)
    value[3] = bad
    assert (
        reason_of(tampered(name, path, array_map(value)), iface=IFACE if with_iface else None)
        == "out_of_range"
    )


def test_out_of_range_basic_features():
    assert (
        reason_of(tampered("sensors", ("body", "basic"), array_map(np.array([2.0]))), iface=None)
        == "out_of_range"
    )


@pytest.mark.parametrize("value", [1.0001, -1.0001, 2, -5, 1e300], ids=repr)
def test_out_of_range_reward(value):
    assert reason_of(tampered("reward", ("body", "value"), value)) == "out_of_range"


@pytest.mark.parametrize("value", [-1.0, 1.0, 0, -1, 1, 0.0], ids=repr)
def test_reward_bounds_are_inclusive_and_ints_allowed(value):
    assert decode(tampered("reward", ("body", "value"), value), Reward).value == float(value)


@pytest.mark.parametrize("value", [0.0, 1.0])
def test_vector_bounds_are_inclusive(value):
    decode(encode(Sensors(**HEAD, values=np.full(9, value))), Sensors, IFACE)
    decode(encode(Action(**HEAD, values=np.full(8, value))), Action, IFACE)


# --- decode only ever raises MessageRejected ----------------------------------------------------


def _decode_or_reject(data: bytes) -> None:
    try:
        decode(data, None, IFACE)
    except MessageRejected:
        pass


@settings(max_examples=300)
@given(st.binary(max_size=200))
def test_arbitrary_bytes_never_crash_decode(data):
    _decode_or_reject(data)


@settings(max_examples=300)
@given(name=st.sampled_from(sorted(VALID)), data=st.data())
def test_corrupted_valid_messages_never_crash_decode(name, data):
    raw = bytearray(encode(VALID[name]))
    for _ in range(data.draw(st.integers(1, 4))):
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] = data.draw(st.integers(0, 255))
    _decode_or_reject(bytes(raw))


JUNK = st.recursive(
    SCALARS | st.binary(max_size=16),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=4)
    ),
    max_leaves=10,
)


@settings(max_examples=300)
@given(name=st.sampled_from(sorted(VALID)), data=st.data())
def test_any_value_in_any_field_never_crashes_decode(name, data):
    """Replace one envelope or body item (or an array map's part) by arbitrary msgpack data."""
    obj = unpacked(VALID[name])
    paths = [(k,) for k in obj] + [("body", k) for k in obj["body"]]
    for k, v in obj["body"].items():
        if isinstance(v, dict):
            paths += [("body", k, kk) for kk in v]
    path = data.draw(st.sampled_from(paths))
    value = data.draw(JUNK)
    _decode_or_reject(tampered(name, path, value))


@pytest.mark.parametrize(
    "shape", [[2**63, 0], [0] * 65, [1] * 65], ids=["huge-dim", "65-zero-dims", "65-unit-dims"]
)
def test_impossible_shapes_are_rejected_not_crashing(shape):
    data = b"" if 0 in shape else bytes(8)
    value = {"dtype": "<f8", "shape": shape, "data": data}
    assert reason_of(tampered("sensors", ("body", "values"), value)) in (
        "bad_field",
        "wrong_length",
    )


@pytest.mark.parametrize("dtype", [[], ["<f8"], {"a": 1}], ids=repr)
def test_unhashable_dtype_is_rejected_not_crashing(dtype):
    assert reason_of(tampered("sensors", ("body", "values", "dtype"), dtype)) == "bad_field"


def test_boolean_shape_is_rejected_not_crashing():
    value = {"dtype": "<f8", "shape": [False, False], "data": b""}
    assert reason_of(tampered("sensors", ("body", "basic"), value), iface=None) == "bad_field"
