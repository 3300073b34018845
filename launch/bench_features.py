"""`becca bench features`: what the feature creator learns from natural images and real speech.

The paper's non-reward tasks: the BECCA agent's feature creator (`agent_proc.feature_creator`,
with the agent's default parameters) is fed a stream of sensor vectors and builds a hierarchy
of features, and the features of each level are drawn back in the sensors' own space:

- `vision`: center-surround patches of photographs (`world_procs.vision_features`), each
  feature drawn as a small image (on minus off weights per superpixel);
- `audio`: mel-band frames of espeak-ng speech (`world_procs.audio_features`), each feature
  drawn as a spectrum (weight per band against frequency).

The feature creator runs with the agent's parameters except `FEATURE_PARAMS` (see there why).
The feeding loop is the agent's own (`agent_proc.agent.Agent.step`) without the actions and the
learner: inputs are `[sensors, previous step's created-feature activity]`, which is what lets
features of features form. A created feature is a unit vector over its group's inputs; its
projection onto the sensors expands every created-feature input into its own projection,
recursively, weighted by the feature's weights.

This lives in `launch` because it is the one place that may import both a world's stream and the
agent (worlds never import the agent).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np

__all__ = [
    "FEATURE_PARAMS",
    "FEATURE_TASKS",
    "SensorStream",
    "learn_features",
    "projections",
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


def _plot(task: str, weights: np.ndarray, levels: np.ndarray, meta: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shown = [k for k in sorted(set(levels.tolist()))]
    fig, axes = plt.subplots(
        max(1, len(shown)), 1, figsize=(10, 2.6 * max(1, len(shown))), squeeze=False
    )
    for ax, level in zip(axes[:, 0], shown, strict=False):
        ids = np.flatnonzero(levels == level)[:MAX_SHOWN]
        title = f"level {level}: {int((levels == level).sum())} features"
        if len(ids) < int((levels == level).sum()):
            title += f", first {len(ids)} shown"
        if task == "vision":
            from world_procs.vision_features import to_pixels

            tiles = [to_pixels(w) for w in weights[ids]]
            tiles = [t / (np.abs(t).max() or 1.0) for t in tiles]
            ax.imshow(_mosaic(tiles, 16), cmap="gray", vmin=-1, vmax=1, interpolation="nearest")
            ax.set_xticks([])
            ax.set_yticks([])
            title += " (center-surround weights in pixel space: light = on, dark = off)"
        else:
            from world_procs.audio_features import band_centres

            m = weights[ids]
            m = m / np.maximum(np.abs(m).max(axis=1, keepdims=True), 1e-12)
            c = band_centres()
            ax.imshow(
                m.T,
                aspect="auto",
                origin="lower",
                cmap="magma",
                vmin=0,
                vmax=1,
                interpolation="nearest",
            )
            ticks = np.arange(0, len(c), 4)
            ax.set_yticks(ticks, [f"{c[i]:.0f}" for i in ticks], fontsize=7)
            ax.set_ylabel("band centre (Hz)")
            ax.set_xlabel("feature")
            title += " (weight per mel band)"
        ax.set_title(title, fontsize=10)
    if not shown:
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


def bench_features(
    tasks: tuple[str, ...] = FEATURE_TASKS,
    steps: int = DEFAULT_STEPS,
    out: Path = Path("runs/features"),
    seed: int = 0,
    verbose: bool = True,
) -> dict[str, dict[str, Any]]:
    """Runs each feature task and writes `<task>_features.png` under `out`.

    Args:
        tasks: Any of `FEATURE_TASKS`.
        steps: Sensor vectors fed per task.
        out: Folder for the pictures (created).
        seed: Seed of the vision task's wandering window.
        verbose: Print one line per task.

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
    for task in tasks:
        t0 = time.perf_counter()
        if task == "vision":
            from world_procs.vision_features import PHOTOS, PatchStream

            stream: SensorStream = PatchStream(seed)
            source = f"skimage.data photos: {', '.join(PHOTOS)}"
        else:
            from world_procs.audio_features import VOICES, FrameStream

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
        _plot(task, weights, levels, meta, path)
        meta["png"] = str(path)
        meta["wall_s"] = round(time.perf_counter() - t0, 2)
        results[task] = meta
        if verbose:
            print(
                f"{task}: {meta['features']} features after {steps:,} steps, per level "
                f"{stats['features_per_level']}; groups per level {stats['groups_per_level']}; "
                f"{meta['wall_s']:.1f} s; wrote {path}"
            )
    return results
