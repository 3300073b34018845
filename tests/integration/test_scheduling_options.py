"""The loop's scheduling: by default every process of the loop runs Zenoh on one thread and the
loop shares one CPU where the launcher measures that faster; `--no-pin` leaves the placement to
the OS; `--cpus` pins every process, and the recorder runs at a lower priority than the loop.

Each is read back from the run itself: every process's stats say which CPUs it may run on, at
what nice value, and how many Zenoh threads it runs.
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


def run_json(*args: str, env: dict[str, str] | None = None) -> dict:
    r = becca_ok("run", "grid1d", "--agent", "random", "--json", "--no-progress", *args, env=env)
    return json.loads(r.stdout.strip().splitlines()[-1])


def wakeups_per_step(summary: dict) -> float:
    return sum(t["wakeups"] for t in summary["timing"].values()) / summary["steps"]


def test_the_default_is_the_fast_path_one_zenoh_thread_each_on_the_placement_it_timed(
    tmp_path,
):
    from launch.placement import MEASURE_FROM_STEPS

    log = tmp_path / "run.mcap"
    leases = tmp_path / "leases"  # its own CPU leases: a concurrent test's run holds none of them
    leases.mkdir()
    steps = MEASURE_FROM_STEPS
    r = becca_ok(
        "run", "grid1d", "--agent", "random", "--steps", str(steps), "--record", str(log),
        "--json", "--no-progress", env={"TMPDIR": str(leases)},
    )  # fmt: skip
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["rewards_received"] == steps
    stats = last_stats(log)
    loop = ("world", "preprocess", "reward", "agent")
    assert all(stats[n]["zenoh_threads"].keys() == {"app"} for n in loop), stats  # one pool
    assert "tx" in stats["recorder"]["zenoh_threads"]  # a reader's put may wait: tx drains it
    placement = summary["placement"]
    timed = placement["measured"]
    assert timed is not None, r.stderr[-3000:]  # the trial ran, in the run's first seconds
    assert timed["pinned_steps_per_s"] > 0 and timed["free_steps_per_s"] > 0
    assert f"the loop ran {timed['pinned_steps_per_s']:,.0f} steps/s on one CPU" in r.stderr
    cpus = {tuple(stats[n]["cpus"]) for n in loop}  # as each process ended
    if placement["loop_cpu"] is not None:  # pinning timed faster: the loop shares one CPU
        assert timed["pinned_steps_per_s"] > timed["free_steps_per_s"]
        assert cpus == {(placement["loop_cpu"],)}
        assert f"the launcher keeps it on CPU {placement['loop_cpu']}" in r.stderr
        if len(os.sched_getaffinity(0)) > 1:
            assert placement["loop_cpu"] not in stats["recorder"]["cpus"]  # off the loop's CPU
    else:  # the OS's placement timed faster: every process may run anywhere
        assert timed["pinned_steps_per_s"] <= timed["free_steps_per_s"]
        assert cpus == {tuple(sorted(os.sched_getaffinity(0)))}
        assert tuple(stats["recorder"]["cpus"]) == tuple(sorted(os.sched_getaffinity(0)))
        assert "the launcher leaves it to the OS" in r.stderr


def test_no_pin_leaves_the_placement_to_the_os_and_gives_the_same_run():
    default = run_json("--steps", "400", "--seed", "3")
    free = run_json("--steps", "400", "--seed", "3", "--no-pin")
    assert free["reward_digest"] == default["reward_digest"]
    assert free["rewards_received"] == 400


def test_the_pools_of_zenoh_threads_run_the_same_steps_with_many_more_wakeups():
    """A user's ZENOH_RUNTIME wins: here the layout every process had before the fast path."""
    from launch.placement import ZENOH_RUNTIME

    fast = run_json("--steps", "400", "--seed", "3")
    pools = run_json("--steps", "400", "--seed", "3", env={"ZENOH_RUNTIME": ZENOH_RUNTIME})
    assert pools["reward_digest"] == fast["reward_digest"]
    assert wakeups_per_step(fast) < 0.5 * wakeups_per_step(pools)
