"""The benchmarks say which host they ran on and how fast it was before and after their runs."""

from __future__ import annotations

from launch.bench.agent import bench_agent, format_bench
from launch.bench.host import describe, format_host


def test_the_host_and_its_reference_speed_are_measured():
    host = describe()
    assert host["cpu"] and host["cpus"] >= 1 and host["python"].count(".") == 2
    # a numpy call goes through dispatch, type checks and a loop: far more than a loop step
    assert host["numpy_call_ns"] > host["python_step_ns"] > 0
    line = format_host({**host, "after": host})
    assert line.startswith(f"host: {host['cpu']}, {host['cpus']} CPUs")
    assert line.count(f"numpy call {host['numpy_call_ns']:.0f} ns") == 2


def test_the_agent_benchmark_prints_its_host_before_and_after_its_runs():
    results = bench_agent(
        seeds=1, steps=300, memory_steps=None, compare_modes=False, image_task=None, verbose=False
    )
    host = results["host"]
    assert host["after"]["numpy_call_ns"] > 0 and host["after"]["python_step_ns"] > 0
    table = format_bench(results)
    assert table.splitlines()[-1] == format_host(host)
