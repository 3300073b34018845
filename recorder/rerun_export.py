"""Conversion of a log into a Rerun recording (`becca replay FILE --rrd OUT.rrd`).

Two timelines: `step` (the message's step index) and `log_time` (when the recorder received
it). Entities:

| entity | from | archetype |
|---|---|---|
| `reward/value`, `reward/mean`, `reward/mean_100` | reward | Scalars: reward, running mean, mean of the last 100 |
| `sensors/values`, `sensors/basic` | sensors | BarChart per step |
| `actions/values` | action | BarChart per step |
| `obs/<name>[/<i>]`, `command/<name>[/<i>]` | observation, command | Image for H×W(×C) arrays, Scalars per element for short vectors |
| `agent/<stat>`, `agent/<stat>/<i>` | agent internals (Stats) | Scalars: groups, features, model entries, attended, ... |
| `stats/<process>/<stat>` | each process's stats | Scalars: steps/s, last step, ... |
| `logs/control`, `logs/liveliness`, `logs/recorder` | control, liveliness, undecodable messages, gaps | TextLog |

Scalars go in with `send_columns` (one call per series); per-step bar charts and images are
logged one by one.
"""

from __future__ import annotations

import collections
import logging
from pathlib import Path
from typing import Any

import numpy as np

from schemas.errors import MessageRejected
from schemas.messages import Action, Command, Control, Observation, Reward, Sensors, Stats, decode

from .reader import LogReader

__all__ = ["to_rrd", "APPLICATION_ID"]

log = logging.getLogger("replay")

APPLICATION_ID = "becca"
"""Rerun application id of every converted log."""
RECENT = 100
"""Window of `reward/mean_100`, the same as the run's progress bar."""
MAX_SERIES_PER_ARRAY = 32
"""Observation and command vectors up to this size become one scalar series per element;
longer non-image arrays are left out (bar charts cost ~1 ms each to log)."""


class _Series:
    """Scalar samples of one entity, sent as columns at the end."""

    def __init__(self) -> None:
        self.steps: list[int] = []
        self.times: list[int] = []
        self.values: list[float] = []

    def add(self, step: int, t: int, v: float) -> None:
        self.steps.append(step)
        self.times.append(t)
        self.values.append(v)


def _scalar_stats(
    prefix: str, values: dict[str, Any], out: dict[str, _Series], step: int, t: int
) -> None:
    for k, v in values.items():
        if isinstance(v, bool):
            v = float(v)
        if isinstance(v, int | float):
            out[f"{prefix}/{k}"].add(step, t, float(v))
        elif isinstance(v, list) and all(
            isinstance(x, int | float) and not isinstance(x, bool) for x in v
        ):
            for i, x in enumerate(v):
                out[f"{prefix}/{k}/{i}"].add(step, t, float(x))
        elif isinstance(v, dict):
            _scalar_stats(f"{prefix}/{k}", v, out, step, t)


def _is_image(arr: np.ndarray) -> bool:
    return arr.ndim == 2 and min(arr.shape) > 1 or (arr.ndim == 3 and arr.shape[2] in (1, 3, 4))


def to_rrd(path: Path, out: Path, recording_id: str | None = None) -> dict[str, Any]:
    """Converts the log at `path` into the Rerun recording `out`; returns what it wrote.

    Raises:
        LogError: `path` is not an MCAP log.
    """
    import rerun as rr

    path = Path(path)
    reader = LogReader(path)
    series: dict[str, _Series] = collections.defaultdict(_Series)
    counts: collections.Counter[str] = collections.Counter()
    run_id = recording_id
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id or path.stem)
    rec.save(str(out))
    reward_sum, recent = 0.0, collections.deque(maxlen=RECENT)
    n_reward = 0

    def at(step: int, t: int) -> None:
        rec.set_time("step", sequence=step)
        rec.set_time("log_time", timestamp=np.datetime64(t, "ns"))

    def text(entity: str, step: int, t: int, msg: str, level: str = "INFO") -> None:
        at(step, t)
        rec.log(entity, rr.TextLog(msg, level=level))
        counts[entity] += 1

    last_t = 0
    for m in reader.messages():
        t = last_t = m.log_time
        if m.encoding == "json":
            text("logs/liveliness", 0, t, f"{m.topic}: {m.data.decode(errors='replace')}")
            continue
        try:
            msg = decode(m.data)
        except MessageRejected as e:
            text("logs/recorder", 0, t, f"undecodable message on {m.topic}: {e}", "WARN")
            continue
        run_id = run_id or msg.run
        k = msg.step
        if isinstance(msg, Reward):
            n_reward += 1
            reward_sum += msg.value
            recent.append(msg.value)
            series["reward/value"].add(k, t, msg.value)
            series["reward/mean"].add(k, t, reward_sum / n_reward)
            series[f"reward/mean_{RECENT}"].add(k, t, sum(recent) / len(recent))
        elif isinstance(msg, Sensors):
            at(k, t)
            rec.log("sensors/values", rr.BarChart(msg.values))
            counts["sensors/values"] += 1
            if msg.basic.size:
                rec.log("sensors/basic", rr.BarChart(msg.basic))
        elif isinstance(msg, Action):
            at(k, t)
            rec.log("actions/values", rr.BarChart(msg.values))
            counts["actions/values"] += 1
        elif isinstance(msg, Observation | Command):
            root = "obs" if isinstance(msg, Observation) else "command"
            for name, arr in msg.arrays.items():
                if _is_image(arr):
                    at(k, t)
                    rec.log(f"{root}/{name}", rr.Image(arr))
                    counts[f"{root}/{name}"] += 1
                elif arr.size == 1:
                    series[f"{root}/{name}"].add(k, t, float(arr.ravel()[0]))
                elif arr.size <= MAX_SERIES_PER_ARRAY:
                    for j, x in enumerate(arr.ravel()):
                        series[f"{root}/{name}/{j}"].add(k, t, float(x))
        elif isinstance(msg, Stats):
            if m.topic.endswith("/agent/internals"):
                _scalar_stats("agent", msg.values, series, k, t)
            else:
                _scalar_stats(f"stats/{msg.sender}", msg.values, series, k, t)
        elif isinstance(msg, Control):
            detail = f" ({msg.reason})" if msg.reason else ""
            extra = "" if msg.seed is None else f" seed={msg.seed} steps={msg.steps}"
            text("logs/control", k, t, f"{msg.sender}: {msg.kind}{extra}{detail}")
    gaps = reader.metadata_named("becca.gaps")
    if gaps and gaps.get("complete") == "false":
        text(
            "logs/recorder",
            0,
            last_t,
            f"the recorder saw {gaps.get('gap_count')} gaps, {gaps.get('missing_messages')} messages missing",
            "WARN",
        )
    for entity, s in series.items():
        rec.send_columns(
            entity,
            indexes=[
                rr.TimeColumn("step", sequence=np.asarray(s.steps, dtype=np.int64)),
                rr.TimeColumn("log_time", timestamp=np.asarray(s.times, dtype="datetime64[ns]")),
            ],
            columns=rr.Scalars.columns(scalars=np.asarray(s.values, dtype=np.float64)),
        )
        counts[entity] += len(s.values)
    rec.flush()
    rec.disconnect()
    reader.warn_if_damaged()
    return {
        "rrd": str(out),
        "run": run_id,
        "entities": dict(sorted(counts.items())),
        "log_complete": reader.complete,
    }
