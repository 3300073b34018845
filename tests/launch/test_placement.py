"""Where a run's processes run (`launch.placement`): the loop on one Zenoh thread each and one
leased CPU where a trial on the run finds that faster (`launch.placement_trial`), everything
else on Zenoh's pools, and what each process's send gate waits for."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Callable

import pytest

from launch.launchfile import ProcessSpec, default_spec
from launch.placement import (
    FAST_MAX_MESSAGE_BYTES,
    MEASURE_FROM_STEPS,
    ZENOH_RUNTIME,
    ZENOH_RUNTIME_ONE_THREAD,
    CpuLease,
    largest_message,
    one_thread_fits,
    place,
)
from launch.placement_trial import (
    CLEAR_AFTER,
    CLEAR_MARGIN,
    ORDER,
    PHASE_MAX_S,
    PlacementTrial,
    TrialResult,
    set_affinity,
    thread_ids,
)
from schemas.interface import Interface
from schemas.specs import ArraySpec
from world_procs.registry import interface

pinning = pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity"), reason="leases need Linux's sched_getaffinity"
)


def recorded(task: str = "grid1d"):
    spec = default_spec(task, "random", 10)
    spec.processes.append(ProcessSpec("recorder", "recorder.node", {"out": "x.mcap"}))
    return spec


def test_the_loop_runs_on_one_thread_each_and_every_other_process_on_the_pools(tmp_path):
    spec = recorded()
    placed = place(spec, spec.processes, pin="never", locks=tmp_path)
    assert {
        n: placed.runtime[n] for n in ("world", "preprocess", "reward", "agent")
    } == dict.fromkeys(("world", "preprocess", "reward", "agent"), ZENOH_RUNTIME_ONE_THREAD)
    assert placed.runtime["recorder"] == ZENOH_RUNTIME
    names = [p.name for p in spec.processes]
    assert all(placed.args[n]["expect"] == names for n in names)
    assert placed.args["world"]["readers"] == ["recorder"]
    assert all("readers" not in placed.args[n] for n in names if n != "world")
    assert all("cpus" not in a for a in placed.args.values()) and placed.lease is None


def test_a_camera_world_fits_and_a_larger_message_or_a_vehicle_keeps_the_pools(tmp_path):
    assert largest_message(interface("handeye")) <= FAST_MAX_MESSAGE_BYTES
    assert one_thread_fits(default_spec("handeye", "random", 10))
    side = int((FAST_MAX_MESSAGE_BYTES // 8) ** 0.5) + 1
    big = Interface(n_sensors=1, n_actions=1, obs_spec={"frame": ArraySpec("frame", (side, side))})
    assert largest_message(big) > FAST_MAX_MESSAGE_BYTES
    spec = default_spec("mavlink3d", "random", 10, world_args={"vehicle": "tcp:127.0.0.1:1"})
    assert not one_thread_fits(spec)
    placed = place(spec, spec.processes, locks=tmp_path)
    assert set(placed.runtime.values()) == {ZENOH_RUNTIME} and placed.lease is None


@pinning
def test_the_loop_is_pinned_to_a_leased_cpu_and_the_readers_to_the_others(tmp_path):
    spec = recorded()
    spec.process("reward").args["cpus"] = [0]  # a process's own CPUs win
    placed = place(spec, spec.processes, pin="always", locks=tmp_path)
    try:
        cpu = placed.lease.cpu
        assert [placed.args[n].get("cpus") for n in ("world", "preprocess", "agent")] == [[cpu]] * 3
        assert "cpus" not in placed.args["reward"]
        others = sorted(os.sched_getaffinity(0) - {cpu})
        assert placed.args["recorder"].get("cpus") == (others or None)
    finally:
        placed.release()


@pinning
def test_concurrent_runs_lease_different_cpus_until_none_is_left(tmp_path):
    cpus = sorted(os.sched_getaffinity(0))
    leases = [CpuLease.take(tmp_path) for _ in cpus]
    try:
        assert sorted(lease.cpu for lease in leases) == cpus
        assert CpuLease.take(tmp_path) is None  # every CPU leased: the OS places the next run
        leases[0].release()
        again = CpuLease.take(tmp_path)
        assert again is not None and again.cpu == leases[0].cpu
        again.release()
    finally:
        for lease in leases:
            lease.release()


def run_trial(
    rate: Callable[[bool, float], float], dt: float = 0.02
) -> tuple[PlacementTrial, list]:
    """Ticks a trial as a launcher does, every `dt` s, with a run stepping at `rate(pinned, t)`."""
    trial, moves, pinned, now, steps = PlacementTrial(), [], True, 0.0, 0.0
    while trial.result is None and now < 60.0:
        now += dt
        steps += rate(pinned, now) * dt
        move = trial.tick(now, int(steps))
        if move is not None:
            moves.append(move)
            pinned = move
    return trial, moves


def test_the_trial_times_both_placements_by_turns_and_keeps_the_faster():
    for pinned_rate, free_rate in ((2_500.0, 1_800.0), (1_400.0, 1_900.0)):  # clear: half a trial
        trial, moves = run_trial(lambda pinned, t, a=pinned_rate, b=free_rate: a if pinned else b)
        assert moves == [*ORDER[:CLEAR_AFTER], pinned_rate > free_rate]  # the phases, the keeper
        assert trial.result.pinned_steps_per_s == pytest.approx(pinned_rate, rel=0.1)
        assert trial.result.free_steps_per_s == pytest.approx(free_rate, rel=0.1)
        assert trial.result.pinned == (pinned_rate > free_rate)
    for pinned_rate, free_rate in ((2_000.0, 1_900.0), (1_900.0, 2_000.0)):  # close: all of it
        trial, moves = run_trial(lambda pinned, t, a=pinned_rate, b=free_rate: a if pinned else b)
        assert moves == [*ORDER, pinned_rate > free_rate]
        assert trial.result.margin < CLEAR_MARGIN and trial.result.pinned == (
            pinned_rate > free_rate
        )
    assert "2,500 steps/s on one CPU" in TrialResult(2_500.0, 1_800.0).describe()


def test_a_steady_drift_falls_on_both_placements_alike():
    trial, _ = run_trial(lambda pinned, t: 3_000.0 - 200.0 * t)  # an agent that grows
    r = trial.result
    assert r.pinned_steps_per_s == pytest.approx(r.free_steps_per_s, rel=0.02), r


def test_a_slow_run_counts_enough_steps_per_phase_and_a_stalled_one_still_ends():
    trial, _ = run_trial(lambda pinned, t: 200.0)  # PHASE_MIN_STEPS take half a second
    assert trial.result is not None and trial.result.free_steps_per_s == pytest.approx(200, rel=0.1)
    assert trial.started is not None and trial.phase == len(ORDER) - 1
    crawl, _ = run_trial(lambda pinned, t: 5.0)  # each phase ends at PHASE_MAX_S
    assert crawl.result is not None and crawl.phase_start[0] >= (len(ORDER) - 1) * PHASE_MAX_S


def test_set_affinity_moves_every_thread_of_a_running_process():
    cpus = sorted(os.sched_getaffinity(0))
    child = subprocess.Popen(
        [sys.executable, "-c", THREADS_THEN_WAIT], stdin=subprocess.PIPE, stdout=subprocess.PIPE
    )
    try:
        assert child.stdout.readline().strip() == b"ready"
        tids = thread_ids(child.pid)
        assert len(tids) >= 4  # the main thread and its three
        set_affinity(child.pid, {cpus[0]})
        assert all(os.sched_getaffinity(t) == {cpus[0]} for t in tids)
        set_affinity(child.pid, set(cpus))
        assert all(os.sched_getaffinity(t) == set(cpus) for t in tids)
    finally:
        child.kill()
        child.wait()
    assert thread_ids(child.pid) == [] and set_affinity(child.pid, {cpus[0]}) is None  # gone


THREADS_THEN_WAIT = """
import sys, threading
stop = threading.Event()
for _ in range(3):
    threading.Thread(target=stop.wait, daemon=True).start()
