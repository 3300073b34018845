"""Live Rerun process: the same views as `becca replay --rrd`, streamed during a run.

It subscribes to `becca/<run>/**` and the liveliness tokens like the recorder (Zenoh's thread
only queues the bytes, a worker thread logs them, and reports how far it has got to the world,
which keeps the loop within a window of steps of it) and sends them to a Rerun viewer: a spawned
one (the default), the web viewer served from this machine (`--serve`: loopback unless
`--web-host` names another interface; its URL is logged), one at `--connect URL`, or a `.rrd`
file (`--save`). The robot's shapes come from the world's scene (`becca.scene`), received with
the rest or, for a viewer started after the world published it, asked for once; the viewer
builds no world. Every recording carries our layout (`recorder.rerun_blueprint`), and Rerun's
analytics are off (`recorder.rerun_serve.rerun_env`). It stops on the run's `stop` control, or
SIGINT/SIGTERM; a served viewer stops with it.
"""

from __future__ import annotations

import logging
import queue
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tyro
import zenoh

from runtime.batch import unpack
from runtime.gate import ProgressReport
from runtime.latched import fetch_latched
from runtime.node import Node, NodeConfig, configure_logging
from runtime.threadstate import keep_thread_state

from .envelope import peek
from .rerun_export import APPLICATION_ID, NO_SCENE, RerunSink
from .rerun_serve import (
    DEFAULT_HOST,
    DEFAULT_WEB_PORT,
    ServedViewer,
    ViewerNotServed,
    analytics_off,
)

_STOP = object()


@dataclass
class RerunNodeConfig(NodeConfig):
    """Live Rerun viewer feed of a run."""

    connect: str | None = None
    """Send to the viewer at this URL (e.g. rerun+http://127.0.0.1:9876/proxy), not a new one."""
    save: Path | None = None
    """Write a .rrd file instead of streaming to a viewer."""
    serve: bool = False
    """Serve the run in the Rerun web viewer on --web-port (for machines without a display)."""
    web_port: int = DEFAULT_WEB_PORT
    """Port of the served web viewer's page."""
    grpc_port: int = 0
    """Port of the served recording's gRPC server (0: any free one)."""
    web_host: str = DEFAULT_HOST
    """Interface the served viewer binds; any other than loopback lets other machines watch."""


def main(argv: list[str] | None = None) -> int:
    """Entry point of `python -m recorder.rerun_node`."""
    cfg = tyro.cli(RerunNodeConfig, args=argv)
    configure_logging("rerun", cfg.log_level)
    analytics_off()  # before the SDK starts anything, and for the viewer it spawns
    import rerun as rr

    served = None
    if cfg.serve:
        try:
            served = ServedViewer(cfg.web_host, cfg.web_port, cfg.grpc_port).start()
        except ViewerNotServed as e:
            logging.getLogger("rerun").error("%s", e)
            return 2
    with Node("rerun", cfg) as node:
        rec = rr.RecordingStream(APPLICATION_ID, recording_id=node.keys.run)
        if cfg.save is not None:
            rec.save(str(cfg.save))
        elif cfg.connect is not None:
            rec.connect_grpc(cfg.connect)
        elif served is not None:
            rec.connect_grpc(served.grpc_url)
            node.log.info("the run is live at %s (until it ends)", served.web_url)
        else:
            rec.spawn()
        sink = RerunSink(rec, live=True)
        q: queue.SimpleQueue[Any] = queue.SimpleQueue()
        control, obs, prefix = node.keys.control, node.keys.obs, node.keys.prefix
        stop_at: list[float] = []
        progress = ProgressReport(node.session, node.keys, node.name)

        def work() -> None:
            while (item := q.get()) is not _STOP:
                key, data, t = item
                if isinstance(data, bool):
                    sink.text("logs/liveliness", 0, t, f"{key}: {'up' if data else 'gone'}")
                    continue
                sink.add(key, t, data)
                if key == obs and (env := peek(data)) is not None:
                    progress.took(env.step)
                elif key == control:
                    env = peek(data)
                    if env and isinstance(env.body, dict) and env.body.get("kind") == "stop":
                        stop_at.append(time.monotonic())
                if q.empty():
                    progress.flush()  # the loop may be waiting for exactly this report

        worker = threading.Thread(target=work, name="rerun", daemon=True)
        worker.start()

        def on_put(sample: zenoh.Sample) -> None:
            keep_thread_state()
            q.put((str(sample.key_expr), sample.payload.to_bytes(), time.time_ns()))

        def on_alive(sample: zenoh.Sample) -> None:
            keep_thread_state()
            q.put((str(sample.key_expr), sample.kind == zenoh.SampleKind.PUT, time.time_ns()))

        def on_batch(sample: zenoh.Sample) -> None:  # a process's lockstep messages
            keep_thread_state()
            blob, now = sample.payload.to_bytes(), time.time_ns()
            items = unpack(blob, prefix)
            for key, data in items if items is not None else [(str(sample.key_expr), blob)]:
                q.put((key, data, now))

        def on_last(sample: zenoh.Sample) -> None:  # a predecessor's last message, handed over
            keep_thread_state()
            key = node.keys.of_last(str(sample.key_expr))
            q.put((key, sample.payload.to_bytes(), time.time_ns()))

        # All on Zenoh's thread: liveliness changes stay in order among the samples.
        cb = zenoh.handlers.Callback(on_put, indirect=False)
        last = zenoh.handlers.Callback(on_last, indirect=False)
        alive = zenoh.handlers.Callback(on_alive, indirect=False)
        subs = [
            node.session.declare_subscriber(f"{node.keys.prefix}/**", cb),
            node.session.declare_subscriber(node.keys.all_last, last),
            node.session.declare_subscriber(
                node.keys.all_batch, zenoh.handlers.Callback(on_batch, indirect=False)
            ),
            node.session.liveliness().declare_subscriber(node.keys.all_alive, alive, history=True),
        ]
        fetch_latched(
            node.session, node.keys.scene, lambda key, data: q.put((key, data, time.time_ns()))
        )
        node.announce()

        def tick() -> None:
            if stop_at and time.monotonic() - stop_at[0] > 0.5:  # the others' final stats
                node.stopping.set()

        try:
            code = node.run_forever(tick)
        finally:
            for sub in subs:
                sub.undeclare()
            q.put(_STOP)
            worker.join()
            if sink.poses_without_scene:
                node.log.warning("%s", NO_SCENE.format(where="the run", n=len(sink.body_names)))
            counts = sink.finish()
            rec.disconnect()
            node.log.info("sent %d rows to Rerun", sum(counts.values()))
            if served is not None:
                served.close()
    return code


if __name__ == "__main__":
    sys.exit(main())
