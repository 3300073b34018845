"""`becca bench features`: what the feature creator learns from natural images and real speech.

The paper's non-reward tasks: the BECCA agent's feature creator (`agent_proc.feature_creator`,
with the agent's default parameters) is fed a stream of sensor vectors and builds a hierarchy
of features, and the features of each level are drawn back in the sensors' own space:

- `vision`: center-surround patches of photographs (`world_procs.features.vision`), each
  feature drawn as a small image (on minus off weights per superpixel);
- `audio`: mel-band frames of espeak-ng speech (`world_procs.features.audio`), each feature
  drawn as a spectrum (weight per band against frequency).

The feature creator runs with the agent's parameters except `FEATURE_PARAMS` (see there why).
The feeding loop is the agent's own (`agent_proc.agent.Agent.step`) without the actions and the
learner: inputs are `[sensors, previous step's created-feature activity]`, which is what lets
features of features form. A created feature is a unit vector over its group's inputs; its
projection onto the sensors expands every created-feature input into its own projection,
recursively, weighted by the feature's weights.

With `rrd`, the same pictures also go to a Rerun recording, one `rr.Image` per task and level
(`features/<task>/level_<k>`), for `rerun FILE.rrd` next to the runs' recordings.

This lives in `launch` because it is the one place that may import both a world's stream and the
agent (worlds never import the agent).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np

__all__ = [
    "BenchFeatures",
    "FEATURE_PARAMS",
    "FEATURE_TASKS",
    "SensorStream",
    "learn_features",
    "projections",
    "level_pictures",
    "log_rrd",
    "bench_features",
]

FEATURE_TASKS = ("vision", "audio")
"""The feature-learning tasks (no reward)."""
DEFAULT_STEPS = 20_000
"""Steps per task by default: enough for the default feature budget (128) to be spent."""
MAX_SHOWN = 48
"""Most features drawn per level (the first created)."""
FEATURE_PARAMS: dict[str, Any] = {"new_group_threshold": 0.2, "max_group_size": 8}
"""Overrides of the agent's defaults for these streams. Natural patches and speech frames are
far less redundant than a grid world's one-hot cells: the most co-active pairs of channels reach
a co-activity of about 0.28, under the paper's 0.3, so no group ever forms; 0.2 lets the most
co-active pairs group. Groups of at most 8 inputs (not 100) keep one group from swallowing
every channel and the whole feature budget, so the budget spreads over groups and levels."""


class SensorStream(Protocol):
    """An endless source of sensor vectors in [0, 1]."""

    n_sensors: int

    def next(self) -> np.ndarray:
        """The next sensor vector."""
        ...


def learn_features(stream: SensorStream, steps: int, **params: Any) -> Any:
    """Feeds `steps` vectors of `stream` to a fresh feature creator and returns it.

    Args:
        stream: The sensor source.
        steps: Vectors to feed.
        **params: Overrides of `agent_proc.AgentParams` fields, on top of `FEATURE_PARAMS`.
    """
    from agent_proc.feature_creator import FeatureCreator
    from agent_proc.params import AgentParams

    fc = FeatureCreator(stream.n_sensors, AgentParams(**{**FEATURE_PARAMS, **params}))
    x, f = np.zeros(fc.capacity), np.zeros(fc.capacity)
    nb = fc.n_base
    for _ in range(steps):
        x[:nb] = stream.next()
        n = fc.n_inputs
        x[nb:n] = f[nb:n]
        fc.step(x, f)
    return fc


def projections(fc: Any) -> tuple[np.ndarray, np.ndarray]:
    """Every created feature projected onto the sensors, and its level.

    Returns:
        (weights of shape (features, n_base), levels of shape (features,)).
    """
    fmap, nb = fc.feature_map, fc.n_base
    n = fmap.n_features
    out = np.zeros((n, nb))
    for k in range(n):  # features only build on earlier inputs, so one pass in order suffices
        w = fmap.weights[k, : nb + n]
        out[k] = w[:nb] + w[nb : nb + n] @ out
    return out, fc.grouper.level[nb : nb + n].copy()


def _mosaic(tiles: list[np.ndarray], ncols: int) -> np.ndarray:
    """Tiles (same shape) in a grid with one-pixel NaN gaps (drawn as background)."""
    h, w = tiles[0].shape
    nrows = math.ceil(len(tiles) / ncols)
    out = np.full((nrows * (h + 1) - 1, ncols * (w + 1) - 1), np.nan)
    for i, t in enumerate(tiles):
        r, c = divmod(i, ncols)
        out[r * (h + 1) : r * (h + 1) + h, c * (w + 1) : c * (w + 1) + w] = t
    return out


def level_pictures(task: str, weights: np.ndarray, levels: np.ndarray) -> dict[int, np.ndarray]:
    """Per level, the picture of its first `MAX_SHOWN` features that the PNG and the .rrd show.

    vision: a mosaic of the features in pixel space, each scaled to [-1, 1], NaN between tiles;
    audio: features along columns, bands along rows (lowest band last), each scaled to [0, 1].
    """
    pictures = {}
    for level in sorted(set(levels.tolist())):
        ids = np.flatnonzero(levels == level)[:MAX_SHOWN]
        if task == "vision":
            from world_procs.features.vision import to_pixels

            tiles = [to_pixels(w) for w in weights[ids]]
            pictures[level] = _mosaic([t / (np.abs(t).max() or 1.0) for t in tiles], 16)
        else:
            m = weights[ids]
            m = m / np.maximum(np.abs(m).max(axis=1, keepdims=True), 1e-12)
            pictures[level] = np.flipud(m.T)
    return pictures


CMAPS = {"vision": ("gray", -1.0, 1.0), "audio": ("magma", 0.0, 1.0)}
"""Colour map and value range of each task's pictures, in the PNG and the .rrd alike."""


