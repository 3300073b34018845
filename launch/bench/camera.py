"""A camera-like process for `becca bench record`: W×H RGB frames at a fixed rate, reliably.

It publishes `becca.observation` messages with one uint8 array `image` (H×W×3) on
`becca/<run>/camera/image` from `start` until `stop`, and reports the frames it sent in its
stats, so the benchmark can compare what was sent with what the recorder kept.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
import tyro

from runtime.node import Node, NodeConfig, configure_logging
from schemas.messages import Control, Observation


@dataclass
class CameraConfig(NodeConfig):
    """Synthetic camera of the recorder benchmark."""

    width: int = 320
    """Frame width in pixels."""
    height: int = 240
    """Frame height in pixels."""
    fps: float = 30.0
    """Frames per second."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m launch.bench.camera`."""
    cfg = tyro.cli(CameraConfig, args=argv)
    configure_logging("camera", cfg.log_level)
    rng = np.random.default_rng(0)
    frames = [
        rng.integers(0, 256, (cfg.height, cfg.width, 3), dtype=np.uint8) for _ in range(4)
    ]  # noise: a worst case for compression
    with Node("camera", cfg) as node:
        out = node.publisher(node.keys.stream("camera", "image"))
        state = {"started": False, "sent": 0, "next": 0.0}
        node.extra_stats = lambda: {"frames_sent": state["sent"]}

        def on_control(msg: Control) -> None:
            if msg.kind == "start":
                state["started"] = True

        def tick() -> None:
            now = time.monotonic()
            if not state["started"] or now < state["next"]:
                return
            state["next"] = max(state["next"] + 1.0 / cfg.fps, now - 1.0 / cfg.fps)
            k = state["sent"]
            out.send(Observation, k, arrays={"image": frames[k % len(frames)]})
            state["sent"] = k + 1
            node.last_step = k

        node.follow_control(on_control)
        node.announce()
        return node.run_forever(tick, period_s=min(0.005, 0.25 / cfg.fps))


if __name__ == "__main__":
    sys.exit(main())
