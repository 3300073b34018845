"""Where a run's processes run (`launch.placement`): the loop on one Zenoh thread each and one
leased CPU where a measurement finds that faster, everything else on Zenoh's pools, and what
each process's send gate waits for."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from launch.handoff_probe import Handoffs, measure_handoffs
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


def test_the_pin_rule_pins_on_busy_cpus_or_dear_handoffs_and_else_leaves_the_loop_to_the_os():
    assert not Handoffs(busy=0.0, shared_us=8.6, free_us=16.7).pin_helps  # idle: the OS won
    assert Handoffs(busy=0.95, shared_us=21.0, free_us=39.0).pin_helps  # busy: pinning won
    assert Handoffs(busy=0.0, shared_us=9.0, free_us=100.0).pin_helps  # a dear wake-up
    assert "50 % busy" in Handoffs(busy=0.5, shared_us=9.6, free_us=9.7).describe()


@pinning
def test_the_probe_measures_real_handoffs_and_sees_every_cpu_busy_under_a_hog(tmp_path):
    cpu = min(os.sched_getaffinity(0))
    idle = measure_handoffs(cpu)
    assert 0.0 <= idle.busy <= 1.0 and 0.0 < idle.shared_us < 10_000 and 0.0 < idle.free_us
    hogs = [
        subprocess.Popen([sys.executable, "-c", "while True: pass"])
        for _ in os.sched_getaffinity(0)
    ]
    try:
        busy = measure_handoffs(cpu)
        spec = default_spec("grid1d", "random", 10_000)
        placed = place(spec, spec.processes, locks=tmp_path)
    finally:
        for h in hogs:
            h.kill()
            h.wait()
    try:
        assert busy.busy >= 0.8 and busy.pin_helps, busy
        assert placed.handoffs is not None and placed.handoffs.pin_helps
        assert placed.lease is not None  # so the loop shares one CPU
        assert placed.args["world"]["cpus"] == [placed.lease.cpu]
    finally:
        placed.release()


@pinning
def test_a_measured_placement_pins_exactly_when_its_measurement_says_so(tmp_path):
    short = default_spec("grid1d", "random", MEASURE_FROM_STEPS - 1)
    unmeasured = place(short, short.processes, locks=tmp_path)  # over in a second either way
    assert unmeasured.handoffs is None and unmeasured.lease is None
    spec = default_spec("grid1d", "random", MEASURE_FROM_STEPS)
    placed = place(spec, spec.processes, locks=tmp_path)
    try:
        assert placed.handoffs is not None and placed.probe_error is None
        assert (placed.lease is not None) == placed.handoffs.pin_helps
        cpus = [placed.lease.cpu] if placed.lease is not None else None
        assert all(placed.args[n].get("cpus") == cpus for n in ("world", "agent"))
        assert placed.summary()["measured"]["free_us"] == placed.handoffs.free_us
    finally:
        placed.release()


@pinning
def test_a_probe_that_cannot_run_says_why():
    beyond = max(os.sched_getaffinity(0)) + 1  # a CPU this process may not use
    with pytest.raises(RuntimeError, match="the hand-off probe failed"):
        measure_handoffs(beyond)
