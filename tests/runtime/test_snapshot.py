"""Snapshots beside a journal: the newest good one comes back; a torn, corrupt or foreign one
is passed over with a logged line for the one before it; only `KEEP` are kept."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from runtime.journal import Journal
from runtime.snapshot import KEEP, Snapshots

LOG = logging.getLogger("test.snapshot")


def journal_with_snapshots(tmp_path, every: int = 10, steps: int = 35):
    """A journal of `steps` records and a snapshot after every `every`-th one."""
    path = tmp_path / "journal"
    snaps = Snapshots.beside(path, LOG)
    with Journal(path) as j:
        for k in range(1, steps + 1):
            j.append({"command": bytes([k])})
            if k % every == 0:
                snaps.save(k, j, {"k": k, "cells": np.arange(k), "big": 2**100 + k})
    return path, snaps


def test_the_newest_snapshot_comes_back_with_where_the_journal_stood(tmp_path):
    path, snaps = journal_with_snapshots(tmp_path)
    step, size, state = next(snaps.newest(path))
    assert step == 30 and state["k"] == 30 and state["big"] == 2**100 + 30
    np.testing.assert_array_equal(state["cells"], np.arange(30))
    assert size == 30 * 16  # each record: a 4-byte length and {"command": b"x"} in 12 bytes
    assert len(list(snaps.folder.iterdir())) == KEEP


@pytest.mark.parametrize("damage", ["torn", "flipped", "empty"])
def test_a_damaged_snapshot_is_ignored_for_the_one_before(tmp_path, caplog, damage):
    path, snaps = journal_with_snapshots(tmp_path)
    newest = snaps.folder / "000000000030.snapshot"
    data = newest.read_bytes()
    broken = {"torn": data[: len(data) // 2], "flipped": data[:-3] + b"xyz", "empty": b""}
    newest.write_bytes(broken[damage])
    with caplog.at_level(logging.WARNING, "test.snapshot"):
        found = [step for step, _, _ in snaps.newest(path)]
    assert found == [20]
    assert "ignored snapshot 000000000030.snapshot" in caplog.text


def test_a_snapshot_of_another_journal_is_ignored(tmp_path, caplog):
    path, snaps = journal_with_snapshots(tmp_path)
    path.write_bytes(path.read_bytes()[:100])  # a journal shorter than either snapshot saw
    with caplog.at_level(logging.WARNING, "test.snapshot"):
        assert list(snaps.newest(path)) == []
    assert caplog.text.count("not taken after") == KEEP
    path.unlink()
    with Journal(path) as j:  # as long as the first, other records
        for k in range(35):
            j.append({"command": bytes([100 + k])})
    assert [s for s, _, _ in snaps.newest(path)] == []


def test_no_folder_means_no_snapshots(tmp_path):
    assert list(Snapshots.beside(tmp_path / "journal", LOG).newest(tmp_path / "journal")) == []
