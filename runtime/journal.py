"""An append-only file of msgpack records: what a process needs to come back after a SIGKILL.

A lockstep world writes its seed and every command it applies, the reward calculator every
reward it books; a process restarted by its launcher reads the file back and goes on where its
previous self stopped. Each record is one `os.write` of a 4-byte little-endian length and the
msgpack bytes, straight to the OS (no Python buffer), so a SIGKILL loses at most the record
being written; a torn last record is ignored when the file is read. Records are plain msgpack
(no extension types), so reading a journal can never run code.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path
from typing import Any

import msgpack

__all__ = ["Journal", "read_journal"]

_LENGTH = struct.Struct("<I")
"""The length prefix of a record."""


def _no_ext(code: int, data: bytes) -> Any:
    raise ValueError(f"journal record has msgpack extension type {code}; records are plain")


def read_journal(path: Path, start: int = 0) -> list[Any]:
    """The records of `path` in order ([] when it does not exist); a torn last one is dropped.

    Args:
        path: The journal.
        start: Where to begin reading, in bytes: the end of a record (a snapshot's
            `Journal.size`), so a restart reads only the records written after it.
    """
    try:
        with path.open("rb") as f:
            f.seek(start)
            data = f.read()
    except FileNotFoundError:
        return []
    records, at = [], 0
    while at + _LENGTH.size <= len(data):
        (n,) = _LENGTH.unpack_from(data, at)
        body = data[at + _LENGTH.size : at + _LENGTH.size + n]
        if len(body) < n:
            break  # killed while writing this one
        records.append(msgpack.unpackb(body, raw=False, ext_hook=_no_ext))
        at += _LENGTH.size + n
    return records


class Journal:
    """Appends records to a file; use as a context manager or call `close()`."""

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self._fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600)
        self.tail = b""
        """The last record this journal wrote, length prefix included (a snapshot names it)."""

    def append(self, record: Any) -> None:
        """Writes one record (a msgpack-able value) in one system call."""
        body = msgpack.packb(record, use_bin_type=True)
        self.tail = _LENGTH.pack(len(body)) + body
        os.write(self._fd, self.tail)

    @property
    def size(self) -> int:
        """The file's length in bytes: where the next record will begin."""
        return os.fstat(self._fd).st_size

    def close(self) -> None:
        """Closes the file; idempotent."""
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> Journal:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
