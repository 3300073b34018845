"""A node's timers: rings of the newest samples, their percentiles, CPU time and wake-ups."""

from __future__ import annotations

import time

from runtime.timing import CAPACITY, Timings, cpu_and_wakeups


def test_percentiles_are_of_the_newest_samples_only():
    t = Timings()
    ring = t.ring("hop:obs")
    for _ in range(CAPACITY):
        ring.add(1_000_000)  # 1 ms: pushed out by what follows
    for i in range(CAPACITY):
        ring.add(1_000 * (1 + i % 100))  # 1..100 µs
    s = t.summary()
    assert s["hop:obs.n"] == 2 * CAPACITY
    assert 49 <= s["hop:obs.p50_us"] <= 52 and 98 <= s["hop:obs.p99_us"] <= 100


def test_a_figure_without_samples_is_left_out():
    t = Timings()
    t.ring("put:sensors")
    t.ring("decode:obs").add(2_500)
    assert t.summary() == {"decode:obs.p50_us": 2.5, "decode:obs.p99_us": 2.5, "decode:obs.n": 1}


def test_cpu_time_and_wakeups_grow():
    before = cpu_and_wakeups()
    end = time.process_time() + 0.1
    while time.process_time() < end:
        pass
    for _ in range(20):
        time.sleep(0.001)  # each sleep is a voluntary context switch
    after = cpu_and_wakeups()
    # os.times() counts clock ticks (10 ms): 0.05 s burnt once read as 87.70 -> 87.74
    assert after["cpu_s"] - before["cpu_s"] >= 0.05
    assert after["wakeups"] >= before["wakeups"] + 20
