"""Plain files of state: msgpack of maps, numbers, strings and raw arrays, sealed, written atomically.

What a process keeps to come back from (an agent's checkpoint, a world's snapshot) must never
run code when it is read, so it holds no pickle and no msgpack extension type: numpy arrays
become `{ARRAY_KEY: True, dtype, shape, data}` maps of raw little-endian bytes, and integers
too large for msgpack (a PCG64 generator's 128-bit state) `{BIGINT_KEY: "digits"}`. A sealed
file is an outer map `{magic, format_version, sha256, payload}` whose `payload` is the msgpack
bytes of the inner map, so a torn or altered file is told apart from a good one. Files are
written to a temporary file in the same folder, fsynced and renamed over the old one, so a
reader sees the old file or the new one, never a part.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path
from typing import Any

import msgpack
import numpy as np

from schemas.errors import BeccaError

__all__ = [
    "ARRAY_KEY",
    "BIGINT_KEY",
    "SealBroken",
    "decode_tree",
    "encode_tree",
    "seal",
    "unseal",
    "write_atomic",
]

ARRAY_KEY = "__ndarray__"
"""Marks an encoded array inside a payload."""
BIGINT_KEY = "__bigint__"
"""Marks an integer too large for msgpack (the PCG64 generator's 128-bit state)."""
MSGPACK_INT_RANGE = (-(2**63), 2**64 - 1)
"""Integers msgpack encodes natively."""


class SealBroken(BeccaError, ValueError):
    """Sealed bytes could not be read: torn, altered, of another kind or a newer format."""


def encode_tree(value: Any) -> Any:
    """Turns arrays, numpy scalars and big integers into msgpack-safe values, recursively."""
    if isinstance(value, np.ndarray):
        array = np.ascontiguousarray(value)
        dtype = array.dtype.newbyteorder("<") if array.dtype.byteorder == ">" else array.dtype
        return {
            ARRAY_KEY: True,
            "dtype": dtype.str,
            "shape": list(array.shape),
            "data": array.astype(dtype, copy=False).tobytes(),
        }
    if isinstance(value, dict):
        return {str(k): encode_tree(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [encode_tree(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, int) and not isinstance(value, bool):
        if not MSGPACK_INT_RANGE[0] <= value <= MSGPACK_INT_RANGE[1]:
            return {BIGINT_KEY: str(value)}
    return value


def decode_tree(value: Any) -> Any:
    """Inverse of `encode_tree` (tuples come back as lists).

    Raises:
        ValueError: An encoded array is not of a numeric dtype.
    """
    if isinstance(value, dict):
        if value.get(ARRAY_KEY) is True:
            dtype = np.dtype(value["dtype"])
            if dtype.kind not in "biuf":
                raise ValueError(f"array of unsupported dtype {dtype}")
            data = np.frombuffer(value["data"], dtype=dtype)
            return data.reshape(value["shape"]).astype(dtype.newbyteorder("="))
        if BIGINT_KEY in value and len(value) == 1:
            return int(value[BIGINT_KEY])
        return {k: decode_tree(v) for k, v in value.items()}
    if isinstance(value, list):
        return [decode_tree(v) for v in value]
    return value


def seal(payload: dict[str, Any], magic: str, version: int) -> bytes:
    """The bytes of `payload` (nested maps of arrays and scalars), marked and checksummed."""
    inner = msgpack.packb(encode_tree(payload), use_bin_type=True)
    outer = {
        "magic": magic,
        "format_version": version,
        "sha256": hashlib.sha256(inner).hexdigest(),
        "payload": inner,
    }
    return msgpack.packb(outer, use_bin_type=True)


def unseal(data: bytes, magic: str, version: int, kind: str, source: str) -> dict[str, Any]:
    """Parses and verifies `seal`'s bytes.

    Args:
        data: The bytes of a file or message.
        magic: The marker of the expected kind of file.
        version: The newest format version this software reads.
        kind: What the file is, in words, for error messages ("BECCA agent checkpoint").
        source: What to call the bytes in error messages (a path, a bus key).

    Raises:
        SealBroken: Saying what is wrong with the bytes.
    """
    try:
        outer = msgpack.unpackb(data, raw=False)
    except Exception as exc:  # msgpack raises several unrelated types for bad input
        raise SealBroken(f"{source}: not a readable {kind} (truncated or corrupt: {exc})") from exc
    if not isinstance(outer, dict) or outer.get("magic") != magic:
        raise SealBroken(f"{source}: not a {kind} (no {magic!r} marker)")
    found = outer.get("format_version")
    if not isinstance(found, int) or found > version:
        raise SealBroken(
            f"{source}: {kind} format version {found!r} is newer than this software reads "
            f"({version}); upgrade becca"
        )
    inner = outer.get("payload")
    if not isinstance(inner, bytes):
        raise SealBroken(f"{source}: {kind} has no payload")
    digest = hashlib.sha256(inner).hexdigest()
    if digest != outer.get("sha256"):
        raise SealBroken(
            f"{source}: checksum mismatch (file says {outer.get('sha256')!r}, content hashes to "
            f"{digest!r}): the {kind} is corrupt"
        )
    try:
        payload = decode_tree(msgpack.unpackb(inner, raw=False))
    except Exception as exc:
        raise SealBroken(f"{source}: {kind} payload is malformed ({exc})") from exc
    if not isinstance(payload, dict):
        raise SealBroken(f"{source}: {kind} payload is not a map")
    return payload


def write_atomic(path: str | os.PathLike[str], data: bytes) -> None:
    """Writes `data` to `path` so that readers see the old file or the new one, never a part.

    The bytes go to a temporary file in the same folder, are fsynced, and replace `path`; the
    folder is fsynced too, so the new name survives a power cut as well as a SIGKILL.
    """
    target = Path(path)
    directory = target.parent if str(target.parent) else Path(".")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    folder = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(folder)
    finally:
        os.close(folder)
