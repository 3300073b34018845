"""The send gate on real Zenoh sessions on loopback (`runtime.gate`): what a node sends while a
process of its run is off the bus waits for it and then reaches it, in order; a process that
leads the loop keeps within its readers' window; and a process that comes back first sends
the readers what its predecessor kept (`runtime.lastsent`)."""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

import numpy as np
import pytest
import zenoh

from runtime.batch import BATCH_MAX_BYTES, unpack
from runtime.gate import MAX_WINDOW, window_steps
from runtime.lastsent import LastSent
from runtime.node import Node, NodeConfig
from runtime.zenoh_config import ZenohSettings, build_config, free_port
from schemas.interface import Interface
from schemas.keys import RunKeys
from schemas.messages import Action, Control, Message, Stats, decode, encode
from schemas.specs import ArraySpec
from world_procs.registry import make

pytestmark = pytest.mark.timeout(60)

IFACE = make("grid1d").interface()
RUN = "gatetest"
KEYS = RunKeys(RUN)


def wait_until(cond, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not cond():
        time.sleep(0.02)
    return cond()


@contextmanager
def running(name: str, connect: int | None = None, **cfg) -> Iterator[tuple[Node, int]]:
    """A node listening on a free port (or connecting to `connect`), announced, its main loop in
    a thread; and that port."""
    port = free_port()
    zs = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    if connect is not None:
        zs = ZenohSettings(connect=(f"tcp/127.0.0.1:{connect}",), multicast=False)
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        with Node(name, NodeConfig(run=RUN, zenoh=zs, **cfg), IFACE) as node:
            node.announce()
            loop = threading.Thread(target=node.run_forever, daemon=True)
            loop.start()
            yield node, port
            node.stopping.set()
            loop.join(5)
    finally:
        for s, h in handlers.items():  # the node installs its own; give pytest its own back
            signal.signal(s, h)


@contextmanager
def peer(
    port: int, name: str, listen: bool = False, reader: bool = False
) -> Iterator[tuple[zenoh.Session, list[Message]]]:
    """A process `name` on `port` (connecting, or listening there): it subscribes, then declares
    its liveliness token. A loop's process takes the actions on their wire key; a `reader` takes
    what a recorder does: the batches, the predecessors' last messages and the other keys."""
    got: list[Message] = []
    where = f"tcp/127.0.0.1:{port}"
    zs = ZenohSettings(listen=(where,)) if listen else ZenohSettings(connect=(where,))
    conf = build_config(ZenohSettings(**{**zs.__dict__, "multicast": False}))

    def on_sample(s: zenoh.Sample) -> None:
        got.append(decode(s.payload.to_bytes(), None, IFACE))

    def on_batch(s: zenoh.Sample) -> None:
        items = unpack(s.payload.to_bytes(), KEYS.prefix)
        assert items is not None
        got.extend(decode(data, None, IFACE) for _, data in items)

    # On Zenoh's own thread, as the recorder's are: a callback left to its default (`indirect`)
    # gets a thread of its own per subscriber, and two keys' samples could then be appended out
    # of the order they came in.
    direct = zenoh.handlers.Callback
    with zenoh.open(conf) as session:
        if reader:
            for key in (KEYS.control, KEYS.all_last):
                session.declare_subscriber(key, direct(on_sample, indirect=False))
            session.declare_subscriber(KEYS.all_batch, direct(on_batch, indirect=False))
        else:
            session.declare_subscriber(KEYS.wire(KEYS.action), direct(on_sample, indirect=False))
        token = session.liveliness().declare_token(KEYS.alive(name))
        yield session, got
        token.undeclare()


def send_actions(node: Node, steps: range) -> None:
    out = node.publisher(KEYS.action)
    with node.lock:
        for k in steps:
            out.send(Action, k, values=np.zeros(8))


def test_what_is_sent_before_an_expected_process_is_on_the_bus_reaches_it_in_order():
    with running("probe", expect=("probe", "late")) as (node, port):
        send_actions(node, range(10))  # nobody has subscribed yet: held
        assert node.gate.held and not node.gate.open
        with peer(port, "late") as (_, got):
            assert wait_until(lambda: len(got) == 10), [m.step for m in got]
            assert [m.step for m in got] == list(range(10))
            assert wait_until(lambda: not node.gate.held)
            send_actions(node, range(10, 12))  # the gate is open: straight out
            assert wait_until(lambda: len(got) == 12)
            assert [m.step for m in got] == list(range(12))


def test_without_the_gate_a_late_subscriber_misses_what_was_sent_before_it_came():
    with running("probe") as (node, port):
        send_actions(node, range(10))
        assert not node.gate.held
        with peer(port, "late") as (_, got):
            time.sleep(1.0)
            assert got == []


def test_a_process_that_leaves_the_bus_closes_the_gate_until_it_is_back():
    with running("probe", expect=("late",)) as (node, port):
        with peer(port, "late") as (_, got):
            assert wait_until(lambda: node.gate.open)
            send_actions(node, range(3))
            assert wait_until(lambda: len(got) == 3)
        assert wait_until(lambda: not node.gate.open)  # its token went with it
        send_actions(node, range(3, 6))
        assert node.gate.held
        with peer(port, "late") as (_, got):  # it comes back: the held messages reach it
            assert wait_until(lambda: [m.step for m in got] == [3, 4, 5]), got


def report(session: zenoh.Session, reader: str, step: int) -> None:
    msg = Stats(run=RUN, step=step, sender=reader, values={})
    session.put(KEYS.progress(reader), encode(msg))


def test_the_lead_keeps_within_its_window_of_the_slowest_reader():
    with running("probe", expect=("reader",), readers=("reader",)) as (node, port):
        window = node.gate.window
        assert window == window_steps(IFACE)
        with peer(port, "reader") as (session, got):
            assert wait_until(lambda: node.gate.open)
            report(session, "reader", 0)
            assert wait_until(lambda: node.gate.behind == 0)
            send_actions(node, range(window + 5))
            assert wait_until(lambda: len(got) == window + 1)  # steps 0..window went out
            time.sleep(0.3)
            assert len(got) == window + 1 and node.gate.held
            report(session, "reader", 4)  # the reader took in up to step 4: the rest may go
            assert wait_until(lambda: len(got) == window + 5)
            assert [m.step for m in got] == list(range(window + 5))
        assert wait_until(lambda: not node.gate.progress)  # a reader that left holds nothing


def test_the_window_fits_half_a_send_queue_of_the_busiest_link():
    assert 1 < window_steps(IFACE) <= MAX_WINDOW
    camera = make("handeye").interface()
    assert window_steps(camera) < window_steps(IFACE)
    big = Interface(n_sensors=1, n_actions=1, obs_spec={"frame": ArraySpec("frame", (400, 400))})
    assert window_steps(big) == 1


def test_a_process_that_comes_back_first_hands_the_readers_what_its_predecessor_kept(tmp_path):
    state, port = tmp_path / "state", free_port()
    with peer(port, "late", listen=True, reader=True) as (_, got):
        with running("first", connect=port, expect=("late",), state_dir=state) as (node, _):
            node.publisher(KEYS.control).send(Control, 0, kind="reset", seed=1)
            assert wait_until(lambda: len(got) == 1)
        kept = decode(LastSent(state / "last").load()[KEYS.control], Control)
        assert (kept.sender, kept.step, kept.seq) == ("first", 0, 0)
        got.clear()
        with running("first", port, expect=("late",), state_dir=state, restarted=True) as (
            node,
            _,
        ):
            node.publisher(KEYS.control).send(Control, 1, kind="reset", seed=2)
            assert wait_until(lambda: len(got) == 2)
    # the predecessor's last message again (its own sequence number), then the new process's
    assert [(m.step, m.seq) for m in got] == [(0, 0), (1, 0)]


def test_lockstep_messages_a_process_never_got_to_the_readers_reach_them_through_its_successor(
    tmp_path,
):
    state, port = tmp_path / "state", free_port()
    with peer(port, "late", listen=True, reader=True) as (_, got):
        # a process that dies before its batch goes out: its gate waits for one never there
        never = ("late", "never")
        with running("first", connect=port, expect=never, state_dir=state) as (node, _):
            send_actions(node, range(3))
        assert list((state / "batch").glob("*.batch")), "the unsent batch is not journalled"
        time.sleep(0.3)
        assert got == []
        with running("first", port, expect=("late",), state_dir=state, restarted=True) as (
            node,
            _,
        ):
            send_actions(node, range(3, 5))
            assert wait_until(lambda: len(got) == 5), got
        assert not list((state / "batch").glob("*.batch")), "a batch that went out stays journalled"
    # the predecessor's actions first, with its sequence numbers, then the new process's
    assert [(m.step, m.seq) for m in got] == [(0, 0), (1, 1), (2, 2), (3, 0), (4, 1)]


def test_a_lockstep_message_too_large_for_a_batch_is_kept_for_a_successor(tmp_path):
    state = tmp_path / "state"
    big = np.zeros(BATCH_MAX_BYTES // 8 + 1)  # goes to the readers on its own, not in a batch
    with running("first", expect=("never",), state_dir=state) as (node, _):
        send_actions(node, range(2))  # small: journalled in the batch, not kept on its own
        assert LastSent(state / "last").load() == {}
        with node.lock:
            node.publisher(KEYS.action).send(Action, 2, values=big)
    kept = decode(LastSent(state / "last").load()[KEYS.action], Action)
    assert (kept.step, kept.values.size) == (2, big.size)


def test_a_readers_only_stream_reaches_the_readers_in_batches_and_never_on_its_own_key():
    key, port = KEYS.stream("agent", "internals"), free_port()
    with peer(port, "late", listen=True, reader=True) as (session, got):
        live: list[zenoh.Sample] = []
        session.declare_subscriber(key, zenoh.handlers.Callback(live.append, indirect=False))
        with running("agent", connect=port, expect=("late",)) as (node, _):
            out = node.publisher(key, readers_only=True)
            assert out.matched()  # a reader of the run's keys listens: the agent sends them
            with node.lock:
                for k in range(3):
                    out.send(Stats, k, values={"groups": k})
            assert wait_until(lambda: len(got) == 3)
    assert [(m.step, m.values) for m in got] == [(k, {"groups": k}) for k in range(3)]
    assert live == []


def test_the_last_key_of_a_stream_is_out_of_the_loops_sight_and_maps_back():
    last = KEYS.last(KEYS.action)
    assert last == f"becca/{RUN}/@last/agent/action" and KEYS.of_last(last) == KEYS.action


def test_a_torn_record_is_skipped_and_a_shorter_one_overwrites_a_longer_one(tmp_path):
    kept = LastSent(tmp_path)
    kept.keep("becca/r/agent/action", b"x" * 100)
    kept.keep("becca/r/agent/action", b"short")
    kept.keep("becca/r/world/obs", b"obs bytes")
    kept.close()
    assert LastSent(tmp_path).load() == {
        "becca/r/agent/action": b"short",
        "becca/r/world/obs": b"obs bytes",
    }
    path = tmp_path / "obs"
    blob = bytearray(path.read_bytes())
    blob[-1] ^= 0xFF  # a kill in the middle of the write
    path.write_bytes(bytes(blob))
    assert LastSent(tmp_path).load() == {"becca/r/agent/action": b"short"}
