"""`becca bench suite`: scores, normalisation, breadth, and the JSON, Markdown and PNG it writes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from launch import cli
from launch.bench.suite import (
    ADEQUATE,
    Job,
    bench_suite,
    block_means,
    format_table,
    last_quarter,
    reward_digest,
    run_job,
)
from world_procs.nodes.reward import RewardLedger
from world_procs.registry import TaskNotFound, names

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_score_and_curve_helpers():
    rewards = np.arange(10, dtype=float)
    assert last_quarter(rewards) == pytest.approx(np.mean([8.0, 9.0]))  # 10 // 4 = 2 steps
    assert last_quarter(np.array([0.5])) == 0.5
    assert block_means(rewards, 4) == [1.5, 5.5, 8.5]  # the last block is shorter


def test_digest_and_score_match_the_reward_process_ledger():
    rewards = np.random.default_rng(0).uniform(-1, 1, 103)
    ledger = RewardLedger()
    ledger.steps = len(rewards)
    for k, r in enumerate(rewards):
        ledger.add(k, float(r))
    stats = ledger.stats()
    assert stats["reward_digest"] == reward_digest(rewards)
    assert stats["score"] == pytest.approx(last_quarter(rewards))


def test_a_failing_job_comes_back_as_an_error():
    r = run_job(Job("grid1d", "no-such-agent", 0, 10, bus=False))
    assert r["score"] is None and r["error"]["type"] == "AgentNotFound"
    assert "no agent" in r["error"]["message"] and "Traceback" in r["error"]["traceback"]


def test_unknown_task_is_refused_before_anything_runs(tmp_path):
    with pytest.raises(TaskNotFound, match="did you mean 'grid2d'"):
        bench_suite(steps=10, tasks=("grid2e",), out=tmp_path, progress=False, verbose=False)
    assert not any(tmp_path.iterdir())


def _row(task, becca, random, oracle):
    row = {"task": task, "becca": becca, "random": random, "oracle": oracle}
    for a in ("becca", "random", "oracle"):
        row[f"{a}_errors"] = []
    row["normalised"] = None if oracle is None else (becca - random) / (oracle - random)
    row["adequate"] = row["normalised"] is not None and row["normalised"] >= ADEQUATE
    return row


def test_table_formats_missing_values_and_breadth():
    rows = [_row("a", 0.5, 0.0, 1.0), _row("b", 0.1, 0.0, None)]
    result = {
        "steps": 100,
        "seeds": 1,
        "in_process": True,
        "rows": rows,
        "breadth": {"adequate": 1, "total": 2, "score": 0.5},
    }
    text = format_table(result)
    assert "0.50" in text and "n/a" in text and "breadth score: 1/2" in text
    md = format_table(result, markdown=True)
    assert md.splitlines()[2] == "| task | agent | random | oracle | normalised | adequate |"
    assert "| a | +0.500 | +0.000 | +1.000 | 0.50 | yes |" in md
    assert "| b | +0.100 | +0.000 | n/a | n/a | no |" in md


def test_short_suite_in_process_writes_table_json_and_png(tmp_path, capsys):
    result = bench_suite(
        steps=300, in_process=True, out=tmp_path, workers=2, block_steps=100, progress=False
    )
    printed = capsys.readouterr().out
    assert [r["task"] for r in result["rows"]] == names()
    assert "breadth score:" in printed and "normalised" in printed
    assert result["failures"] == 0
    for row in result["rows"]:
        a, rnd, orc = row["becca"], row["random"], row["oracle"]
        assert row["normalised"] == pytest.approx((a - rnd) / (orc - rnd))
        assert row["adequate"] == (row["normalised"] >= ADEQUATE)
        assert orc > rnd, f"{row['task']}: oracle {orc} does not beat random {rnd}"
        assert len(row["becca_curve"]) == 3  # 300 steps in blocks of 100
    b = result["breadth"]
    assert b["total"] == len(names()) and b["adequate"] == sum(
        r["adequate"] for r in result["rows"]
    )

    saved = json.loads((tmp_path / "suite.json").read_text())
    assert saved["breadth"] == b and len(saved["jobs"]) == 3 * len(names())
    md = (tmp_path / "suite.md").read_text()
    assert "| task | agent | random | oracle | normalised | adequate |" in md
    assert f"{b['adequate']}/{b['total']}" in md
    assert (tmp_path / "curves.png").read_bytes()[:8] == PNG_MAGIC


def test_bus_runs_match_their_in_process_reference(tmp_path):
    result = bench_suite(
        steps=200, tasks=("grid1d_ms",), out=tmp_path, progress=False, verbose=False
    )
    row = result["rows"][0]
    assert result["failures"] == 0, row
    assert row["becca_bus_matches_inprocess"] and row["random_bus_matches_inprocess"]
    bus_jobs = [j for j in result["jobs"] if j["bus"] is not None]
    assert {j["job"]["agent"] for j in bus_jobs} == {
        "becca",
        "random",
    }  # the oracle stays in-process


def test_cli_bench_suite(tmp_path, capsys):
    argv = ["bench", "suite", "--steps", "200", "--in-process", "--tasks", "grid1d", "grid2d"]
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*argv, "--out", str(tmp_path)])
    assert exit_info.value.code == 0
    assert "breadth score:" in capsys.readouterr().out
    assert {p.name for p in tmp_path.iterdir()} == {"suite.json", "suite.md", "curves.png"}
