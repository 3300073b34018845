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
| `world/<body>`, `world/<body>/<geom>`, `world/scene/<geom>`, `.../cameras/<camera>` | the world's scene (`becca.scene`: bodies, geoms, meshes, cameras) and the observation's `body_xyz` (n, 3) and `body_quat` (n, 4) | Transform3D per body per step; its geoms as static Boxes3D, Capsules3D, Cylinders3D, Ellipsoids3D, Mesh3D, its cameras as static Pinholes (`recorder.rerun_bodies`) |
| `world/body`, `world/path` | an observation with `xyz` (3,) metres, z up, and optionally `attitude` (4,) quaternion w, x, y, z (MuJoCo's order) | Transform3D per step (only without `body_xyz`), and the path of `xyz` so far as a thin LineStrips3D |
| `logs/control`, `logs/liveliness`, `logs/recorder` | control, liveliness, undecodable messages, gaps | TextLog |

`RerunSink` turns messages into these entities and sends them with the layout of
`recorder.rerun_blueprint` (at the end of a conversion; live, whenever a new kind of entity
appears); `to_rrd` feeds it a log, `to_viewer` shows one in a viewer, and the live viewer
process (`recorder.rerun_node`, `becca run --rerun`) feeds it the bus. The body shapes come
with the messages, in the world's `becca.scene`: nothing here builds a world or needs its
simulator. A log without one (recorded before worlds published their scene) still converts,
its bodies as unnamed frames without shapes, and the conversion says so.
Converting, scalars go in with `send_columns` (one call per series) at the end; live, each is
logged as it comes.
Per-step bar charts and images are logged one by one.
"""

from __future__ import annotations

import collections
import logging
from pathlib import Path
from typing import Any

import numpy as np

from schemas.errors import MessageRejected
from schemas.messages import (
    Action,
    Command,
    Control,
    Observation,
    Reward,
    Sensors,
    Stats,
    WorldScene,
    decode,
)
from schemas.scene import BODY_QUAT, BODY_XYZ, Scene

from .reader import LogReader
from .rerun_blueprint import Contents, layout
from .rerun_bodies import log_poses, log_scene
from .rerun_serve import ServedViewer, analytics_off

__all__ = ["to_rrd", "to_viewer", "RerunSink", "APPLICATION_ID", "ShownLog"]

log = logging.getLogger("replay")

APPLICATION_ID = "becca"
"""Rerun application id of every converted log."""
RECENT = 100
"""Window of `reward/mean_100`, the same as the run's progress bar."""
PATH_POINTS = 200
"""Most recent positions drawn as a body's path."""
PATH_RADIUS = 0.003
"""Metres: a line thin beside the robot's links (balls of 2 cm hid the arm)."""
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


class RerunSink:
    """Logs becca messages to a Rerun recording stream.

    The world's scene (`becca.scene`) names the bodies and gives their shapes; poses that come
    before it, or without one, are drawn as unnamed frames, `body_<i>` (`poses_without_scene`).

    Args:
        rec: The recording stream (saving to a file, or connected to a viewer).
        live: Log scalars as they come (a live viewer) instead of in columns at `finish`.
    """

    def __init__(self, rec: Any, live: bool = False) -> None:
        import rerun as rr

        self.rr = rr
        self.rec = rec
        self.live = live
        self.series: dict[str, _Series] = collections.defaultdict(_Series)
        self.counts: collections.Counter[str] = collections.Counter()
        self.run: str | None = None
        self.last_t = 0
        self._reward_sum = 0.0
        self._n_reward = 0
        self._recent: collections.deque[float] = collections.deque(maxlen=RECENT)
        self._path: collections.deque[np.ndarray] = collections.deque(maxlen=PATH_POINTS)
        self.scene: Scene | None = None
        self.body_names: list[str] = []
        """The names of the rows of `body_xyz`: the scene's bodies, else `body_<i>`."""
        self.poses_without_scene = 0
        """Steps whose body poses came before any scene: drawn as `body_<i>`, no shapes."""
        self.images: set[str] = set()
        self._known = 0
        self.layout_sent: Contents | None = None

    def contents(self) -> Contents:
        """What the recording holds so far, for its layout."""
        return Contents.of(set(self.counts) | set(self.series), self.images)

    def send_layout(self) -> None:
        """Sends the layout for what the recording holds, if it changed since the last one."""
        contents = self.contents()
        if contents != self.layout_sent:
            self.rec.send_blueprint(layout(contents), make_active=True, make_default=True)
            self.layout_sent = contents

    def _at(self, step: int, t: int) -> None:
        self.rec.set_time("step", sequence=step)
        self.rec.set_time("log_time", timestamp=np.datetime64(t, "ns"))

    def text(self, entity: str, step: int, t: int, msg: str, level: str = "INFO") -> None:
        """A text log line."""
        self._at(step, t)
        self.rec.log(entity, self.rr.TextLog(msg, level=level))
        self.counts[entity] += 1

    def _scalars(self, step: int, t: int, batch: dict[str, _Series]) -> None:
        if not self.live:
            for entity, s in batch.items():
                self.series[entity].steps += s.steps
                self.series[entity].times += s.times
                self.series[entity].values += s.values
            return
        self._at(step, t)
        for entity, s in batch.items():
            for v in s.values:
                self.rec.log(entity, self.rr.Scalars(v))
                self.counts[entity] += 1

    def _pose(
        self, step: int, t: int, xyz: np.ndarray, attitude: np.ndarray | None, body: bool
    ) -> None:
        """The `xyz` path as points, and (`body`) its pose (z-up world frame) as `world/body`."""
        rr = self.rr
        self._at(step, t)
        if body:
            rotation = None
            if attitude is not None and attitude.shape == (4,):
                w, x, y, z = (float(q) for q in attitude)
                rotation = rr.Quaternion(xyzw=[x, y, z, w])
            self.rec.log("world/body", rr.Transform3D(translation=xyz, quaternion=rotation))
            self.counts["world/body"] += 1
        self._path.append(np.asarray(xyz, dtype=np.float32))
        self.rec.log("world/path", rr.LineStrips3D([np.stack(self._path)], radii=PATH_RADIUS))

    def _draw_scene(self, scene: Scene) -> None:
        """Logs the world's shapes and cameras (static) and names its bodies.

        Only the first scene counts: a world's scene does not change during a run.
        """
        if self.scene is not None:
            return
        self.scene = scene
        self.body_names = list(scene.bodies)
        self.counts.update(log_scene(self.rec, self.rr, scene))

    def _bodies(self, step: int, t: int, xyz: np.ndarray, quat: np.ndarray) -> None:
        """One transform per body; rows the scene does not name are `body_<i>`."""
        n = xyz.shape[0]
        if self.scene is None:
            self.poses_without_scene += 1
        if len(self.body_names) != n:
            self.body_names = [f"body_{i}" for i in range(n)]
        self._at(step, t)
        self.counts.update(log_poses(self.rec, self.rr, self.body_names, xyz, quat))

    def add(self, topic: str, t: int, data: bytes, encoding: str = "msgpack") -> None:
        """One message (bytes as on the bus) received at `t` ns on `topic`."""
        rr = self.rr
        self.last_t = t
        if encoding == "json":
            self.text("logs/liveliness", 0, t, f"{topic}: {data.decode(errors='replace')}")
            return
        try:
            msg = decode(data)
        except MessageRejected as e:
            self.text("logs/recorder", 0, t, f"undecodable message on {topic}: {e}", "WARN")
            return
        self.run = self.run or msg.run
        k = msg.step
        batch: dict[str, _Series] = collections.defaultdict(_Series)
        if isinstance(msg, Reward):
            self._n_reward += 1
            self._reward_sum += msg.value
            self._recent.append(msg.value)
            batch["reward/value"].add(k, t, msg.value)
            batch["reward/mean"].add(k, t, self._reward_sum / self._n_reward)
            batch[f"reward/mean_{RECENT}"].add(k, t, sum(self._recent) / len(self._recent))
        elif isinstance(msg, Sensors):
            self._at(k, t)
            self.rec.log("sensors/values", rr.BarChart(msg.values))
            self.counts["sensors/values"] += 1
            if msg.basic.size:
                self.rec.log("sensors/basic", rr.BarChart(msg.basic))
        elif isinstance(msg, Action):
            self._at(k, t)
            self.rec.log("actions/values", rr.BarChart(msg.values))
            self.counts["actions/values"] += 1
        elif isinstance(msg, Observation | Command):
            root = "obs" if isinstance(msg, Observation) else "command"
            arrays = dict(msg.arrays)
            bodies = root == "obs" and BODY_XYZ in arrays and BODY_QUAT in arrays
            if bodies:
                self._bodies(k, t, arrays.pop(BODY_XYZ), arrays.pop(BODY_QUAT))
            if root == "obs" and arrays.get("xyz", np.zeros(0)).shape == (3,):
                self._pose(k, t, arrays["xyz"], arrays.get("attitude"), body=not bodies)
            for name, arr in arrays.items():
                if _is_image(arr):
                    self._at(k, t)
                    self.rec.log(f"{root}/{name}", rr.Image(arr))
                    self.counts[f"{root}/{name}"] += 1
                    self.images.add(f"{root}/{name}")
                elif arr.size == 1:
                    batch[f"{root}/{name}"].add(k, t, float(arr.ravel()[0]))
                elif arr.size <= MAX_SERIES_PER_ARRAY:
                    for j, x in enumerate(arr.ravel()):
                        batch[f"{root}/{name}/{j}"].add(k, t, float(x))
        elif isinstance(msg, Stats):
            if topic.endswith("/agent/internals"):
                _scalar_stats("agent", msg.values, batch, k, t)
            else:
                _scalar_stats(f"stats/{msg.sender}", msg.values, batch, k, t)
        elif isinstance(msg, WorldScene):
            self._draw_scene(msg.scene)
        elif isinstance(msg, Control):
            detail = f" ({msg.reason})" if msg.reason else ""
            extra = "" if msg.seed is None else f" seed={msg.seed} steps={msg.steps}"
            self.text("logs/control", k, t, f"{msg.sender}: {msg.kind}{extra}{detail}")
        if batch:
            self._scalars(k, t, batch)
        if self.live and len(self.counts) != self._known:  # a new entity: maybe a new view
            self._known = len(self.counts)
            self.send_layout()

    def finish(self) -> dict[str, int]:
        """Sends the collected scalar columns and flushes; returns rows per entity."""
        rr = self.rr
        for entity, s in self.series.items():
            self.rec.send_columns(
                entity,
                indexes=[
                    rr.TimeColumn("step", sequence=np.asarray(s.steps, dtype=np.int64)),
                    rr.TimeColumn(
                        "log_time", timestamp=np.asarray(s.times, dtype="datetime64[ns]")
                    ),
                ],
                columns=rr.Scalars.columns(scalars=np.asarray(s.values, dtype=np.float64)),
            )
            self.counts[entity] += len(s.values)
        self.series.clear()
        self.send_layout()
        self.rec.flush()
        return dict(sorted(self.counts.items()))


NO_SCENE = (
    "{where} has no becca.scene message before the bodies' poses (body_xyz, body_quat), "
    "as logs recorded before worlds published their scene: its {n} bodies are drawn as "
    "unnamed frames (body_0, ...) without their shapes"
)
"""What a conversion says of a log whose bodies come without the world's scene."""


def _feed(reader: LogReader, rec: Any, recording_id: str | None) -> dict[str, Any]:
    """Logs every message of the log `reader` walks into `rec`; returns what it wrote."""
    sink = RerunSink(rec)
    for m in reader.messages():
        sink.add(m.topic, m.log_time, m.data, m.encoding)
    if sink.poses_without_scene:
        missing = NO_SCENE.format(where=reader.path, n=len(sink.body_names))
        log.warning("%s", missing)
        sink.text("logs/recorder", 0, sink.last_t, missing, "WARN")
    gaps = reader.metadata_named("becca.gaps")
    if gaps and gaps.get("complete") == "false":
        sink.text(
            "logs/recorder",
            0,
            sink.last_t,
            f"the recorder saw {gaps.get('gap_count')} gaps, "
            f"{gaps.get('missing_messages')} messages missing",
            "WARN",
        )
    counts = sink.finish()
    reader.warn_if_damaged()
    return {"run": recording_id or sink.run, "entities": counts, "log_complete": reader.complete}


def to_rrd(path: Path, out: Path, recording_id: str | None = None) -> dict[str, Any]:
    """Converts the log at `path` into the Rerun recording `out`; returns what it wrote.

    Raises:
        LogError: `path` is not an MCAP log.
    """
    import rerun as rr

    path, out = Path(path), Path(out)
    reader = LogReader(path)  # fails on a non-MCAP file before `out` is created
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id or path.stem)
    rec.save(str(out))
    result = _feed(reader, rec, recording_id)
    rec.disconnect()
    return {"rrd": str(out), **result}


