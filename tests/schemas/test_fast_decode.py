"""The per-stream fast decoders accept, return and reject exactly what `decode` does."""

from __future__ import annotations

import copy
from typing import Any

import msgpack
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from test_messages import assert_same  # the rootdir-less test layout puts this folder on sys.path

from schemas.errors import MessageRejected
from schemas.fast_decode import build_decoder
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


def outcome(fn: Any, data: bytes) -> Message | tuple[str, str]:
    try:
        return fn(data)
    except MessageRejected as e:
        return e.reason, str(e)


def assert_equivalent(data: bytes, cls: type[Message], iface: Any) -> None:
    fast, slow = (
        outcome(build_decoder(cls, iface), data),
        outcome(lambda d: decode(d, cls, iface), data),
    )
    if isinstance(slow, tuple):
        assert fast == slow
    else:
        assert isinstance(fast, Message), fast
        assert_same(fast, slow)


@pytest.mark.parametrize("task", TASKS)
@pytest.mark.parametrize("with_iface", [True, False])
def test_valid_messages_decode_the_same(task, with_iface):
    for cls, msg in samples(task).items():
        iface = IFACES[task] if with_iface else None
        data = encode(msg)
        assert_equivalent(data, cls, iface)
        assert_same(
            build_decoder(cls, iface)(data),
            msg if with_iface or cls not in (Observation, Command) else decode(data, cls),
        )


def test_the_fast_path_is_taken_for_valid_messages(monkeypatch):
    """A valid per-step message never reaches the general decoder (else there is no fast path)."""
    import schemas.fast_decode as fd

    decoders = {cls: build_decoder(cls, IFACES["arm1d"]) for cls in samples("arm1d")}
    monkeypatch.setattr(fd, "decode", lambda *a: pytest.fail("fell back to decode"))
    for cls, msg in samples("arm1d").items():
        decoders[cls](encode(msg))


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
    assert_equivalent(bad, cls, IFACES[task])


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
    assert_equivalent(msgpack.packb(obj, use_bin_type=True), cls, IFACES[task])
