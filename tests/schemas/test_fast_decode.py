"""The per-stream decoders accept, return and reject exactly what `decode` does.

Messages come both in the fixed layout a publisher writes (`schemas.layout`) and in the general
encoder's form; every decoder is first shown one valid message in the layout, so its fast path
is armed when the message under test arrives.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_messages import assert_same  # the rootdir-less test layout puts this folder on sys.path

from schemas.errors import MessageRejected
from schemas.fast_decode import MAX_LAYOUTS, build_decoder
from schemas.layout import Layout
from schemas.messages import Action, Command, Message, Observation, Reward, Sensors, decode, encode
from world_procs.registry import make

HEAD = dict(run="demo", step=7, sender="tester", stamp_ns=123_456_789, seq=3)
TASKS = ("grid1d", "grid2d", "arm1d", "handeye", "gym:CartPole-v1")
IFACES = {name: make(name).interface() for name in TASKS}


def samples(task: str) -> dict[type[Message], Message]:
    """A valid message of every per-step type under `task`'s interface."""
    iface = IFACES[task]
    rng = np.random.default_rng(0)
    arrays = lambda specs: {k: s.generate_value() for k, s in specs.items()}  # noqa: E731
    return {
        Observation: Observation(**HEAD, arrays=arrays(iface.obs_spec)),
        Command: Command(**HEAD, arrays=arrays(iface.command_spec)),
        Sensors: Sensors(
            **HEAD, values=rng.random(iface.n_sensors), basic=rng.random(iface.n_basic)
        ),
        Action: Action(**HEAD, values=rng.random(iface.n_actions)),
        Reward: Reward(**HEAD, value=-0.5),
    }


def body_of(msg: Message) -> dict[str, Any]:
    return {f: getattr(msg, f) for f in ("values", "basic", "value", "arrays") if hasattr(msg, f)}


def layout_bytes(task: str, cls: type[Message], msg: Message | None = None) -> bytes:
    """`msg` (by default the task's sample of `cls`) as its publisher writes it."""
    msg = msg or samples(task)[cls]
    layout = Layout(cls, IFACES[task], msg.run, msg.sender)
    data = layout.pack(msg.step, msg.stamp_ns, msg.seq, body_of(msg))
    assert data is not None, (task, cls)
    return data


def armed(task: str, cls: type[Message], iface: Any = "task") -> Any:
    """A decoder of `cls` that has seen one valid message of HEAD's sender in its layout."""
    decoder = build_decoder(cls, IFACES[task] if iface == "task" else iface)
    decoder(layout_bytes(task, cls))
    return decoder


def outcome(fn: Any, data: bytes) -> Message | tuple[str, str]:
    try:
        return fn(data)
    except MessageRejected as e:
        return e.reason, str(e)


def assert_equivalent(data: bytes, cls: type[Message], task: str) -> None:
    iface = IFACES[task]
    fast, slow = outcome(armed(task, cls), data), outcome(lambda d: decode(d, cls, iface), data)
    if isinstance(slow, tuple):
        assert fast == slow
    else:
        assert isinstance(fast, Message), fast
        assert_same(fast, slow)


@pytest.mark.parametrize("task", TASKS)
def test_layout_bytes_are_the_message(task):
    """What a publisher writes decodes, in general terms and on the fast path, to its message."""
    for cls, msg in samples(task).items():
        data = layout_bytes(task, cls)
        assert_same(decode(data, cls, IFACES[task]), msg)
        assert_same(armed(task, cls)(data), msg)
        assert_equivalent(data, cls, task)


@pytest.mark.parametrize("task", TASKS)
def test_general_encoding_decodes_the_same(task):
    for cls, msg in samples(task).items():
        assert_equivalent(encode(msg), cls, task)
        assert_same(armed(task, cls)(encode(msg)), msg)


def test_without_an_interface_only_the_reward_has_a_layout():
    for cls, msg in samples("grid1d").items():
        decoder = build_decoder(cls, None)
        assert_same(decoder(encode(msg)), decode(encode(msg), cls))


def test_the_fast_path_is_taken_for_valid_messages(monkeypatch):
    """After a sender's first message, its valid messages never reach the general decoder."""
    import schemas.fast_decode as fd

    decoders = {cls: armed("arm1d", cls) for cls in samples("arm1d")}
    monkeypatch.setattr(fd, "decode", lambda *a: pytest.fail("fell back to decode"))
    for cls, msg in samples("arm1d").items():
        later = dataclasses.replace(msg, step=msg.step + 1, seq=msg.seq + 1, stamp_ns=2**63)
        assert_same(decoders[cls](layout_bytes("arm1d", cls, later)), later)


def test_a_decoder_keeps_a_few_senders_layouts(monkeypatch):
    import schemas.fast_decode as fd

    msg = samples("grid1d")[Sensors]
    senders = [dataclasses.replace(msg, sender=f"preprocess{i}") for i in range(MAX_LAYOUTS + 1)]
    decoder = build_decoder(Sensors, IFACES["grid1d"])
    for m in senders:
        decoder(layout_bytes("grid1d", Sensors, m))
    calls = []
    monkeypatch.setattr(fd, "decode", lambda *a: calls.append(a) or decode(*a))
    for m in senders:
        assert_same(decoder(layout_bytes("grid1d", Sensors, m)), m)
    assert len(calls) == 1  # only the sender past MAX_LAYOUTS still takes the general path


