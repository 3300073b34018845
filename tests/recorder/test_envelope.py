"""The recorder's envelope readers: `peek` decodes a whole message, `HeadReader` reads a batched
message's envelope from the fixed-width head its key's first message had."""

from __future__ import annotations

import numpy as np

from recorder.envelope import HeadReader, peek
from schemas.layout import Layout
from schemas.messages import Reward, Sensors, encode
from world_procs.registry import make

IFACE = make("grid1d").interface()
KEY = "becca/demo/preprocess/sensors"


def sensors(step: int, stamp: int, seq: int, sender: str = "preprocess") -> bytes:
    body = {"values": np.full(IFACE.n_sensors, step / 10)}
    data = Layout(Sensors, IFACE, "demo", sender).pack(step, stamp, seq, body)
    assert data is not None
    return data


def test_a_head_gives_the_envelope_peek_gives_without_decoding_the_body():
    heads = HeadReader()
    for step in range(5):
        data = sensors(step, 10**18 + step, 2 * step)
        env = heads.read(KEY, data)
        assert env._replace(body=None) == peek(data)._replace(body=None)
        assert (env.body is None) == (step > 0)  # the first is peeked; the rest read by head
        assert (env.step, env.stamp_ns, env.seq, env.sender) == (
            step,
            10**18 + step,
            2 * step,
            "preprocess",
        )


def test_a_message_that_does_not_fit_its_keys_head_is_peeked_in_full():
    heads = HeadReader()
    heads.read(KEY, sensors(0, 1, 0))
    other = sensors(1, 2, 1, sender="preprocess2")  # another sender on the same key
    assert heads.read(KEY, other) == peek(other)
    # the general encoder's small integers are not fixed-width: peeked, and no head is learned
    small = encode(Reward(run="demo", step=3, sender="reward", stamp_ns=4, seq=5, value=0.5))
    for _ in range(2):
        assert heads.read("becca/demo/reward/reward", small) == peek(small)
    assert heads.read(KEY, b"\x88garbage") is None
    assert heads.read(KEY, sensors(2, 3, 2)[:40]) is None  # cut inside its head
