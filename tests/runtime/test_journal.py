"""The restart journal: records come back in order, and a record torn by a SIGKILL is dropped."""

from __future__ import annotations

import msgpack
import pytest

from runtime.journal import Journal, read_journal


def test_records_come_back_in_order_across_reopenings(tmp_path):
    path = tmp_path / "state" / "world.journal"
    with Journal(path) as j:
        j.append({"start": 3, "steps": 10, "step": 0})
        j.append({"command": b"\x00\x01"})
    with Journal(path) as j:  # a restarted process appends to its previous self's file
        j.append({"command": b"\x02"})
    assert read_journal(path) == [
        {"start": 3, "steps": 10, "step": 0},
        {"command": b"\x00\x01"},
        {"command": b"\x02"},
    ]


def test_a_missing_journal_has_no_records(tmp_path):
    assert read_journal(tmp_path / "none.journal") == []


@pytest.mark.parametrize("cut", [1, 3, 4, 7])
def test_a_torn_last_record_is_dropped(tmp_path, cut):
    path = tmp_path / "reward.journal"
    with Journal(path) as j:
        j.append({"step": 0, "value": 0.5})
        j.append({"step": 1, "value": -1.0})
    data = path.read_bytes()
    last = len(msgpack.packb({"step": 1, "value": -1.0})) + 4
    path.write_bytes(data[: len(data) - last + cut])  # killed inside the second write
    assert read_journal(path) == [{"step": 0, "value": 0.5}]


def test_records_are_plain_msgpack(tmp_path):
    path = tmp_path / "x.journal"
    path.write_bytes(b"\x04\x00\x00\x00" + b"\xc7\x01\x01A")  # msgpack ext type 1

    with pytest.raises(ValueError, match="extension type 1"):
        read_journal(path)


def test_reading_from_a_records_end_gives_only_the_records_after_it(tmp_path):
    path = tmp_path / "world.journal"
    with Journal(path) as j:
        j.append({"start": 1, "steps": 0, "step": 0})
        at = j.size  # where a snapshot taken now says the journal stood
        assert j.tail == path.read_bytes()
        j.append({"command": b"\x07"})
    assert read_journal(path, at) == [{"command": b"\x07"}]
    assert read_journal(path, path.stat().st_size) == []
