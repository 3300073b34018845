"""The recorder process against hand-made traffic: gaps, re-sends, bad bytes, stop, SIGKILL."""

from __future__ import annotations

import json
import signal
import time

import pytest
import zenoh

from recorder.reader import LogReader, info, repair
from schemas.keys import RunKeys
from schemas.messages import Control, Reward

pytestmark = pytest.mark.slow


def _publisher(bus, key: str) -> zenoh.Publisher:
    return bus.session.declare_publisher(key, congestion_control=zenoh.CongestionControl.BLOCK)


def _reward(run: str, seq: int, step: int | None = None) -> bytes:
    from schemas.messages import encode

    return encode(
        Reward(run=run, step=seq if step is None else step, sender="reward", seq=seq, value=0.5)
    )


def _stop(bus, run: str) -> None:
    from schemas.messages import encode

    keys = RunKeys(run)
    pub = _publisher(bus, keys.control)
    pub.put(encode(Control(run=run, step=0, sender="supervisor", seq=0, kind="stop")))


def test_gap_repeat_and_undecodable_are_recorded_and_reported(bus, recorder, tmp_path):
    run, out = "gaptest", tmp_path / "gap.mcap"
    rec = recorder(run, out, "--no-checkpoint")
    keys = RunKeys(run)
    pub = _publisher(bus, keys.reward)
    for seq in (0, 1, 2, 2, 4, 5):  # 2 is re-sent, 3 is dropped on purpose
        pub.put(_reward(run, seq))
    pub.put(b"\xc1 not msgpack")
    _stop(bus, run)
    assert rec.wait() == 0
    err = rec.stderr()
    assert "gap: 1 messages of reward on becca/gaptest/reward/reward missing from seq 3" in err
    i = info(out)
    assert i["complete"]
    gaps = i["gaps"]["recorded"]
    assert gaps["complete"] == "false"
    assert gaps["missing_messages"] == "1" and gaps["repeats_dropped"] == "1"
    assert json.loads(gaps["gaps"])[0]["first_missing"] == 3
    assert i["gaps"]["in_file"]["missing_messages"] == 1  # the reader finds it again
    msgs = [m for m in LogReader(out).messages() if m.topic == keys.reward]
    assert [m.sequence for m in msgs if m.schema] == [0, 1, 2, 4, 5]
    bad = [m for m in msgs if not m.schema]
    assert [m.data for m in bad] == [b"\xc1 not msgpack"]
    assert i["undecodable"] == 1
    assert json.loads(i["metadata"]["becca.recorder"]["undecodable"]) == {keys.reward: 1}


def test_sigterm_finishes_the_file(bus, recorder, tmp_path):
    run, out = "termtest", tmp_path / "term.mcap"
    rec = recorder(run, out, "--no-checkpoint")
    pub = _publisher(bus, RunKeys(run).reward)
    for seq in range(50):
        pub.put(_reward(run, seq))
    time.sleep(0.3)
    rec.proc.send_signal(signal.SIGTERM)
    assert rec.wait() == 0
    reader = LogReader(out)
    n = sum(1 for m in reader.messages() if m.topic.endswith("/reward/reward"))
    assert reader.complete and n == 50


def test_sigkilled_recorder_leaves_every_flushed_chunk_readable(bus, recorder, tmp_path):
    run, out = "killtest", tmp_path / "kill.mcap"
    rec = recorder(run, out, "--chunk-size", "4096", "--flush-interval-s", "0.1")
    pub = _publisher(bus, RunKeys(run).reward)
    flushed = 2000
    for seq in range(flushed):
        pub.put(_reward(run, seq))
    time.sleep(0.8)  # well past the flush interval: all of these are in closed chunks
    for seq in range(flushed, flushed + 500):
        pub.put(_reward(run, seq))
    rec.kill()
    reader = LogReader(out)
    seqs = [m.sequence for m in reader.messages() if m.topic.endswith("/reward/reward")]
    assert not reader.complete and reader.problem  # no summary: it was killed
    assert seqs[:flushed] == list(range(flushed))
    assert len(seqs) >= flushed
    report = repair(out)
    assert report["messages"] >= flushed + 1  # rewards, plus liveliness and stats
    fixed = info(tmp_path / "kill.repaired.mcap")
    assert fixed["complete"] and not fixed["bad_chunks"]
    assert "becca.repair" in fixed["metadata"]
    assert fixed["gaps"]["in_file"]["gap_count"] == 0