print("ready", flush=True)
sys.stdin.read()
"""


@pinning
def test_a_long_run_starts_pinned_for_its_trial_and_keeps_what_the_trial_found(tmp_path):
    short = default_spec("grid1d", "random", MEASURE_FROM_STEPS - 1)
    untried = place(short, short.processes, locks=tmp_path)  # the trial would be most of it
    assert not untried.trial and untried.lease is None and untried.summary()["measured"] is None
    spec = default_spec("grid1d", "random", MEASURE_FROM_STEPS)
    worldless = [p for p in spec.processes if p.name != "world"]  # a machine without the world
    unseen = place(spec, worldless, locks=tmp_path)  # no steps here to time it by
    assert not unseen.trial and unseen.lease is None
    forced = place(spec, worldless, pin="always", locks=tmp_path)
    assert forced.lease is not None and not forced.trial
    forced.release()
    for pinned in (True, False):
        spec = recorded()
        spec.steps = MEASURE_FROM_STEPS
        placed = place(spec, spec.processes, locks=tmp_path)
        try:
            cpu = placed.lease.cpu
            assert placed.trial and placed.args["world"]["cpus"] == [cpu]
            assert placed.movable == {**dict.fromkeys(LOOP, True), "recorder": False}
            assert placed.cpus(True)["agent"] == {cpu}
            assert placed.cpus(False)["agent"] == os.sched_getaffinity(0)
            result = TrialResult(2_000.0, 1_500.0) if pinned else TrialResult(1_500.0, 2_000.0)
            placed.settle(result)
            assert not placed.trial and placed.summary()["measured"] == result.as_dict()
            if pinned:  # kept: a restarted process starts on the loop's CPU too
                assert placed.summary()["loop_cpu"] == cpu and placed.args["agent"]["cpus"] == [cpu]
            else:  # let go: the lease is free for the next run, and restarts go anywhere
                assert placed.lease is None and placed.summary()["loop_cpu"] is None
                assert all("cpus" not in placed.args[n] for n in [*LOOP, "recorder"])
                again = CpuLease.take(tmp_path)
                assert again is not None and again.cpu == cpu
                again.release()
        finally:
            placed.release()


LOOP = ("world", "preprocess", "reward", "agent")