def _plot(
    task: str, pictures: dict[int, np.ndarray], levels: np.ndarray, meta: dict, path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cmap, vmin, vmax = CMAPS[task]
    fig, axes = plt.subplots(
        max(1, len(pictures)), 1, figsize=(10, 2.6 * max(1, len(pictures))), squeeze=False
    )
    for ax, (level, picture) in zip(axes[:, 0], pictures.items(), strict=False):
        total = int((levels == level).sum())
        title = f"level {level}: {total} features"
        if total > MAX_SHOWN:
            title += f", first {MAX_SHOWN} shown"
        if task == "vision":
            ax.imshow(picture, cmap=cmap, vmin=vmin, vmax=vmax, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            title += " (center-surround weights in pixel space: light = on, dark = off)"
        else:
            from world_procs.features.audio import band_centres

            c = band_centres()
            ax.imshow(
                picture[::-1],
                aspect="auto",
                origin="lower",
                cmap=cmap,
                vmin=vmin,
                vmax=vmax,
                interpolation="nearest",
            )
            ticks = np.arange(0, len(c), 4)
            ax.set_yticks(ticks, [f"{c[i]:.0f}" for i in ticks], fontsize=7)
            ax.set_ylabel("band centre (Hz)")
            ax.set_xlabel("feature")
            title += " (weight per mel band)"
        ax.set_title(title, fontsize=10)
    if not pictures:
        axes[0, 0].text(0.5, 0.5, "no features created", ha="center", va="center")
        axes[0, 0].set_axis_off()
    fig.suptitle(
        f"BECCA {task}_features: {meta['features']} features after {meta['steps']:,} steps "
        f"({meta['source']})",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def to_rgb(task: str, picture: np.ndarray) -> np.ndarray:
    """A picture coloured as the PNG colours it: uint8 RGBA, the gaps between tiles transparent."""
    import matplotlib

    cmap, vmin, vmax = CMAPS[task]
    colour = matplotlib.colormaps[cmap].with_extremes(bad=(0.0, 0.0, 0.0, 0.0))
    rgba = colour(np.clip((picture - vmin) / (vmax - vmin), 0.0, 1.0))
    return (rgba * 255).round().astype(np.uint8)


def log_rrd(path: Path, pictures: dict[str, dict[int, np.ndarray]], steps: int) -> None:
    """Writes every task's pictures to the Rerun recording `path`: `features/<task>/level_<k>`.

    Each is an `rr.Image` at `step` = the steps fed, on the timeline the run logs use.
    """
    import rerun as rr

    from recorder.rerun_export import APPLICATION_ID

    path.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=path.stem)
    rec.save(str(path))
    rec.set_time("step", sequence=steps)
    for task, levels in pictures.items():
        for level, picture in levels.items():
            rec.log(f"features/{task}/level_{level}", rr.Image(to_rgb(task, picture)))
    rec.disconnect()


@dataclass
class BenchFeatures:
    """Features the feature creator learns from natural photos (vision) and speech (audio).

    Writes <task>_features.png under --out: the features per level, drawn in pixel or spectral
    space; with --rrd, the same pictures as images in a Rerun recording. See
    launch/bench/features.py.
    """

    task: tuple[Literal["vision", "audio"], ...] = ("vision", "audio")
    """Tasks to run."""
    steps: int = 20_000
    """Sensor vectors fed to the feature creator per task."""
    out: Path = Path("runs/features")
    """Folder for <task>_features.png."""
    rrd: Path | None = None
    """Also write the pictures, as images per task and level, to this Rerun recording."""

    def main(self) -> int:
        """Runs the tasks and writes the pictures; returns the exit code."""
        bench_features(self.task, self.steps, self.out, rrd=self.rrd)
        return 0


def bench_features(
    tasks: tuple[str, ...] = FEATURE_TASKS,
    steps: int = DEFAULT_STEPS,
    out: Path = Path("runs/features"),
    seed: int = 0,
    verbose: bool = True,
    rrd: Path | None = None,
) -> dict[str, dict[str, Any]]:
    """Runs each feature task and writes `<task>_features.png` under `out`.

    Args:
        tasks: Any of `FEATURE_TASKS`.
        steps: Sensor vectors fed per task.
        out: Folder for the pictures (created).
        seed: Seed of the vision task's wandering window.
        verbose: Print one line per task.
        rrd: Also write the pictures, per task and level, to this Rerun recording.

    Returns:
        Per task: steps, features, features and groups per level, png path, seconds.

    Raises:
        ValueError: For an unknown task or a non-positive step count.
        EspeakMissing: For the audio task without espeak-ng (with the install command).
    """
    unknown = [t for t in tasks if t not in FEATURE_TASKS]
    if unknown or steps < 1:
        raise ValueError(
            f"bench_features: tasks must be among {FEATURE_TASKS} and steps >= 1, "
            f"got tasks={tasks} steps={steps}"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    pictures: dict[str, dict[int, np.ndarray]] = {}
    for task in tasks:
        t0 = time.perf_counter()
        if task == "vision":
            from world_procs.features.vision import PHOTOS, PatchStream

            stream: SensorStream = PatchStream(seed)
            source = f"skimage.data photos: {', '.join(PHOTOS)}"
        else:
            from world_procs.features.audio import VOICES, FrameStream

            stream = FrameStream()
            source = f"espeak-ng speech, voices {', '.join(VOICES)}"
        fc = learn_features(stream, steps)
        weights, levels = projections(fc)
        stats = fc.stats()
        meta = {
            "steps": steps,
            "features": int(len(levels)),
            "source": source,
            **stats,
        }
        path = out / f"{task}_features.png"
        pictures[task] = level_pictures(task, weights, levels)
        _plot(task, pictures[task], levels, meta, path)
        meta["png"] = str(path)
        meta["wall_s"] = round(time.perf_counter() - t0, 2)
        results[task] = meta
        if verbose:
            print(
                f"{task}: {meta['features']} features after {steps:,} steps, per level "
                f"{stats['features_per_level']}; groups per level {stats['groups_per_level']}; "
                f"{meta['wall_s']:.1f} s; wrote {path}"
            )
    if rrd is not None:
        log_rrd(Path(rrd), pictures, steps)
        if verbose:
            print(f"wrote {rrd}: features/<task>/level_<k> as images")
    return results
