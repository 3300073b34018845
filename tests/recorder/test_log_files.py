"""LogWriter and LogReader in one process: round trip, splits, truncated and corrupt files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from recorder.envelope import peek
from recorder.reader import LogError, LogReader, info, repair
from recorder.writer import LogWriter, split_path
from schemas.messages import Reward, Sensors, encode

ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]


STAMP = 1_700_000_000_000_000_000
"""Fixed send times: the same bytes, so the same compressed chunks, in every run (a cut at a
fraction of the file then always lands in the same place)."""


def _write(path: Path, n: int, **kw) -> list[bytes]:
    w = LogWriter(path, {"run": "unit"}, **kw)
    sent = []
    for k in range(n):
        for key, msg in (
            (
                "becca/unit/reward/reward",
                Reward(run="unit", step=k, sender="reward", seq=k, value=0.1, stamp_ns=STAMP + k),
            ),
            (
                "becca/unit/preprocess/sensors",
                Sensors(
                    run="unit",
                    step=k,
                    sender="preprocess",
                    seq=k,
                    values=np.full(16, k / n),
                    stamp_ns=STAMP + k,
                ),
            ),
        ):
            data = encode(msg)
            w.write(key, data, 1_000_000_000 + 1000 * len(sent), peek(data))
            sent.append(data)
        w.tick()
    w.close()
    return sent


def test_round_trip_keeps_bytes_times_and_sequences(tmp_path):
    path = tmp_path / "a.mcap"
    sent = _write(path, 200, chunk_size=2048)
    reader = LogReader(path)
    got = list(reader.messages())
    assert reader.complete and reader.problem is None and reader.good_chunks > 5
    assert [m.data for m in got] == sent
    assert [m.log_time for m in got] == [1_000_000_000 + 1000 * i for i in range(len(sent))]
    assert [m.sequence for m in got if m.topic.endswith("reward")] == list(range(200))
    assert {m.schema for m in got} == {"becca.reward", "becca.sensors"}
    assert reader.metadata_named("becca.recording")["run"] == "unit"


def test_split_by_size_gives_complete_files_that_together_hold_everything(tmp_path):
    path = tmp_path / "s.mcap"
    sent = _write(path, 400, chunk_size=2048, split_size=8000, flush_interval_s=1e-9)
    files = sorted(tmp_path.glob("s*.mcap"))
    assert len(files) > 2 and files[0] == path and split_path(path, 1) in files
    got = []
    for f in [path] + [split_path(path, i) for i in range(1, len(files))]:
        reader = LogReader(f)
        got += [m.data for m in reader.messages()]
        assert reader.complete
        assert reader.schemas  # every split is readable on its own
    assert got == sent


@pytest.mark.parametrize("keep", [0.93, 0.6, 0.25])
def test_truncated_file_recovers_its_complete_chunks(tmp_path, keep):
    path = tmp_path / "t.mcap"
    sent = _write(path, 300, chunk_size=2048)
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * keep)])
    reader = LogReader(cut)
    got = [m.data for m in reader.messages()]
    assert not reader.complete and "truncated" in reader.problem
    assert got == sent[: len(got)] and len(got) > 0
    report = repair(cut)
    assert report["messages"] == len(got) and report["bytes_lost"] > 0
    assert LogReader(Path(report["out"])).messages().__next__().data == sent[0]
    assert info(Path(report["out"]))["complete"]


def test_damaged_chunk_is_skipped_and_reported_the_rest_is_read(tmp_path):
    path = tmp_path / "c.mcap"
    sent = _write(path, 300, chunk_size=2048)
    raw = bytearray(path.read_bytes())
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    victim = chunks[len(chunks) // 2]
    mid = victim.chunk_start_offset + victim.chunk_length // 2
    raw[mid : mid + 64] = bytes(64)  # zero a stretch in the middle of one chunk's data
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    reader = LogReader(bad)
    got = [m.data for m in reader.messages()]
    assert len(reader.bad_chunks) == 1 and reader.problem is None  # said, never skipped silently
    assert reader.good_chunks == len(chunks) - 1
    assert 0 < len(got) < len(sent)
    assert set(got) <= set(sent)
    report = repair(bad)
    assert info(Path(report["out"]))["complete"]


def test_not_an_mcap_file_is_a_clear_error(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"hello, this is not a log")
    with pytest.raises(LogError, match="is not an MCAP file"):
        LogReader(junk)
    out = subprocess.run(
        [*BECCA, "log", "info", str(junk)], cwd=ROOT, capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 2
    assert "becca: error:" in out.stderr and "is not an MCAP file" in out.stderr
    missing = subprocess.run(
        [*BECCA, "log", "repair", str(tmp_path / "nope.mcap")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert missing.returncode == 2 and "does not exist" in missing.stderr


def test_log_info_warns_about_a_truncated_file(tmp_path):
    path = tmp_path / "w.mcap"
    _write(path, 100, chunk_size=2048)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    out = subprocess.run(
        [*BECCA, "log", "info", str(path)], cwd=ROOT, capture_output=True, text=True, timeout=30
    )
    assert out.returncode == 0
    assert "INCOMPLETE" in out.stdout and "becca log repair" in out.stderr
