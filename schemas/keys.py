"""Key expressions of a run: `becca/<run>/<process>/<stream>`, plus liveliness and services."""

from __future__ import annotations

import re
from dataclasses import dataclass

__all__ = ["LOCKSTEP", "ROOT", "RunKeys", "validate_name"]

ROOT = "becca"
"""First chunk of every key this project uses."""
LOCKSTEP = (
    "world/obs",
    "preprocess/sensors",
    "reward/reward",
    "agent/action",
    "preprocess/command",
)
"""The `<process>/<stream>` of the five messages every lockstep step carries, in step order.

They travel on their wire keys (`RunKeys.wire`), under the verbatim chunk `@step`, which a
reader's `becca/<run>/**` does not match: the loop's processes take them one by one, and the
readers (a recorder, a viewer) several at a time, in batches (`RunKeys.batch`, `runtime.batch`).
"""
_LOCKSTEP = frozenset(LOCKSTEP)
_NAME = re.compile(r"^[A-Za-z0-9_\-.]+$")


def validate_name(kind: str, name: str) -> str:
    """Returns `name` if it is a single key chunk (no `/`, `*`, `$`, `#` or `?`), else raises."""
    if not _NAME.fullmatch(name):
        raise ValueError(
            f"{kind} name {name!r} must be letters, digits, '_', '-' or '.' (it becomes a key chunk)"
        )
    return name


@dataclass(frozen=True)
class RunKeys:
    """Every key of one run, so no process builds a key string by hand."""

    run: str

    def __post_init__(self) -> None:
        validate_name("run", self.run)

    @property
    def prefix(self) -> str:
        """`becca/<run>`: everything of the run lies below it."""
        return f"{ROOT}/{self.run}"

    def stream(self, process: str, stream: str) -> str:
        """`becca/<run>/<process>/<stream>`."""
        return (
            f"{self.prefix}/{validate_name('process', process)}/{validate_name('stream', stream)}"
        )

    @property
    def obs(self) -> str:
        """World → preprocessing and reward: raw observations."""
        return self.stream("world", "obs")

    @property
    def sensors(self) -> str:
        """Preprocessing → agent: sensors in [0, 1]."""
        return self.stream("preprocess", "sensors")

    @property
    def reward(self) -> str:
        """Reward calculator → agent: reward in [-1, 1]."""
        return self.stream("reward", "reward")

    @property
    def action(self) -> str:
        """Agent → preprocessing: actions in [0, 1]."""
        return self.stream("agent", "action")

    @property
    def command(self) -> str:
        """Preprocessing → world: commands in the world's own units."""
        return self.stream("preprocess", "command")

    @property
    def control(self) -> str:
        """Supervisor → everyone: start, stop, reset."""
        return self.stream("supervisor", "control")

    def stats(self, process: str) -> str:
        """A process's periodic stats (step rate, rejected messages)."""
        return self.stream(process, "stats")

    @property
    def all_stats(self) -> str:
        """Selector of every process's stats."""
        return f"{self.prefix}/*/stats"

    def alive(self, process: str) -> str:
        """Liveliness token of one process."""
        return f"{self.prefix}/@alive/{validate_name('process', process)}"

    @property
    def all_alive(self) -> str:
        """Selector of every liveliness token of the run."""
        return f"{self.prefix}/@alive/*"

    def progress(self, reader: str) -> str:
        """A reader's reports of the newest step it has taken in (for the loop's window)."""
        return f"{self.prefix}/@progress/{validate_name('process', reader)}"

    @property
    def all_progress(self) -> str:
        """Selector of every reader's progress reports (not under `**`: `@` chunks are verbatim)."""
        return f"{self.prefix}/@progress/*"

    def last(self, key: str) -> str:
        """`becca/<run>/@last/<process>/<stream>` of `key`: a predecessor's last message, for readers.

        A restarted process hands it to the readers there; the loop's processes never see it.
        """
        return f"{self.prefix}/@last/{key.removeprefix(self.prefix + '/')}"

    @property
    def all_last(self) -> str:
        """Selector of every predecessor's last message handed to the readers."""
        return f"{self.prefix}/@last/**"

    def of_last(self, key: str) -> str:
        """The key a message handed over on `last(key)` was first sent on."""
        return key.replace(f"{self.prefix}/@last/", f"{self.prefix}/", 1)

    @property
    def checkpoint(self) -> str:
        """Queryable: the agent's current checkpoint."""
        return self.stream("agent", "checkpoint")

    @property
    def scene(self) -> str:
        """The world's scene (`becca.scene`): published once, and a queryable for late joiners."""
        return self.stream("world", "scene")

    @property
    def interface(self) -> str:
        """Queryable: the run's interface (`becca.interface`), served by the preprocessing."""
        return self.stream("preprocess", "interface")

    def wire(self, key: str) -> str:
        """The key `key`'s messages travel on: `becca/<run>/@step/...` for a lockstep one.

        Any other key is its own wire key. See `LOCKSTEP`.
        """
        rest = key.removeprefix(self.prefix + "/")
        return f"{self.prefix}/@step/{rest}" if rest in _LOCKSTEP else key

    def batch(self, process: str) -> str:
        """A process's lockstep messages for the readers, several in one (`runtime.batch`)."""
        return f"{self.prefix}/@batch/{validate_name('process', process)}"

    @property
    def all_batch(self) -> str:
        """Selector of every process's batches (not under `**`: `@` chunks are verbatim)."""
        return f"{self.prefix}/@batch/*"

    def sent_by(self, process: str) -> list[str]:
        """Key expressions of everything `process` puts, for access control.

        Its keys, and its wire keys, batches and handed-over last messages: `@` chunks, which a
        `**` never covers.
        """
        chunk = validate_name("process", process)
        return [
            f"{self.prefix}/{chunk}/**",
            f"{self.prefix}/@step/{chunk}/**",
            f"{self.prefix}/@batch/{chunk}",
            f"{self.prefix}/@last/{chunk}/**",
        ]

    @property
    def everything(self) -> list[str]:
        """Key expressions of every put of the run (the `@` chunks named: `**` skips them)."""
        return [
            f"{self.prefix}/**",
            f"{self.prefix}/@step/**",
            self.all_batch,
            self.all_last,
        ]

    def process_of_alive(self, key: str) -> str:
        """The process name in a liveliness key."""
        return key.rsplit("/", 1)[-1]
