"""The lead world's steps, shared with its launcher through a mapped file
(`runtime.step_counter`): what one process stores, another reads at once, with no bus."""

from __future__ import annotations

import os
import subprocess
import sys

from runtime.step_counter import STEP_COUNTER_ENV, StepCounter

WRITER = """
import sys
from runtime.step_counter import StepCounter
counter = StepCounter.from_env()
assert counter is not None
import os
assert "BECCA_STEP_COUNTER" not in os.environ  # a process it starts does not write it too
for step in range(1000):
    counter.write(step)
print("wrote", flush=True)
sys.stdin.read()
"""


def test_what_a_process_stores_its_launcher_reads_and_its_children_do_not_inherit(tmp_path):
    path = tmp_path / "lead-world.steps"
    counter = StepCounter(path, create=True)
    try:
        assert counter.read() == -1  # before the first step
        child = subprocess.Popen(
            [sys.executable, "-c", WRITER],
            env={**os.environ, STEP_COUNTER_ENV: str(path)},
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        try:
            assert child.stdout.readline().strip() == "wrote"
            assert counter.read() == 999  # while the writer still runs: shared, not flushed
        finally:
            child.stdin.close()
            assert child.wait(10) == 0
    finally:
        counter.close()


def test_without_a_counter_or_with_a_bad_one_a_process_just_steps(tmp_path, monkeypatch):
    monkeypatch.delenv(STEP_COUNTER_ENV, raising=False)
    assert StepCounter.from_env() is None
    monkeypatch.setenv(STEP_COUNTER_ENV, str(tmp_path / "missing"))
    assert StepCounter.from_env() is None and STEP_COUNTER_ENV not in os.environ
