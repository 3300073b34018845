"""`becca bench loop` says where a step's time goes, from a real multi-process run."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from launch.bench.breakdown import HOPS
from launch.bench.loop import medians


def test_bench_loop_prints_the_breakdown_of_a_real_run():
    cmd = [sys.executable, "-m", "launch.cli", "bench", "loop", "--steps", "300", "--no-targets",
           "--rounds", "1", "--json"]  # fmt: skip
    try:
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=180, check=True).stdout
    except (subprocess.TimeoutExpired, subprocess.CalledProcessError) as e:
        err = e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes) else e.stderr
        pytest.fail(f"{e}\nits stderr ended with:\n{(err or '')[-4000:]}")
    result = json.loads(out.strip().splitlines()[-1])
    parts = result["breakdown"]
    assert [h["hop"] for h in parts["hops"]] == [label for label, _, _ in HOPS]
    assert all(0 < h["p50_us"] <= h["p99_us"] for h in parts["hops"])
    rows = {(r["process"], r["stream"]): r for r in parts["stages"]}
    assert {"decode", "handler"} <= rows["preprocess", "obs"].keys()
    assert {"encode", "put"} <= rows["world", "obs"].keys()
    assert {p["process"] for p in parts["processes"]} == {"world", "preprocess", "reward", "agent"}
    assert all(p["cpu_us_per_step"] > 0 and p["wakeups_per_step"] > 0 for p in parts["processes"])
    assert "where a step of (b) goes" in out and "critical path, sum of p50s" in out
    assert result["distributed_steps_per_s"] > 0 and result["raw_pingpong_steps_per_s"] > 0
    assert 0.0 <= result["stolen_cpu_share"] <= 1.0 and "(steal, /proc/stat)" in out
    host = result["host"]
    assert host["cpus"] >= 1 and host["numpy_call_ns"] > 0 and host["after"]["python_step_ns"] > 0
    assert f"host: {host['cpu']}, {host['cpus']} CPUs" in out and "; after: numpy call" in out


def test_each_figure_is_the_median_of_interleaved_runs():
    order: list[str] = []
    rates = {"a": iter([5.0, 1.0, 3.0]), "b": iter([(2.0, "x"), (9.0, "y"), (4.0, "z")])}

    def run(name: str):
        return lambda: order.append(name) or next(rates[name])

    assert medians([run("a"), run("b")], 3) == [3.0, (4.0, "z")]  # b's summary is its median run's
    assert order == ["a", "b"] * 3
