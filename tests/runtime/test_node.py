"""The node runtime on a real Zenoh session on loopback: envelopes, validation and counting of
bad input by reason, handler failures, stats, and a clean close."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest
import zenoh

from runtime.node import Node, NodeConfig
from runtime.zenoh_config import ZenohSettings, build_config, free_port
from schemas.messages import Action, Stats, decode, encode
from world_procs.registry import make

pytestmark = pytest.mark.timeout(60)

IFACE = make("grid1d").interface()
RUN = "nodetest"


def wait_until(
    cond: Callable[[], bool], timeout_s: float = 10.0, tick: Callable[[], None] | None = None
) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if tick is not None:
            tick()
        if cond():
            return True
        time.sleep(0.02)
    return cond()


@pytest.fixture
def bus():
    """A node listening on a free loopback port, and a plain session connected to it."""
    port = free_port()
    cfg = NodeConfig(
        run=RUN, zenoh=ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    )
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    other_cfg = build_config(ZenohSettings(connect=(f"tcp/127.0.0.1:{port}",), multicast=False))
    try:
        with Node("probe", cfg, IFACE) as node, zenoh.open(other_cfg) as other:
            yield node, other
    finally:
        for s, h in handlers.items():  # the node installs its own; give pytest its own back
            signal.signal(s, h)


def action(step: int, run: str = RUN, value: float = 1.0) -> bytes:
    values = np.zeros(8)
    values[0] = value
    return encode(Action(run=run, step=step, sender="other", values=values))


def test_valid_messages_reach_the_handler_and_bad_ones_are_counted_by_reason(bus):
    node, other = bus
    got: list[Action] = []
    node.subscribe(node.keys.action, Action, got.append)
    pub = other.declare_publisher(node.keys.wire(node.keys.action))
    assert wait_until(lambda: bool(got), tick=lambda: pub.put(action(0))), "no route to the node"
    for data in (
        b"\xc1junk",
        action(1, value=2.0),
        action(1, run="another-run"),
        encode(Stats(run=RUN, step=1, sender="x", values={})),
    ):
        pub.put(data)
    pub.put(action(99))
    assert wait_until(lambda: any(m.step == 99 for m in got))
    assert [m.step for m in got if m.step != 0] == [99]  # step 0 may have arrived more than once
    assert all(m.run == RUN for m in got)
    np.testing.assert_array_equal(got[-1].values, np.eye(8)[0])
    assert dict(node.rejected) == {
        "not_msgpack": 1,
        "out_of_range": 1,
        "wrong_run": 1,
        "wrong_schema": 1,
    }
    assert node.failure is None and not node.stopping.is_set()


def test_a_raising_handler_fails_the_node(bus):
    node, other = bus

    def boom(msg: Action) -> None:
        raise RuntimeError("handler exploded")

    node.subscribe(node.keys.action, Action, boom)
    pub = other.declare_publisher(node.keys.wire(node.keys.action))
    assert wait_until(node.stopping.is_set, tick=lambda: pub.put(action(0)))
    assert "handler exploded" in node.failure and node.keys.action in node.failure
    assert node.stopping.is_set()
    assert node.run_forever() == 1


def test_streams_fill_in_the_envelope_and_count_seq(bus):
    node, other = bus
    received: list[Action] = []
    other.declare_subscriber(
        node.keys.wire(node.keys.action),
        lambda s: received.append(decode(s.payload.to_bytes(), Action, IFACE)),
    )
    out = node.publisher(node.keys.action)
    assert wait_until(lambda: bool(received), tick=lambda: out.send(Action, 5, values=np.zeros(8)))
    msg = received[0]
    assert (msg.run, msg.sender, msg.step) == (RUN, "probe", 5)
    seqs = [m.seq for m in received]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert out.seq > seqs[-1]


def test_stats_and_a_final_stats_on_close(bus):
    node, other = bus
    stats: list[Stats] = []
    lock = threading.Lock()

    def on_stats(sample: zenoh.Sample) -> None:
        with lock:
            stats.append(decode(sample.payload.to_bytes(), Stats))

    other.declare_subscriber(node.keys.stats("probe"), on_stats)
    node.rejected["not_msgpack"] += 2
    node.last_step = 41
    node.extra_stats = lambda: {"mine": 1.5}
    assert wait_until(lambda: bool(stats), tick=node.publish_stats)
    values = stats[0].values
    assert values["last_step"] == 41 and values["rejected"] == {"not_msgpack": 2}
    assert values["mine"] == 1.5 and values["final"] is False and isinstance(values["pid"], int)
    assert stats[0].sender == "probe" and stats[0].run == RUN
    token_seen = threading.Event()
    other.liveliness().declare_subscriber(
        node.keys.alive("probe"), lambda s: token_seen.set(), history=True
    )
    node.announce()
    assert token_seen.wait(10), "liveliness token never seen"
    node.close()
    assert wait_until(lambda: any(s.values.get("final") for s in stats)), "no final stats at close"
    node.close()  # idempotent


def test_work_after_a_handler_runs_on_the_main_thread_and_always_before_the_next_handler(bus):
    node, other = bus
    events: list[tuple[str, int, str]] = []

    def handle(msg: Action) -> None:
        events.append(("handled", msg.step, threading.current_thread().name))
        node.after(lambda: events.append(("after", msg.step, threading.current_thread().name)))

    node.subscribe(node.keys.action, Action, handle)
    pub = other.declare_publisher(node.keys.wire(node.keys.action))
    assert wait_until(lambda: bool(events), tick=lambda: pub.put(action(0)))
    # no main thread yet: the next handler runs what the last one handed over, first
    pub.put(action(1))
    assert wait_until(lambda: ("handled", 1) in {e[:2] for e in events})
    handled_1 = [e[:2] for e in events].index(("handled", 1))
    assert events[handled_1 - 1][:2] == ("after", 0) and events[handled_1 - 1][2] != "loop"
    main = threading.Thread(target=node.run_forever, name="loop")
    main.start()
    try:  # the main thread runs it as soon as it is handed over
        assert wait_until(lambda: ("after", 1, "loop") in events)
        for k in range(2, 40):
            pub.put(action(k))
        assert wait_until(lambda: ("after", 39) in {e[:2] for e in events})
    finally:
        node.stopping.set()
        main.join()
    steps = [(kind, k) for kind, k, _ in events if k > 0]
    assert steps == [(kind, k) for k in range(1, 40) for kind in ("handled", "after")]
