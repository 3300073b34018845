"""A stranger on the bus publishes garbage on every key of a running run: every process rejects
and counts it, and the run completes, step for step the same as without it."""

from __future__ import annotations

import hashlib
import threading
import time

import msgpack
import numpy as np
import pytest
import zenoh

from agent_proc.random_agent import RandomAgent
from runtime.zenoh_config import ZenohSettings, build_config, free_port
from schemas.keys import RunKeys
from schemas.messages import (
    Action,
    Command,
    Control,
    Message,
    Observation,
    Reward,
    Sensors,
    Stats,
    encode,
)
from world_procs.inprocess import run_inprocess
from world_procs.registry import make

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 3000
SEED = 2


def _retagged(msg: Message, **envelope) -> bytes:
    obj = msgpack.unpackb(encode(msg))
    obj.update(envelope)
    return msgpack.packb(obj, use_bin_type=True)


def garbage(keys: RunKeys) -> dict[str, list[bytes]]:
    """For each key of the run, payloads that its subscribers must reject (each for a reason)."""
    own = dict(run=keys.run, step=0, sender="intruder")
    other = dict(own, run="someone-else")
    common = [
        b"\xc1 not msgpack at all",  # not_msgpack
        msgpack.packb([1, 2, 3]),  # not_a_message
        encode(Stats(**own, values={"x": 1})),  # wrong_schema (except on stats)
        msgpack.packb({"schema": "becca.nope", "version": 1}),  # unknown_schema
    ]
    bad = {
        keys.obs: [
            encode(
                Observation(**own, arrays={"position": np.array([1]), "effort": np.array([np.nan])})
            ),
            encode(
                Observation(**own, arrays={"position": np.array([1, 2]), "effort": np.array([0.0])})
            ),
            _retagged(
                Observation(**own, arrays={"position": np.array([1]), "effort": np.array([0.0])}),
                version=9,
            ),
            encode(
                Observation(**other, arrays={"position": np.array([3]), "effort": np.array([0.0])})
            ),
        ],
        keys.sensors: [
            encode(Sensors(**own, values=np.full(9, 2.0))),
            encode(Sensors(**own, values=np.zeros(4))),
            encode(Sensors(**other, values=np.eye(9)[3])),
        ],
        keys.reward: [
            encode(Reward(**own, value=5.0)),
            encode(Reward(**own, value=float("nan"))),
            encode(Reward(**other, value=1.0)),
        ],
        keys.action: [
            encode(Action(**own, values=np.full(8, -1.0))),
            encode(Action(**own, values=np.full(8, np.inf))),
            encode(Action(**other, values=np.eye(8)[0])),
        ],
        keys.command: [
            encode(Command(**own, arrays={"step": np.array([1]), "effort": np.array([np.inf])})),
            encode(Command(**own, arrays={"step": np.array([1])})),
            encode(Command(**other, arrays={"step": np.array([1]), "effort": np.array([1.0])})),
        ],
        keys.control: [
            _retagged(Control(**own, kind="stop"), body={"kind": "explode"}),
            _retagged(Control(**own, kind="start", seed=1, steps=5), version=2),
            encode(Control(**other, kind="stop", reason="not your run")),
        ],
        keys.stats("intruder"): [
            b"\xc1 not msgpack",
            encode(Stats(**other, values={"final": True})),
        ],
    }
    # on the keys the loop's processes take them on (a lockstep stream's wire key)
    return {
        keys.wire(k): (common if k != keys.stats("intruder") else []) + v for k, v in bad.items()
    }


def test_garbage_on_every_key_is_rejected_and_the_run_completes(becca, tmp_path):
    port = free_port()
    run_id = f"garbage{port}"
    keys = RunKeys(run_id)
    # Every process of the run (supervisor included) connects to this test's session, which is
    # how a stranger's session joins the run's mesh.
    zcfg = tmp_path / "zenoh.json5"
    zcfg.write_text(
        "{ mode: 'peer', listen: { endpoints: ['tcp/127.0.0.1:0'] },"
        f" connect: {{ endpoints: ['tcp/127.0.0.1:{port}'] }}, scouting: {{ multicast: {{ enabled: false }} }} }}"
    )
    payloads = garbage(keys)
    alive: set[str] = set()
    lock = threading.Lock()

    def on_alive(sample: zenoh.Sample) -> None:
        with lock:
            if sample.kind == zenoh.SampleKind.PUT:
                alive.add(keys.process_of_alive(str(sample.key_expr)))

    own = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    with zenoh.open(build_config(own)) as session:
        session.liveliness().declare_subscriber(keys.all_alive, on_alive, history=True)
        pubs = {k: session.declare_publisher(k) for k in payloads}
        run = becca(
            [
                "run",
                "--agent",
                "random",
                "--steps",
                str(STEPS),
                "--seed",
                str(SEED),
                "--run",
                run_id,
                "--zenoh-config",
                str(zcfg),
                "--json",
                "--no-progress",
            ]
        )
        deadline = time.monotonic() + 60
        while True:
            with lock:
                if {"world", "preprocess", "reward", "agent"} <= alive:
                    break
            assert run.proc.poll() is None and time.monotonic() < deadline, (
                f"run never came up:\n{run.stderr}"
            )
            time.sleep(0.01)
        rounds = 0
        while run.proc.poll() is None:
            for key, datas in payloads.items():
                for data in datas:
                    pubs[key].put(data)
            rounds += 1
            time.sleep(0.01)
        code = run.wait(30)
    assert code == 0, run.stderr
    s = run.summary()
    assert s["rewards_received"] == STEPS and s["steps"] == STEPS, s
    rewards = run_inprocess(make("grid1d"), RandomAgent(9, 8, seed=SEED), STEPS, seed=SEED)
    assert s["reward_digest"] == hashlib.sha256(rewards.astype("<f8").tobytes()).hexdigest(), (
        "garbage changed the run"
    )

    rejected = s["rejected"]
    assert set(rejected) == {"world", "preprocess", "reward", "agent"}, s
    for name, counts in rejected.items():
        assert sum(counts.values()) > 0, f"{name} rejected nothing after {rounds} rounds: {s}"
        for reason in (
            "not_msgpack",
            "not_a_message",
            "wrong_schema",
            "unknown_schema",
            "wrong_version",
            "wrong_run",
            "bad_field",
        ):
            assert counts.get(reason, 0) > 0, f"{name} counted no {reason}: {counts}"
    # each process also rejected the bad values on the keys it reads
    assert (
        rejected["agent"].get("out_of_range", 0) > 0 and rejected["agent"].get("nonfinite", 0) > 0
    )  # sensors, reward
    assert rejected["agent"].get("wrong_length", 0) > 0  # 4 sensors
    assert (
        rejected["preprocess"].get("out_of_range", 0) > 0
        and rejected["preprocess"].get("nonfinite", 0) > 0
    )  # action, obs
    assert (
        rejected["preprocess"].get("wrong_length", 0) > 0
        and rejected["reward"].get("wrong_length", 0) > 0
    )  # obs shape
    assert rejected["world"].get("nonfinite", 0) > 0  # command
    assert s["supervisor"]["rejected"].get("not_msgpack", 0) > 0  # stats, control
    assert "rejected message #1 on becca/" in run.stderr  # and it was logged