def test_pack_leaves_other_forms_to_the_general_encoder():
    iface = IFACES["grid1d"]
    layout = Layout(Sensors, iface, "demo", "tester")
    good = np.zeros(iface.n_sensors)
    assert layout.pack(1, 2, 3, {"values": good}) is not None  # `basic` defaults to none
    for body in (
        {"values": good.astype(np.float32)},
        {"values": np.zeros(iface.n_sensors + 1)},
        {"values": good, "basic": np.zeros(1)},
        {"values": good, "extra": good},
        {},
    ):
        assert layout.pack(1, 2, 3, body) is None, body
    assert (
        layout.pack(-1, 2, 3, {"values": good}) is None
    )  # a step msgpack's fixed width cannot hold
    reward = Layout(Reward, None, "demo", "tester")
    assert reward.pack(1, 2, 3, {"value": "high"}) is None
    command = Layout(Command, iface, "demo", "tester")
    assert command.pack(1, 2, 3, {"arrays": {"step": np.zeros(1, np.int32)}}) is None


ODD_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(2**63), 2**64 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([-0.0, 1.0000001, -1.0000001, 2.0, 1e308]),
    st.text(max_size=4),
    st.binary(max_size=40),
    st.sampled_from(["<f8", "<f4", ">f8", "<i8", "|b1", "<u1", "float64"]),
    st.lists(st.integers(-2, 40), max_size=3),
    st.dictionaries(st.sampled_from(["dtype", "shape", "data"]), st.integers(0, 3), max_size=3),
)


def paths(obj: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key path into the nested maps of a decoded message."""
    out = [prefix] if prefix else []
    if isinstance(obj, dict):
        for k, v in obj.items():
            out += paths(v, (*prefix, k))
    return out


def tamper(obj: dict, path: tuple, value: Any, delete: bool) -> dict:
    obj = copy.deepcopy(obj)
    parent = obj
    for k in path[:-1]:
        parent = parent[k]
    if delete:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    return obj


def draw_message(data: st.DataObject) -> tuple[str, type[Message], dict]:
    """A task, a per-step message type and a valid message of it as its decoded msgpack map."""
    task = data.draw(st.sampled_from(TASKS))
    cls, msg = data.draw(st.sampled_from(list(samples(task).items())))
    return task, cls, msgpack.unpackb(encode(msg), raw=False)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_tampered_messages_decode_or_fail_the_same(data):
    task, cls, obj = draw_message(data)
    path = data.draw(st.sampled_from(paths(obj)))
    delete = data.draw(st.booleans())
    value = data.draw(ODD_VALUES)
    bad = msgpack.packb(tamper(obj, path, value, delete), use_bin_type=True)
    assert_equivalent(bad, cls, task)


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_damaged_layout_bytes_decode_or_fail_the_same(data):
    """Any bytes of a publisher's message overwritten, cut off or added to."""
    task = data.draw(st.sampled_from(TASKS))
    cls = data.draw(st.sampled_from(list(samples(task))))
    raw = bytearray(layout_bytes(task, cls))
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(raw) - 1))
        raw[at] = data.draw(st.integers(0, 255))
    cut = data.draw(st.sampled_from([None, -1, 1]))
    bad = bytes(raw[:-1] if cut == -1 else raw + b"\x00" if cut == 1 else raw)
    assert_equivalent(bad, cls, task)


FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1.0, 1.5, -1e-300, 1e308, np.nan, np.inf, -np.inf]),
)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_values_of_the_right_form_are_judged_the_same(data):
    """Arrays in exactly the wire form the fast path reads, holding any values at all."""
    task, cls, obj = draw_message(data)
    body = obj["body"]
    wires = (
        list(body["arrays"].values())
        if "arrays" in body
        else [v for v in body.values() if isinstance(v, dict)]
    )
    if "value" in body:
        body["value"] = data.draw(FLOATS)
    for wire in wires:
        if wire["dtype"] == "<f8":
            n = len(wire["data"]) // 8
            values = data.draw(st.lists(FLOATS, min_size=n, max_size=n))
            wire["data"] = np.array(values, dtype="<f8").tobytes()
    assert_equivalent(msgpack.packb(obj, use_bin_type=True), cls, task)


def odd_array(data: st.DataObject, like: np.ndarray) -> np.ndarray:
    """Valid values (in [0, 1]) with up to three of them replaced by any float at all."""
    values = data.draw(st.lists(st.floats(0.0, 1.0), min_size=like.size, max_size=like.size))
    for _ in range(data.draw(st.integers(0, 3)) if values else 0):
        values[data.draw(st.integers(0, len(values) - 1))] = data.draw(FLOATS)
    return np.array(values, dtype=np.float64).reshape(like.shape)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_any_values_in_the_layout_are_judged_the_same(data):
    """The publisher's own layout holding any values at all: NaN, inf, out of range."""
    task = data.draw(st.sampled_from(TASKS))
    cls, msg = data.draw(st.sampled_from(list(samples(task).items())))
    body = body_of(msg)
    if "value" in body:
        body["value"] = data.draw(FLOATS)
    arrays = body["arrays"] if "arrays" in body else body
    for name, arr in list(arrays.items()):
        if isinstance(arr, np.ndarray) and arr.dtype == np.float64:
            arrays[name] = odd_array(data, arr)
    layout = Layout(cls, IFACES[task], msg.run, msg.sender)
    assert_equivalent(layout.pack(msg.step, msg.stamp_ns, msg.seq, body), cls, task)
