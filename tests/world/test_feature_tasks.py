"""vision_features and audio_features: a short run creates features and draws them in a PNG."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from launch.bench.features import bench_features, projections
from world_procs.features.audio import N_BANDS, EspeakMissing, spectral_frames
from world_procs.features.vision import N_ACTIVE, PatchStream, load_photos, to_pixels

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
STEPS = 8_000
"""Enough for the first features of both streams (they appear after about 5,000 and 6,400)."""
needs_espeak = pytest.mark.skipif(
    shutil.which("espeak-ng") is None,
    reason="espeak-ng is not installed (Debian package espeak-ng: apt-get install -y espeak-ng)",
)


def test_photos_come_from_the_installed_package():
    photos = load_photos()
    assert len(photos) == 4 and all(p.ndim == 2 and 0 <= p.min() < p.max() <= 1 for p in photos)


def test_patches_are_binned_center_surround_sensors():
    stream = PatchStream(seed=1)
    x = np.array([stream.next() for _ in range(200)])
    assert x.shape == (200, 50) and set(np.unique(x)) <= {0.0, 1.0}
    assert (x.sum(axis=1) <= N_ACTIVE).all() and x.sum(axis=1).mean() > N_ACTIVE / 2
    again = PatchStream(seed=1)
    np.testing.assert_array_equal(x[:20], [again.next() for _ in range(20)])  # seeded
    on = np.zeros(50)
    on[12] = 1.0  # the centre superpixel's on channel
    assert to_pixels(on)[4:6, 4:6].min() == 1.0 and to_pixels(on).sum() == 4.0


def test_spectral_frames_are_unit_range_bands_and_silence_is_zero():
    rate = 22050
    t = np.arange(rate // 2) / rate
    tone = np.concatenate([0.5 * np.sin(2 * np.pi * 1000.0 * t), np.zeros(rate // 4)])
    frames = spectral_frames(tone, rate)
    assert frames.shape[1] == N_BANDS and frames.min() >= 0.0 and frames.max() == 1.0
    assert np.all(frames[-5:] == 0.0)  # the silent tail
    assert frames[10].max() == 1.0 and (frames[10] == 0.0).sum() > N_BANDS // 2  # one band loud


def test_vision_run_writes_a_png_and_the_rrd_and_creates_features(tmp_path):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "features.rrd"
    result = bench_features(("vision",), steps=STEPS, out=tmp_path, verbose=False, rrd=rrd)
    result = result["vision"]
    assert result["features"] >= 1 and sum(result["features_per_level"]) == result["features"]
    assert Path(result["png"]).read_bytes()[:8] == PNG_MAGIC
    images = {}
    for chunk in RrdReader(rrd).stream():
        columns = chunk.to_record_batch().schema.names
        if any("Image:buffer" in c for c in columns):
            images[chunk.entity_path] = chunk.timeline_names
    levels = [k for k, n in enumerate(result["features_per_level"], 1) if n]
    assert set(images) == {f"/features/vision/level_{k}" for k in levels}
    assert all("step" in timelines for timelines in images.values())


@needs_espeak
def test_audio_run_writes_a_png_and_creates_features(tmp_path):
    result = bench_features(("audio",), steps=STEPS, out=tmp_path, verbose=False)["audio"]
    assert result["features"] >= 1
    assert (tmp_path / "audio_features.png").read_bytes()[:8] == PNG_MAGIC


def test_projections_expand_features_of_features():
    from launch.bench.features import learn_features

    class Alternating:  # two patterns in turn: level-2 features group level-1 ones over time
        n_sensors = 4

        def __init__(self):
            self.k = 0

        def next(self):
            self.k += 1
            return np.array([1.0, 1.0, 0.0, 0.0]) if self.k % 2 else np.array([0, 0, 1.0, 1.0])

    fc = learn_features(Alternating(), 3000)
    weights, levels = projections(fc)
    assert len(levels) >= 1 and weights.shape == (len(levels), 4)
    assert (weights >= 0).all() and np.all(weights.sum(axis=1) > 0)


def test_missing_espeak_is_a_clear_error(monkeypatch):
    import world_procs.features.audio as af

    monkeypatch.setattr(af.shutil, "which", lambda name: None)
    with pytest.raises(EspeakMissing, match="apt-get install -y espeak-ng"):
        af.speech()


def test_cli_bench_features_runs(tmp_path):
    script = Path(sys.executable).with_name("becca")
    cmd = (
        [str(script)]
        if script.is_file()
        else [sys.executable, "-c", "from launch.cli import main; main()"]
    )
    r = subprocess.run(
        [*cmd, "bench", "features", "--task", "vision", "--steps", "300", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
        stdin=subprocess.DEVNULL,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert "vision:" in r.stdout and (tmp_path / "vision_features.png").is_file()
