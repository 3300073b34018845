"""The scripted trainer: a TOML schedule of clicks, replayed step by step (`--trainer script:FILE`).

    # clicks by step: each lands on the reward of that step
    [[click]]
    step = 20
    action = "reward"          # or "punish"

    # optional: judge the robot like a person watching would, every `every`-th step
    [rule]
    observation = "position"   # an observation array of the task
    index = 0                  # its element (default 0)
    equals = 3                 # reward when it equals this value, punish otherwise
    every = 1                  # judge every this many steps (default 1)

The rule is a scripted stand-in for a person: it sees the raw observation, judges it with one
fixed test and never tires, hesitates or changes its mind, so it shows what shaping by clicks
can do, not what a person will do.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from schemas.errors import BeccaError
from schemas.specs import ArraySpec

from .clicks import ClickRejected, validate_action

__all__ = ["Rule", "Script", "ScriptError", "load_script"]


class ScriptError(BeccaError, ValueError):
    """A trainer script is malformed or does not fit the task."""


@dataclass(frozen=True)
class Rule:
    """Reward when `observation[index] == equals`, punish otherwise, every `every`-th step."""

    observation: str
    equals: float
    index: int = 0
    every: int = 1

    def holds(self, obs: dict[str, np.ndarray]) -> bool:
        """Whether the observation shows what the rule rewards."""
        return float(obs[self.observation].flat[self.index]) == self.equals

    def judge(self, step: int, obs: dict[str, np.ndarray]) -> str | None:
        """The rule's click at `step`, or None on a step it skips."""
        if step % self.every:
            return None
        return "reward" if self.holds(obs) else "punish"


@dataclass(frozen=True)
class Script:
    """A schedule of clicks by step, and an optional rule."""

    clicks: dict[int, tuple[str, ...]]
    rule: Rule | None = None

    def actions(self, step: int, obs: dict[str, np.ndarray]) -> list[str]:
        """The clicks the script makes at `step`: the scheduled ones, then the rule's."""
        out = list(self.clicks.get(step, ()))
        if self.rule is not None:
            judged = self.rule.judge(step, obs)
            if judged is not None:
                out.append(judged)
        return out

    def check(self, obs_spec: dict[str, ArraySpec], where: str) -> None:
        """Raises `ScriptError` if the rule names an observation the task does not have."""
        if self.rule is None:
            return
        spec = obs_spec.get(self.rule.observation)
        if spec is None:
            raise ScriptError(
                f"{where}: [rule] observation {self.rule.observation!r} is not an observation of"
                f" the task (it has {', '.join(obs_spec)})"
            )
        size = int(np.prod(spec.shape))
        if not 0 <= self.rule.index < size:
            raise ScriptError(
                f"{where}: [rule] index {self.rule.index} is outside {self.rule.observation!r},"
                f" which has {size} element(s)"
            )


def _whole(where: str, name: str, value: Any, least: int) -> int:
    if type(value) is not int or value < least:
        raise ScriptError(f"{where}: {name} must be a whole number >= {least}, got {value!r}")
    return value


def _rule(where: str, table: Any) -> Rule:
    if not isinstance(table, dict):
        raise ScriptError(f"{where}: rule must be a table ([rule]), got {table!r}")
    table = dict(table)
    unknown = set(table) - {"observation", "equals", "index", "every"}
    if unknown:
        raise ScriptError(
            f"{where}: unknown keys in [rule]: {sorted(unknown)}"
            " (expected observation, equals, index, every)"
        )
    observation, equals = table.get("observation"), table.get("equals")
    if not isinstance(observation, str):
        raise ScriptError(f'{where}: [rule] needs observation = "NAME", got {observation!r}')
    if not isinstance(equals, int | float) or isinstance(equals, bool):
        raise ScriptError(f"{where}: [rule] needs equals = a number, got {equals!r}")
    return Rule(
        observation,
        float(equals),
        _whole(where, "[rule] index", table.get("index", 0), 0),
        _whole(where, "[rule] every", table.get("every", 1), 1),
    )


def load_script(path: Path) -> Script:
    """Reads a trainer script; raises `ScriptError` naming what is wrong."""
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise ScriptError(f"cannot read trainer script {path}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise ScriptError(f"{path}: not valid TOML: {e}") from None
    unknown = set(doc) - {"click", "rule"}
    if unknown:
        raise ScriptError(
            f"{path}: unknown top-level keys {sorted(unknown)} (expected [[click]] and [rule])"
        )
    entries = doc.get("click", [])
    if not isinstance(entries, list):
        raise ScriptError(f"{path}: click must be an array of tables ([[click]])")
    clicks: dict[int, list[str]] = {}
    for n, entry in enumerate(entries, 1):
        where = f"{path}: click #{n}"
        if not isinstance(entry, dict) or set(entry) != {"step", "action"}:
            raise ScriptError(
                f'{where}: expected step = N and action = "reward"|"punish", got {entry!r}'
            )
        try:
            action = validate_action(entry["action"])
        except ClickRejected as e:
            raise ScriptError(f"{where}: {e}") from None
        clicks.setdefault(_whole(where, "step", entry["step"], 0), []).append(action)
    rule = _rule(str(path), doc["rule"]) if "rule" in doc else None
    if not clicks and rule is None:
        raise ScriptError(f"{path}: the script has no [[click]] and no [rule]: nothing to do")
    return Script({k: tuple(v) for k, v in sorted(clicks.items())}, rule)
