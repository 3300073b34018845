"""A Zenoh thread keeps its Python thread state from one callback to the next.

Thread-local data lives in the thread state, so it shows whether the state survived: without
`keep_thread_state` each callback on Zenoh's thread starts with a fresh state (and CPython
maps and unmaps a new frame stack for it); with it the thread's counter keeps counting.
Zenoh's threads are shared by every session of a process, so each case runs in a fresh one.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from pathlib import Path

import zenoh

from runtime.threadstate import keep_thread_state
from runtime.zenoh_config import ZenohSettings, build_config, free_port

MESSAGES = 20


def counts_per_callback(keep: bool) -> list[int]:
    """The thread-local count each callback on a receiving session's thread saw."""
    port = free_port()
    sender_cfg = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    receiver_cfg = ZenohSettings(connect=(f"tcp/127.0.0.1:{port}",), multicast=False)
    local = threading.local()
    seen: list[int] = []
    done = threading.Event()

    def on_sample(_sample: zenoh.Sample) -> None:
        if keep:
            keep_thread_state()
        local.count = getattr(local, "count", 0) + 1
        seen.append(local.count)
        if len(seen) == MESSAGES:
            done.set()

    with (
        zenoh.open(build_config(sender_cfg)) as sender,
        zenoh.open(build_config(receiver_cfg)) as rx,
    ):
        sub = rx.declare_subscriber("test/ts", zenoh.handlers.Callback(on_sample, indirect=False))
        pub = sender.declare_publisher("test/ts", congestion_control=zenoh.CongestionControl.BLOCK)
        deadline = time.monotonic() + 10
        while not pub.matching_status.matching and time.monotonic() < deadline:
            time.sleep(0.01)
        for _ in range(MESSAGES):
            pub.put(b"x")
        assert done.wait(10), f"only {len(seen)} of {MESSAGES} samples arrived"
        sub.undeclare()
    return seen


def in_a_fresh_process(keep: bool) -> list[int]:
    code = (
        f"import json, sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        f"from test_threadstate import counts_per_callback; "
        f"print(json.dumps(counts_per_callback({keep})))"
    )
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=root, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_without_it_every_callback_gets_a_fresh_thread_state():
    assert in_a_fresh_process(keep=False) == [1] * MESSAGES


def test_with_it_the_thread_state_lives_on():
    seen = in_a_fresh_process(keep=True)
    assert max(seen) > MESSAGES // 2  # one or two receiving threads, each counting on
