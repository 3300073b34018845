"""The recorder's per-sender sequence check: re-sends, gaps, and a sender that was restarted."""

from __future__ import annotations

from recorder.node import restart_path
from recorder.writer import SequenceTracker

KEY = "becca/r/agent/action"


def test_a_restarted_sender_numbering_from_zero_is_new_not_a_resend():
    t = SequenceTracker()
    assert [t.check(KEY, "agent", s, 0) for s in (0, 1, 2, 2)] == ["new", "new", "new", "repeat"]
    assert t.check(KEY, "agent", 0, 0) == "repeat"  # without being told, 0 looks like a re-send
    t.forget("agent")  # its liveliness token came back: a new process
    assert [t.check(KEY, "agent", s, 0) for s in (0, 1, 3)] == ["new", "new", "gap"]
    assert t.missing == 1 and t.repeats == 2


def test_a_restarted_sender_is_known_by_its_later_stamp_before_its_token_comes_back():
    t = SequenceTracker()
    assert [t.check(KEY, "agent", s, 0, 100 + s) for s in (0, 1, 2)] == ["new"] * 3
    assert t.check(KEY, "agent", 1, 0, 101) == "repeat"  # a re-send: the same bytes, its stamp
    assert t.check(KEY, "agent", 0, 0, 500) == "new"  # numbering again from 0, sent later
    assert [t.check(KEY, "agent", s, 0, 500 + s) for s in (1, 2)] == ["new", "new"]
    assert t.check(KEY, "agent", 2, 0, 600) == "repeat"  # the same seq again is never new
    assert t.repeats == 2 and not t.gaps


def test_forget_leaves_other_senders_alone():
    t = SequenceTracker()
    t.check(KEY, "agent", 5, 0)
    t.check("becca/r/world/obs", "world", 5, 0)
    t.forget("agent")
    assert t.check("becca/r/world/obs", "world", 5, 0) == "repeat"
    assert t.check(KEY, "agent", 5, 0) == "new"


def test_a_restarted_senders_resend_of_its_predecessors_last_message_is_new_only_if_missed():
    t = SequenceTracker()
    assert [t.check(KEY, "agent", s, 0, 100 + s) for s in (0, 1, 2)] == ["new"] * 3
    t.forget("agent")  # its token came back: a new process
    assert t.check(KEY, "agent", 2, 0, 102) == "repeat"  # the predecessor's last, recorded
    assert t.check(KEY, "agent", 0, 0, 900) == "new"  # the new process's first
    t.forget("agent")
    assert t.check(KEY, "agent", 1, 0, 901) == "new"  # a last message the recorder missed
    assert t.check(KEY, "agent", 0, 0, 950) == "new"
    assert t.repeats == 1 and not t.gaps


def test_a_restarted_recorder_writes_beside_its_first_file(tmp_path):
    out = tmp_path / "run.mcap"
    assert restart_path(out) == out
    out.write_bytes(b"")
    assert restart_path(out) == tmp_path / "run_r1.mcap"
    (tmp_path / "run_r1.mcap").write_bytes(b"")
    assert restart_path(out) == tmp_path / "run_r2.mcap"