class ShownLog:
    """A log shown in a Rerun viewer; `close()` (or leaving `with`) stops serving it.

    Attributes:
        info: What to print: where the viewer is, and what was sent (entities, rows).
    """

    def __init__(self, rec: Any, served: ServedViewer | None, info: dict[str, Any]) -> None:
        self.rec, self.served, self.info = rec, served, info

    def close(self) -> None:
        """Disconnects the recording and stops the servers (idempotent)."""
        self.rec.disconnect()
        if self.served is not None:
            self.served.close()

    def __enter__(self) -> ShownLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def to_viewer(path: Path, served: ServedViewer | None = None) -> ShownLog:
    """Shows the log at `path` in a Rerun viewer: a spawned native one, or the web viewer `served`.

    The served viewer (started here) holds the recording for as long as the returned
    `ShownLog` is open: the caller keeps it open while people look.

    Raises:
        LogError: `path` is not an MCAP log.
        ViewerNotServed: the web viewer could not be started.
    """
    analytics_off()
    import rerun as rr

    path = Path(path)
    reader = LogReader(path)  # fails on a non-MCAP file before a viewer is started
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=path.stem)
    if served is not None:
        served.start()
        rec.connect_grpc(served.grpc_url)
        where = served.info()
    else:
        rec.spawn()
        where = {"viewer": "spawned"}
    try:
        info = {**where, **_feed(reader, rec, None)}
    except BaseException:
        rec.disconnect()
        if served is not None:
            served.close()
        raise
    return ShownLog(rec, served, info)
