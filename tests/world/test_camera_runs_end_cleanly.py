"""The camera worlds end cleanly: a 2,000-step run of each leaves every process at exit code 0
and no traceback on stderr (issue 16: the GL context used to be freed from another thread than
the one it was current in, and the world exited 1 with EGL_BAD_ACCESS after the last step)."""

from __future__ import annotations

import pytest

pytest.importorskip("mujoco", reason="the MuJoCo worlds need mujoco (uv add mujoco==4.0.1)")

from mujoco_runs import becca, summary  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.timeout(180)]

STEPS = 2000
"""As many steps as the run that showed the tracebacks."""


@pytest.mark.parametrize("task", ["handeye", "visual_search"])
def test_a_camera_world_run_ends_with_every_process_at_exit_code_0(task):
    args = ["run", task, "--steps", str(STEPS), "--seed", "1", "--json", "--no-progress"]
    done = becca(args, timeout_s=150, env={"MUJOCO_GL": "egl"})
    result = summary(done)
    assert result["rewards_received"] == STEPS
    assert {p["name"]: p["exit_code"] for p in result["processes"]} == {
        "world": 0, "preprocess": 0, "reward": 0, "agent": 0,
    }  # fmt: skip
    assert "Traceback" not in done.stderr and "EGL" not in done.stderr, done.stderr
