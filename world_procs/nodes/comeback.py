"""How a restarted world process rebuilds its world: from its last snapshot, or from the seed.

The world process journals its run's start (seed, step count, first step) and every command
before applying it (`runtime.journal`), and every `--snapshot-every` steps it snapshots the
world's state (`World.state`) beside the journal (`runtime.snapshot`). Restarted, a world
that declares `on_restart = "resume"` loads the newest snapshot that reads back whole and
replays only the commands journalled after it; with no usable snapshot (none taken yet,
snapshots off, a world that gives no state, every snapshot torn) it replays every command from
the seed. Either way its state is then exactly its previous self's. A world that declares
"reset" starts afresh from the seed at the run's step.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, NamedTuple

from runtime.journal import read_journal
from runtime.snapshot import Snapshots
from schemas.interface import Interface
from schemas.messages import Command, decode

from ..base import Arrays, World

__all__ = ["Back", "come_back", "snapshot_record"]


class Back(NamedTuple):
    """Where a restarted world stands: its run's start, the run's step, the observation there."""

    head: dict[str, Any]
    """The run's start as journalled: `start` (the seed), `steps`, `step` (the first step)."""
    step: int
    """The step whose command comes next."""
    obs: Arrays
    """obs(step), to publish again."""
    how: str
    """What it did, for the log."""


def snapshot_record(head: dict[str, Any], world: World, obs: Arrays) -> dict[str, Any] | None:
    """What a snapshot holds, or None for a world that gives no state.

    That is the run's start, the world's state and the observation it gives (the restarted
    world publishes it again when no command came after the snapshot).
    """
    state = world.state()
    return None if state is None else {"head": head, "state": state, "obs": obs}


def _replay(world: World, records: list[Any], iface: Interface | None, obs: Arrays) -> Arrays:
    for r in records:
        if "command" in r:
            obs = world.step(decode(r["command"], Command, iface).arrays)
    return obs


def _from_snapshot(
    world: World, journal: Path, snapshots: Snapshots, iface: Interface | None
) -> Back | None:
    """The world loaded from its newest usable snapshot, the commands after it replayed."""
    t0 = time.perf_counter()
    for step, size, record in snapshots.newest(journal):
        after = read_journal(journal, size)
        if any("start" in r for r in after):
            return None  # the run started again after it: the journal's newest start rules
        try:
            head, obs = record["head"], record["obs"]
            world.reset(seed=head["start"])
            world.load_state(record["state"])
        except (KeyError, TypeError, ValueError) as exc:  # from another version of the world
            snapshots.log.warning(
                "ignored snapshot at step %d: its state does not load: %s", step, exc
            )
            continue
        obs = _replay(world, after, iface, obs)
        n = sum("command" in r for r in after)
        how = f"replayed {n} commands after the snapshot at step {step}"
        return Back(head, step + n, obs, f"{how}, {time.perf_counter() - t0:.2f} s")
    return None


def come_back(
    world: World, journal: Path, snapshots: Snapshots | None, iface: Interface | None
) -> Back | None:
    """Rebuilds (or resets) `world` from its previous self's journal and snapshots.

    Args:
        world: The world, as made.
        journal: The journal the previous process wrote.
        snapshots: Its snapshots; None: snapshots are off (replay from the seed).
        iface: The run's interface, to decode the journalled commands.

    Returns:
        Where the world stands, or None when the previous process died before the run started.
    """
    if snapshots is not None and world.on_restart == "resume":
        back = _from_snapshot(world, journal, snapshots, iface)
        if back is not None:
            return back
    t0 = time.perf_counter()
    records = read_journal(journal)
    starts = [i for i, r in enumerate(records) if "start" in r]
    if not starts:
        return None
    head = records[starts[-1]]
    after = records[starts[-1] + 1 :]
    obs = world.reset(seed=head["start"])
    n = sum("command" in r for r in after)
    if world.on_restart == "reset":
        return Back(head, head["step"] + n, obs, f"reset from seed {head['start']}")
    obs = _replay(world, after, iface, obs)
    how = f"replayed {n} commands from seed {head['start']}"
    return Back(head, head["step"] + n, obs, f"{how}, {time.perf_counter() - t0:.2f} s")
