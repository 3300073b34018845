"""The layout every becca recording is sent with: what a person wants to see first.

Without one, Rerun lays out every entity as its own small panel (about 80 for a MuJoCo run):
recorder bytes and pids beside the reward, the robot's 3D view a thumbnail. This layout has
three tabs:

- **Run**: the robot's 3D view (or the camera frame, or for a lattice world the observation
  series) large on the left; on the right the reward (value, running mean, mean of the last
  100), the agent's internals over steps, and sensors and actions as bar charts.
- **World**: the observation and command series.
- **Processes**: each process's stats (pids left out: they are not a curve) and the text logs.

It is built from what the recording holds (`Contents`), so a view is never empty: the live
view sends it again when a new kind of entity appears (the first camera frame, a new process).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Contents", "layout"]

MAIN_SHARE = 3.0
"""Width of the main (robot or camera) view against the 2 of the reward/agent column."""
SIDE_SHARE = 2.0
STATS_LEFT_OUT = ("pid", "final")
"""Process stats that are not curves worth a look: a pid, the end-of-run flag."""


@dataclass(frozen=True)
class Contents:
    """What a recording holds, as far as the layout cares."""

    world: bool = False
    """Bodies or a pose under `world/` (a 3D view)."""
    images: tuple[str, ...] = ()
    """Image entities (camera frames), e.g. `obs/image`."""
    agent: bool = False
    """The agent's internals under `agent/`."""
    processes: tuple[str, ...] = ()
    """Processes with stats under `stats/<process>`."""
    obs: bool = False
    """Observation series under `obs/`."""
    command: bool = False
    """Command series under `command/`."""

    @classmethod
    def of(cls, entities: set[str], images: set[str]) -> Contents:
        """The contents of a recording with these entity paths (no leading slash)."""
        series = entities - images
        return cls(
            world=any(e.startswith("world/") for e in entities),
            images=tuple(sorted(images)),
            agent=any(e.startswith("agent/") for e in entities),
            processes=tuple(sorted({e.split("/")[1] for e in entities if e.startswith("stats/")})),
            obs=any(e.startswith("obs/") for e in series),
            command=any(e.startswith("command/") for e in series),
        )


def _main_view(rrb: Any, c: Contents) -> Any:
    """The large view: the robot in 3D, its camera, both in halves, or the observation series."""
    camera = [rrb.Spatial2DView(origin=img, name=f"Camera ({img})") for img in c.images]
    if c.world:
        robot = rrb.Spatial3DView(origin="world", name="Robot")
        return (
            rrb.Vertical(robot, *camera, row_shares=[1.0] * (1 + len(camera))) if camera else robot
        )
    if camera:
        return camera[0] if len(camera) == 1 else rrb.Vertical(*camera)
    return rrb.TimeSeriesView(origin="obs", name="Observation")


def _side(rrb: Any, c: Contents) -> Any:
    views = [rrb.TimeSeriesView(origin="reward", name="Reward: value, mean, mean of last 100")]
    if c.agent:
        views.append(rrb.TimeSeriesView(origin="agent", name="Agent internals"))
    views.append(
        rrb.Horizontal(
            rrb.BarChartView(origin="sensors/values", name="Sensors"),
            rrb.BarChartView(origin="actions/values", name="Actions"),
        )
    )
    return rrb.Vertical(*views)


def _processes(rrb: Any, c: Contents) -> Any:
    left_out = [f"- $origin/{s}" for s in STATS_LEFT_OUT]
    views = [
        rrb.TimeSeriesView(
            origin=f"stats/{p}", contents=["+ $origin/**", *left_out], name=f"{p} process"
        )
        for p in c.processes
    ]
    views.append(rrb.TextLogView(origin="logs", name="Logs"))
    return rrb.Grid(*views, name="Processes")


def layout(c: Contents) -> Any:
    """The blueprint (`rerun.blueprint.Blueprint`) for a recording with contents `c`."""
    import rerun.blueprint as rrb

    run = rrb.Horizontal(
        _main_view(rrb, c), _side(rrb, c), column_shares=[MAIN_SHARE, SIDE_SHARE], name="Run"
    )
    world = [
        rrb.TimeSeriesView(origin=root, name=title)
        for root, title, present in (
            ("obs", "Observation", c.obs),
            ("command", "Command", c.command),
        )
        if present
    ]
    tabs = [run]
    if world:
        tabs.append(rrb.Vertical(*world, name="World"))
    tabs.append(_processes(rrb, c))
    return rrb.Blueprint(
        rrb.Tabs(*tabs, active_tab=0),
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(timeline="step", state="collapsed"),
        auto_views=False,
    )
