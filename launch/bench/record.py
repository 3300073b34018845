"""`becca bench record`: does the recorder keep everything at full loop rate, with a camera?

Runs of grid1d with the random agent, each its own set of processes on loopback: without the
recorder (the loop's own rate) and with it, alternated over a few rounds (the median of each
is given, and the recorded rate as a share of the loop's own: the target is at least 90%),
then the recorder with a 320×240 RGB 30 Hz camera-like process beside the loop. For each
recorded run it prints messages/s and MB/s kept, and what was lost: lockstep messages missing
from the log (steps × 5 expected), camera frames sent but not in the log, and the gaps the
recorder itself found.
"""

from __future__ import annotations

import collections
import json
import logging
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from schemas.keys import LOCKSTEP

__all__ = ["BenchRecord", "bench_record"]

log = logging.getLogger("bench")

RATE_TARGET = 0.9
"""With the recorder on, the loop should keep at least this share of its own rate."""


@dataclass
class BenchRecord:
    """Messages/s and MB/s the recorder keeps and loses at grid1d's loop rate, with a camera."""

    steps: int = 10_000
    """Steps of each run: `becca run`'s default, placement trial included."""
    fps: float = 30.0
    """Frame rate of the 320×240 RGB camera-like stream beside the loop (0: no camera run)."""
    keep: Path | None = None
    """Keep the logs in this folder (default: removed after)."""
    rounds: int = 3
    """Alternated pairs of runs without and with the recorder; the median of each is given."""

    def main(self) -> int:
        """Runs the three measurements and prints them; returns the exit code."""
        bench_record(self.steps, self.fps, self.keep, self.rounds)
        return 0


def _one(steps: int, out: Path | None, camera_fps: float, seed: int = 0) -> dict[str, Any]:
    from recorder.reader import LogReader

    from ..launchfile import ProcessSpec, default_spec
    from ..supervisor import Supervisor, SupervisorConfig

    spec = default_spec("grid1d", "random", steps, seed)
    if out is not None:
        spec.processes.append(ProcessSpec("recorder", "recorder.node", {"out": str(out)}))
    if camera_fps:
        spec.processes.append(ProcessSpec("camera", "launch.bench.camera", {"fps": camera_fps}))
    sup = Supervisor(spec, SupervisorConfig(progress=False, echo_logs=False))
    summary = sup.run()
    result: dict[str, Any] = {"steps": steps, "steps_per_s": summary["steps_per_s"]}
    if out is None:
        return result
    reader = LogReader(out)
    counts: collections.Counter[str] = collections.Counter()
    nbytes = 0
    first = last = None
    for m in reader.messages():
        counts[m.topic.split("/", 2)[2]] += 1
        nbytes += len(m.data)
        first = m.log_time if first is None else first
        last = m.log_time
    duration = max((last or 0) - (first or 0), 1) / 1e9
    kept = sum(counts.values())
    lost_loop = sum(max(0, steps - counts[s]) for s in LOCKSTEP)
    gaps = reader.metadata_named("becca.gaps") or {}
    result |= {
        "complete": reader.complete,
        "duration_s": round(duration, 3),
        "kept_messages": kept,
        "kept_bytes": nbytes,
        "messages_per_s": round(kept / duration, 1),
        "mb_per_s": round(nbytes / duration / 1e6, 2),
        "lost_lockstep": lost_loop,
        "recorder_gaps": int(gaps.get("gap_count", -1)),
        "recorder_missing": int(gaps.get("missing_messages", -1)),
        "file_bytes": out.stat().st_size,
    }
    if camera_fps:
        sent = sup.final_stats.get("camera", {}).get("frames_sent")
        result |= {
            "camera_sent": sent,
            "camera_kept": counts["camera/image"],
            "camera_lost": None if sent is None else sent - counts["camera/image"],
        }
    return result


def bench_record(
    steps: int = 10_000, fps: float = 30.0, keep: Path | None = None, rounds: int = 3
) -> dict[str, Any]:
    """Runs the measurements and prints them; returns the numbers.

    Args:
        steps: Steps of each run.
        rounds: Alternated pairs of runs without and with the recorder (the median is given).
        fps: Camera frame rate of the third run (0: no camera run).
        keep: Folder to keep the logs in (default: a temporary one, removed after).
    """
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(keep) if keep is not None else Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        t0 = time.monotonic()
        bare, recorded = [], []
        for _ in range(rounds):  # alternated, so a change in the machine's load hits both
            bare.append(_one(steps, None, 0.0))
            recorded.append(_one(steps, folder / f"loop_{len(recorded)}.mcap", 0.0))
        results: dict[str, Any] = {
            "no_recorder": _median(bare),
            "recorder": _median(recorded),
        }
        if fps:
            results["recorder_camera"] = _one(steps, folder / "loop_camera.mcap", fps)
        results["wall_s"] = round(time.monotonic() - t0, 1)
    for name, r in results.items():
        if not isinstance(r, dict):
            continue
        line = f"{name:<16} {r['steps_per_s']:>8.0f} steps/s"
        if "kept_messages" in r:
            line += (
                f"  kept {r['messages_per_s']:>8.0f} msg/s {r['mb_per_s']:>6.2f} MB/s"
                f"  lost {r['lost_lockstep']} lockstep, recorder gaps {r['recorder_gaps']}"
            )
        if "camera_sent" in r:
            line += f"  camera {r['camera_kept']}/{r['camera_sent']} frames kept"
        print(line)
    ratio = results["recorder"]["steps_per_s"] / results["no_recorder"]["steps_per_s"]
    every = results["recorder"]["lost_lockstep"] == 0 and results["recorder"]["complete"]
    results["recorded_rate_ratio"] = round(ratio, 3)
    print(
        f"with the recorder the loop runs at {100 * ratio:.0f}% of its own rate (median of "
        f"{rounds} alternated pairs; target ≥ {100 * RATE_TARGET:.0f}%: "
        f"{'met' if ratio >= RATE_TARGET else 'NOT met'}); every step in the log: "
        f"{'yes' if every else 'NO'}"
    )
    print(json.dumps(results))
    return results


def _median(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The run with the median steps/s (its own numbers, whole)."""
    return sorted(runs, key=lambda r: r["steps_per_s"])[len(runs) // 2]
