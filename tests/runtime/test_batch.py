"""The readers' batches of lockstep messages (`runtime.batch`), on a real Zenoh session: what a
process adds reaches the readers in order, in batches of at most `BATCH_MAX_MESSAGES`, a large
message on its own key, a batch not yet out stays journalled, and garbage is no batch."""

from __future__ import annotations

import logging
import time

import msgpack
import pytest
import zenoh

from runtime.batch import (
    BATCH_EVERY_S,
    BATCH_MAX_BYTES,
    BATCH_MAX_MESSAGES,
    JOURNAL_KEEP_S,
    ReaderBatch,
    unpack,
)
from runtime.gate import SendGate
from runtime.zenoh_config import ZenohSettings, build_config
from schemas.keys import RunKeys

pytestmark = pytest.mark.timeout(60)

KEYS = RunKeys("batchtest")


def wait_until(cond, timeout_s: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and not cond():
        time.sleep(0.01)
    return cond()


@pytest.fixture
def bus():
    """A session, an open send gate of process `probe`, and what a reader gets: every batch's
    (key, message) pairs, and every message on the streams' own keys, in arrival order."""
    with zenoh.open(build_config(ZenohSettings(multicast=False))) as session:
        got: list[tuple[str, bytes]] = []

        def on_batch(s: zenoh.Sample) -> None:
            items = unpack(s.payload.to_bytes(), KEYS.prefix)
            assert items is not None
            got.extend(items)

        def on_own(s: zenoh.Sample) -> None:
            got.append((str(s.key_expr), s.payload.to_bytes()))

        direct = zenoh.handlers.Callback
        session.declare_subscriber(KEYS.all_batch, direct(on_batch, indirect=False))
        session.declare_subscriber(f"{KEYS.prefix}/**", direct(on_own, indirect=False))
        gate = SendGate(session, KEYS, "probe", (), logging.getLogger("probe"))
        gate.ready()
        assert gate.open
        yield session, gate, got
        gate.close()


def test_what_is_added_reaches_the_readers_in_order_and_full_batches_go_at_once(bus):
    session, gate, got = bus
    batch = ReaderBatch(session, KEYS.batch("probe"), gate, None)
    sent = [(KEYS.obs if k % 2 else KEYS.command, f"message {k}".encode()) for k in range(300)]
    for key, data in sent:
        batch.add(key, data)
    assert wait_until(lambda: len(got) == BATCH_MAX_MESSAGES)  # the full one, at once
    time.sleep(0.1)
    assert got == sent[:BATCH_MAX_MESSAGES]  # the rest waits for its time
    assert batch.due()  # older than BATCH_EVERY_S: the main thread's turn
    batch.flush()
    assert gate.held  # queued behind what the gate holds, for the main thread to put
    gate.flush()
    assert wait_until(lambda: len(got) == len(sent))
    assert got == sent and not batch.due()


def test_a_message_that_finds_its_batch_old_takes_it_out_with_it(bus):
    session, gate, got = bus
    batch = ReaderBatch(session, KEYS.batch("probe"), gate, None)
    batch.add(KEYS.obs, b"first")
    time.sleep(BATCH_EVERY_S * 1.5)
    batch.add(KEYS.obs, b"second")  # no main thread needed
    assert wait_until(lambda: len(got) == 2)
    assert got == [(KEYS.obs, b"first"), (KEYS.obs, b"second")]


def test_a_large_message_goes_alone_on_its_own_key_after_the_batch_before_it(bus):
    session, gate, got = bus
    batch = ReaderBatch(session, KEYS.batch("probe"), gate, None)
    frame = bytes(BATCH_MAX_BYTES + 1)
    batch.add(KEYS.obs, b"small")
    batch.add(KEYS.obs, frame)
    assert wait_until(lambda: len(got) == 2)
    assert got == [(KEYS.obs, b"small"), (KEYS.obs, frame)]


def test_a_batch_not_yet_out_stays_journalled_for_the_process_that_comes_next(bus, tmp_path):
    session, gate, got = bus
    journal = tmp_path / "batch"
    shut = SendGate(session, KEYS, "dead", ("nobody",), logging.getLogger("dead"))
    shut.ready()
    dead = ReaderBatch(session, KEYS.batch("dead"), shut, journal)
    for k in range(5):
        dead.add(KEYS.action, b"action %d" % k)
    dead.flush()  # held: the gate waits for a process never there, as if it died now
    dead.close()
    shut.close()
    assert len(list(journal.glob("*.batch"))) == 1
    assert got == []
    successor = ReaderBatch(session, KEYS.batch("probe"), gate, journal)
    assert successor.hand_over() == 5
    gate.flush()
    assert wait_until(lambda: len(got) == 5)
    assert got == [(KEYS.action, b"action %d" % k) for k in range(5)]
    # the old file is gone; the successor's own stays a while, in case it is killed just now
    assert [p.name for p in journal.glob("*.batch")] == ["2.batch"]
    time.sleep(JOURNAL_KEEP_S)
    successor.add(KEYS.action, b"action 5")
    successor.flush()
    gate.flush()
    assert wait_until(lambda: len(got) == 6)
    assert [p.name for p in journal.glob("*.batch")] == ["3.batch"]  # the old one's time is up
    successor.close()
    successor.forget_sent()  # what a node does once its session has closed
    assert list(journal.glob("*.batch")) == []


@pytest.mark.parametrize(
    "blob",
    [
        b"\xc1 not msgpack",
        msgpack.packb({"key": b"data"}),
        msgpack.packb([KEYS.obs]),
        msgpack.packb([KEYS.obs, "not bytes"]),
        msgpack.packb(["becca/another-run/world/obs", b"data"], use_bin_type=True),
    ],
)
def test_what_is_not_a_batch_of_the_run_is_no_batch(blob):
    assert unpack(blob, KEYS.prefix) is None


def test_a_batch_unpacks_to_its_pairs():
    blob = msgpack.packb([KEYS.obs, b"a", KEYS.action, b"b"], use_bin_type=True)
    assert unpack(blob, KEYS.prefix) == [(KEYS.obs, b"a"), (KEYS.action, b"b")]


def test_with_no_reader_on_the_bus_nothing_is_batched_unless_the_gate_waits_for_one(tmp_path):
    with zenoh.open(build_config(ZenohSettings(multicast=False))) as session:
        log = logging.getLogger("probe")
        open_gate = SendGate(session, KEYS, "probe", (), log)
        open_gate.ready()
        alone = ReaderBatch(session, KEYS.batch("probe"), open_gate, tmp_path / "alone")
        alone.add(KEYS.obs, b"to no one")
        assert not alone.due() and list((tmp_path / "alone").glob("*.batch")) == []
        # a reader the run expects is off the bus (restarting): its messages wait for it
        waiting = SendGate(session, KEYS, "other", ("recorder",), log)
        waiting.ready()
        held = ReaderBatch(session, KEYS.batch("other"), waiting, tmp_path / "held")
        held.add(KEYS.obs, b"for the recorder")
        assert len(list((tmp_path / "held").glob("*.batch"))) == 1
        open_gate.close()
        waiting.close()
