"""Snapshots beside a journal, so a restarted process replays only the records after the last one.

A journalled process (the lockstep world) writes its whole state every N steps to a folder of
its own, one sealed file per snapshot (`runtime.plain`: plain msgpack, checksummed, never
pickle), written atomically (temporary file, fsync, rename). Each snapshot names the journal it
belongs to: the journal's length when it was taken and the length and sha256 of the journal's
last record then, so a snapshot left from another journal is never taken for this one's. The
newest `KEEP` are kept. Coming back, the newest snapshot that reads back whole and matches the
journal wins; a torn, corrupt or foreign one is passed over with a logged line, for the one
before it, or for a replay of the whole journal when none is left.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .journal import Journal
from .plain import SealBroken, seal, unseal, write_atomic

__all__ = ["KEEP", "SNAPSHOT_EVERY", "Snapshots"]

MAGIC = "becca-snapshot"
"""Names the file type, so a stray file in the folder is told apart from a snapshot."""
FORMAT_VERSION = 1
"""Bumped whenever the layout changes; older readers refuse newer files."""
SNAPSHOT_EVERY = 200
"""Default steps between a world's snapshots: a restart replays fewer commands than this (0.3 s
in quad3d, the slowest world to step at 1.5 ms a step), and a snapshot costs about 1 ms (5 us a
step)."""
KEEP = 2
"""Snapshots kept: the newest, and the one before it in case the newest is unreadable."""
SUFFIX = ".snapshot"
"""File name ending of a snapshot; its stem is the step, zero-padded so names sort by step."""
FOLDER_SUFFIX = ".snapshots"
"""Name ending of a journal's snapshot folder, beside the journal."""
STEP_DIGITS = 12
"""Digits of the step in a file name (a trillion steps)."""


def _tail_digest(tail: bytes) -> str:
    return hashlib.sha256(tail).hexdigest()


class Snapshots:
    """The snapshots of one journal, in `folder`.

    Args:
        folder: Where the snapshot files go (made on the first save).
        log: Where passed-over snapshots are reported.
    """

    def __init__(self, folder: Path, log: logging.Logger) -> None:
        self.folder = folder
        self.log = log

    @classmethod
    def beside(cls, journal: Path, log: logging.Logger) -> Snapshots:
        """The snapshots of `journal`, in the folder `JOURNAL.snapshots` beside it."""
        return cls(journal.with_name(journal.name + FOLDER_SUFFIX), log)

    def save(self, step: int, journal: Journal, payload: dict[str, Any]) -> Path:
        """Writes a snapshot of the state at `step`, taken just after `journal`'s last record.

        Args:
            step: The step the state is at (the number of the next command).
            journal: The journal whose records up to now the state includes.
            payload: The state: nested maps of arrays, numbers, strings and bytes.

        Returns:
            The snapshot's file.
        """
        self.folder.mkdir(parents=True, exist_ok=True)
        record = {
            "step": step,
            "journal_size": journal.size,
            "journal_tail": [len(journal.tail), _tail_digest(journal.tail)],
            "state": payload,
        }
        path = self.folder / f"{step:0{STEP_DIGITS}d}{SUFFIX}"
        write_atomic(path, seal(record, MAGIC, FORMAT_VERSION))
        for old in self._files()[KEEP:] + list(self.folder.glob(f".*{SUFFIX}.*.tmp")):
            old.unlink(missing_ok=True)  # and a temporary file left by a SIGKILL mid-write
        return path

    def _files(self) -> list[Path]:
        """The snapshot files, newest first."""
        if not self.folder.is_dir():
            return []
        return sorted(self.folder.glob(f"*{SUFFIX}"), reverse=True)

    def newest(self, journal: Path) -> Iterator[tuple[int, int, dict[str, Any]]]:
        """The snapshots of `journal` that read back whole, newest first.

        Yields:
            (step, journal size when it was taken, state).
        """
        for path in self._files():
            try:
                record = unseal(path.read_bytes(), MAGIC, FORMAT_VERSION, "snapshot", str(path))
                step, size, state = record["step"], record["journal_size"], record["state"]
                length, digest = record["journal_tail"]
                if not all(type(v) is int for v in (step, size, length)) or not (
                    isinstance(state, dict) and isinstance(digest, str)
                ):
                    raise ValueError(f"step {step!r}, journal size {size!r}: not a snapshot")
            except (OSError, SealBroken, KeyError, TypeError, ValueError) as exc:
                self.log.warning("ignored snapshot %s: %s", path.name, exc)
                continue
            if not self._matches(journal, size, length, digest):
                self.log.warning(
                    "ignored snapshot %s: it was not taken after %d bytes of %s",
                    path.name,
                    size,
                    journal,
                )
                continue
            yield step, size, state

    @staticmethod
    def _matches(journal: Path, size: int, length: int, digest: str) -> bool:
        """Whether `journal`'s record that ends at byte `size` has this length and digest."""
        try:
            with journal.open("rb") as f:
                f.seek(size - length)
                data = f.read(length)
        except (OSError, ValueError):  # ValueError: a negative position
            return False
        return len(data) == length and _tail_digest(data) == digest
