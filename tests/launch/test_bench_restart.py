"""`becca bench restart` on a short run: both restarts come back in step at the kill's step, the
snapshot one replaying only what came after its snapshot, and the run's digest is unchanged."""

from __future__ import annotations

import pytest

from launch.bench.restart import bench_restart

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]


def test_the_restart_bench_kills_a_world_and_times_both_restarts():
    r = bench_restart("grid1d", at=450, after=50, snapshot_every=100)
    assert r["digest_unchanged"], r
    assert r["snapshot"]["replayed"] == "replayed 50 commands after the snapshot at step 400"
    assert r["full_replay"]["replayed"] == "replayed 450 commands from seed 0"
    for how in ("snapshot", "full_replay"):
        assert r[how]["restart_to_in_step_s"] >= r[how]["come_back_s"] >= 0.0
