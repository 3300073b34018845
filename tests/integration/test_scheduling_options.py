"""`becca run --cpus` pins every process, and the recorder runs at a lower priority than the loop.

Both are read back from the run's own log: every process's stats say which CPUs it may run on
and at what nice value.
"""

from __future__ import annotations

import json
import os

import msgpack
import pytest
from becca_procs import becca_ok

from recorder.reader import LogReader

pytestmark = pytest.mark.skipif(
    not hasattr(os, "sched_setaffinity"), reason="pinning needs Linux's sched_setaffinity"
)


def last_stats(log) -> dict[str, dict]:
    """Each process's last stats in the log (the recorder's own final ones come after it)."""
    out = {}
    for m in LogReader(log).messages():
        if m.topic.endswith("/stats"):
            msg = msgpack.unpackb(m.data)
            out[msg["sender"]] = msg["body"]["values"]
    return out


def test_cpus_pins_every_process_and_the_recorder_runs_below_the_loop(tmp_path):
    cpu = min(os.sched_getaffinity(0))
    log = tmp_path / "run.mcap"
    r = becca_ok(
        "run", "grid1d", "--agent", "random", "--steps", "200", "--cpus", str(cpu),
        "--record", str(log), "--json", "--no-progress",
    )  # fmt: skip
    assert json.loads(r.stdout.strip().splitlines()[-1])["rewards_received"] == 200
    stats = last_stats(log)
    assert {"world", "preprocess", "reward", "agent", "recorder"} <= stats.keys()
    for name, values in stats.items():
        assert values["cpus"] == [cpu], name
    assert stats["recorder"]["nice"] == os.nice(0) + 10
    assert {stats[n]["nice"] for n in ("world", "preprocess", "reward", "agent")} == {os.nice(0)}


def test_a_cpu_this_machine_does_not_offer_is_refused_before_anything_starts():
    import subprocess

    from becca_procs import BECCA, ROOT

    bad = max(os.sched_getaffinity(0)) + 1
    r = subprocess.run(
        [*BECCA, "run", "--cpus", str(bad), "--steps", "10"], cwd=ROOT, capture_output=True,
        text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode != 0 and f"--cpus [{bad}]" in r.stderr and "only CPUs" in r.stderr
    assert "ready on" not in r.stderr


def run_json(*args: str) -> dict:
    r = becca_ok("run", "grid1d", "--agent", "random", "--json", "--no-progress", *args)
    return json.loads(r.stdout.strip().splitlines()[-1])


def wakeups_per_step(summary: dict) -> float:
    return sum(t["wakeups"] for t in summary["timing"].values()) / summary["steps"]


def test_one_zenoh_thread_runs_the_same_steps_with_a_fraction_of_the_wakeups():
    default = run_json("--steps", "400", "--seed", "3")
    lean = run_json("--steps", "400", "--seed", "3", "--one-zenoh-thread")
    assert lean["reward_digest"] == default["reward_digest"]
    assert lean["rewards_received"] == 400
    assert wakeups_per_step(lean) < 0.5 * wakeups_per_step(default)


def test_one_zenoh_thread_is_refused_beside_a_reader_that_may_lag(tmp_path):
    import subprocess

    from becca_procs import BECCA, ROOT

    r = subprocess.run(
        [*BECCA, "run", "--one-zenoh-thread", "--record", str(tmp_path / "x.mcap"), "--steps", "10"],
        cwd=ROOT, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert r.returncode != 0 and "--one-zenoh-thread: not with recorder" in r.stderr
    assert "ready on" not in r.stderr and not (tmp_path / "x.mcap").exists()
