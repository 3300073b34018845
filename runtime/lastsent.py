"""A process's last message on each stream, kept in its state folder for the one that replaces it.

This holds for every stream but the lockstep ones, whose messages reach the readers in batches:
those a batch journal keeps until the batch is out (`runtime.batch`, which writes its journal
in this module's records).

A put goes out on each subscriber's link separately, so a process killed just after one can
leave it with some subscribers and not others: preprocessing has the agent's action and the
run goes on, while the recorder never gets it. A process with a state folder (its launcher
gives one to every process with a restart policy) therefore writes each message there before
it sends it, one file per stream, and the process that replaces it hands those bytes to the
run's readers (`RunKeys.last`) before it sends anything of its own. A reader records them
unless it has them already (the same sender, sequence number and stamp); the loop's processes
never see them, since a lost message is re-sent within the loop anyway, and an agent's
successor must not have its predecessor's action applied in its place.

A file holds one record: a header (key length, data length, CRC-32 of key and data), the key,
the data. It is overwritten in place, without fsync: a SIGKILL leaves the page cache to the
next process (a power cut loses the run anyway), and a record torn by the kill fails its CRC
and is skipped, which loses nothing: it was written before its message was sent.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path

__all__ = ["LastSent", "pack_record", "read_records"]

_HEAD = struct.Struct("<HII")
"""Key length, data length, CRC-32 of key + data."""


def pack_record(key: str, data: bytes) -> bytes:
    """One record: the header, the key, the data."""
    raw = key.encode()
    return _HEAD.pack(len(raw), len(data), zlib.crc32(data, zlib.crc32(raw))) + raw + data


def read_records(blob: bytes) -> list[tuple[str, bytes]]:
    """The (key, data) of the records at the start of `blob`, up to the first torn one."""
    out, at = [], 0
    while len(blob) - at >= _HEAD.size:
        n_key, n_data, crc = _HEAD.unpack_from(blob, at)
        at += _HEAD.size
        raw, data = blob[at : at + n_key], blob[at + n_key : at + n_key + n_data]
        if len(raw) != n_key or len(data) != n_data or zlib.crc32(data, zlib.crc32(raw)) != crc:
            break
        out.append((raw.decode(), data))
        at += n_key + n_data
    return out


class LastSent:
    """The last message of each stream of one process, in `folder` (one file per stream)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self._fds: dict[str, int] = {}

    def keep(self, key: str, data: bytes) -> None:
        """Writes `data`, the next message on `key`, over that stream's last one."""
        fd = self._fds.get(key)
        if fd is None:
            name = key.rsplit("/", 1)[-1]
            fd = self._fds[key] = os.open(self.folder / name, os.O_RDWR | os.O_CREAT, 0o600)
        os.pwrite(fd, pack_record(key, data), 0)

    def load(self) -> dict[str, bytes]:
        """Key → the last message a previous process kept for it (torn records left out)."""
        out = {}
        for path in sorted(self.folder.iterdir()):
            if path.is_file():
                out.update(read_records(path.read_bytes())[:1])
        return out

    def close(self) -> None:
        """Closes the files (idempotent)."""
        for fd in self._fds.values():
            os.close(fd)
        self._fds.clear()
