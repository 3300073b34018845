"""Checkpoint files: msgpack of arrays plus metadata, checksummed, never pickle.

A checkpoint records the interface the agent was trained on, its parameters, its step count,
the software and format versions, a summary of its model sizes, the random generator's state
and every state array, so a restored agent continues exactly as the original would have. A
file from another machine cannot run code: it holds only maps, lists, numbers, strings and raw
little-endian array bytes.

Layout (`runtime.plain`'s sealed file, as a world's snapshot): an outer msgpack map `{magic,
format_version, sha256, payload}` whose `payload` is the msgpack bytes of the inner map; `sha256`
is the hex digest of `payload`.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import tyro

from runtime.plain import SealBroken, seal, unseal, write_atomic
from schemas.errors import BeccaError

__all__ = [
    "CheckpointError",
    "CheckpointCommand",
    "InterfaceMismatch",
    "Interface",
    "FORMAT_VERSION",
    "pack",
    "unpack",
    "write_atomic",
    "read_file",
    "inspect_checkpoint",
    "format_inspection",
    "software_version",
]

MAGIC = "becca-agent-checkpoint"
"""Names the file type, so a stray msgpack file is told apart from a checkpoint."""
FORMAT_VERSION = 1
"""Bumped whenever the payload layout changes; older readers refuse newer files."""


class CheckpointError(BeccaError):
    """A checkpoint could not be read: corrupt, truncated, wrong format or version."""


class InterfaceMismatch(CheckpointError, ValueError):
    """A checkpoint (or agent) was made for different sensors, actions or world family."""


@dataclass(frozen=True)
class Interface:
    """What an agent faces: sensor and action counts, optional names, optional world family."""

    n_sensors: int
    n_actions: int
    sensor_names: tuple[str, ...] | None = None
    action_names: tuple[str, ...] | None = None
    family: str | None = None

    def differences(self, expected: Interface) -> list[str]:
        """Lists, in words, every way `expected` differs from this interface.

        Counts must match; names and family are compared only when both sides give them.
        """
        diffs = []
        for name in ("n_sensors", "n_actions"):
            mine, theirs = getattr(self, name), getattr(expected, name)
            if mine != theirs:
                diffs.append(f"{name}: checkpoint has {mine}, expected {theirs}")
        for name in ("sensor_names", "action_names"):
            mine, theirs = getattr(self, name), getattr(expected, name)
            if mine is not None and theirs is not None and tuple(mine) != tuple(theirs):
                pairs = enumerate(zip(mine, theirs, strict=False))
                changed = [f"[{i}] {a!r} != {b!r}" for i, (a, b) in pairs if a != b][:5]
                detail = ", ".join(changed) if changed else f"{len(mine)} vs {len(theirs)} names"
                diffs.append(f"{name} differ: {detail}")
        if self.family is not None and expected.family is not None:
            if self.family != expected.family:
                diffs.append(
                    f"family: checkpoint has {self.family!r}, expected {expected.family!r}"
                )
        return diffs

    def to_dict(self) -> dict[str, Any]:
        """As a plain dict (names as lists)."""
        out = asdict(self)
        for name in ("sensor_names", "action_names"):
            if out[name] is not None:
                out[name] = list(out[name])
        return out

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> Interface:
        """From `to_dict()`'s output."""
        names = {
            k: (tuple(values[k]) if values.get(k) is not None else None)
            for k in ("sensor_names", "action_names")
        }
        return cls(
            n_sensors=int(values["n_sensors"]),
            n_actions=int(values["n_actions"]),
            family=values.get("family"),
            **names,
        )


def software_version() -> str:
    """The installed becca version, or a marker when running from an uninstalled tree."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("becca")
    except PackageNotFoundError:
        return "0+unknown"


def pack(payload: dict[str, Any]) -> bytes:
    """Serialises a checkpoint payload (nested dicts of arrays and scalars) to bytes."""
    return seal(payload, MAGIC, FORMAT_VERSION)


def unpack(data: bytes, source: str = "checkpoint") -> dict[str, Any]:
    """Parses and verifies checkpoint bytes; raises `CheckpointError` saying what is wrong.

    Args:
        data: The bytes of a checkpoint file or message.
        source: What to call the bytes in error messages (a path, a bus key).
    """
    try:
        return unseal(data, MAGIC, FORMAT_VERSION, "BECCA agent checkpoint", source)
    except SealBroken as exc:
        raise CheckpointError(str(exc)) from exc


def read_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads and verifies a checkpoint file."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise CheckpointError(f"{path}: cannot read checkpoint ({exc})") from exc
    return unpack(data, source=str(path))


def inspect_checkpoint(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Metadata and model sizes of a checkpoint file, without building an agent.

    Returns:
        A dict with `path`, `format_version`, `software_version`, `step`, `interface`, `params`,
        `file_bytes` and `summary` (groups and features per level, model entries).
    """
    payload = read_file(path)
    try:
        return {
            "path": str(path),
            "format_version": payload["format_version"],
            "software_version": payload["software_version"],
            "step": payload["step"],
            "interface": payload["interface"],
            "params": payload["params"],
            "file_bytes": Path(path).stat().st_size,
            "summary": payload["summary"],
        }
    except KeyError as exc:
        raise CheckpointError(f"{path}: checkpoint lacks field {exc}") from exc


def format_inspection(info: dict[str, Any]) -> str:
    """Renders `inspect_checkpoint`'s dict as readable text for `becca checkpoint inspect`."""
    iface = info["interface"]
    summary = info["summary"]
    lines = [
        f"checkpoint        {info['path']} ({info['file_bytes']:,} bytes)",
        f"format / software {info['format_version']} / becca {info['software_version']}",
        f"steps trained     {info['step']:,}",
        f"world family      {iface.get('family') or '-'}",
        f"sensors           {iface['n_sensors']}" + _names(iface.get("sensor_names")),
        f"actions           {iface['n_actions']}" + _names(iface.get("action_names")),
        f"groups per level  {summary['groups_per_level'] or '-'}",
        f"features / level  {summary['features_per_level'] or '-'}",
        f"model entries     {summary['model_entries']:,} (max {info['params']['max_entries']:,})",
        "parameters:",
    ]
    lines += [f"  {key:<22}{value}" for key, value in sorted(info["params"].items())]
    return "\n".join(lines)


def _names(names: list[str] | None, shown: int = 6) -> str:
    """A short parenthesised list of channel names."""
    if not names:
        return ""
    more = f", ... (+{len(names) - shown})" if len(names) > shown else ""
    return " (" + ", ".join(names[:shown]) + more + ")"


@dataclass
class CheckpointCommand:
    """Checkpoint files: `becca checkpoint inspect FILE` prints one's metadata and model sizes."""

    action: tyro.conf.Positional[Literal["inspect"]]
    """What to do with the file: inspect (its interface, parameters, step count, model sizes)."""
    file: tyro.conf.Positional[Path]
    """The checkpoint file."""

    def main(self) -> int:
        """Prints the inspection; returns the exit code."""
        print(format_inspection(inspect_checkpoint(self.file)))
        return 0
