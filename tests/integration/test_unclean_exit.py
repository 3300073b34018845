"""A process that exits non-zero after the last step: the run still counts (exit 0, its JSON
carries the exit code), and the human summary and the supervisor's log show it as a warning."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest
from exits_late import EXIT_CODE, NAME

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

HERE = Path(__file__).resolve().parent
"""Where `exits_late` lives: on the PYTHONPATH of the run, so the launcher finds its module."""
STEPS = 50


def test_a_process_exiting_non_zero_after_the_last_step_is_a_warning(becca, tmp_path):
    path = tmp_path / "late.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        steps = {STEPS}
        [process.world]
        [process.preprocess]
        [process.reward]
        [process.agent]
        agent = "random"
        [process.{NAME}]
        module = "{NAME}"
        """)
    )
    run = becca(["launch", str(path), "--no-progress"], env={"PYTHONPATH": str(HERE)})
    assert run.wait(60) == 0, run.stderr  # every step was taken: the run itself succeeded
    pid = run.children[NAME]
    warning = (
        rf"warning: process {NAME} \(pid {pid}\) exited with code {EXIT_CODE} after the last step"
    )
    assert re.search(warning, run.stdout), run.stdout
    assert re.search(r"^  warning:", run.stdout, re.M) and run.stdout.count("warning:") == 1
    logged = run.wait_for_line(rf"supervisor WARNING process '{NAME}' \(pid {pid}\)", 1)
    assert f"exited with code {EXIT_CODE} after the last step" in logged
    tail = rf"^    \S+ {NAME} ERROR failing at exit on purpose"  # its last lines, indented
    assert re.search(tail, run.stderr, re.M), run.stderr
