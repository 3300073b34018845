"""`becca bench suite`: scores, normalisation, breadth, and the JSON, Markdown and PNG it writes."""

from __future__ import annotations

import json

import numpy as np
import pytest

from launch import cli
from launch.bench.suite import (
    Job,
    bench_suite,
    block_means,
    format_table,
    last_quarter,
    reward_digest,
    run_job,
)
from launch.bench.suite_scores import aggregate, breadth, is_trivial, normalise, trivial_policies
from world_procs.nodes.reward import RewardLedger
from world_procs.registry import TaskNotFound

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


def _run(task, policy, seed, score, events=None, curve=(0.0,)):
    job = {"task": task, "policy": policy, "seed": seed}
    return {"job": job, "score": score, "curve": list(curve), "events": events or {}, "error": None}


def test_the_floor_is_the_best_trivial_policy_and_equalling_it_scores_zero():
    results = [
        _run("t", "random", 0, -0.2),
        _run("t", "idle", 0, 0.1),
        _run("t", "hold:0", 0, 0.6),  # a constant action is nearly optimal here
        _run("t", "hold:1", 0, -0.5),
        _run("t", "oracle", 0, 0.8),
        _run("t", "becca", 0, 0.6, {"goals": 3}),
        _run("t", "qlearn", 0, 0.7),
    ]
    (row,) = aggregate(["t"], results)
    assert (row["floor"], row["floor_policy"]) == (0.6, "hold:0")
    assert row["normalised"] == pytest.approx(0.0)  # no better than holding one action
    assert row["qlearn_normalised"] == pytest.approx(0.5) and not row["adequate"]
    assert row["vs_random"] == pytest.approx(0.8)  # what the random floor alone would say
    assert row["events"] == {"goals": 3.0}


def test_normalised_needs_every_seed_and_a_gap_between_floor_and_oracle():
    assert normalise(0.5, 0.2, 0.2) is None  # the oracle does no better than luck
    failed = _run("t", "becca", 1, None)
    failed["error"] = {"message": "boom"}
    results = [
        _run("t", "random", 0, 0.0),
        _run("t", "random", 1, 0.2),
        _run("t", "oracle", 0, 1.0),
        _run("t", "oracle", 1, 1.0),
        _run("t", "becca", 0, 0.9),
        failed,
    ]
    (row,) = aggregate(["t"], results)
    assert row["random"] == pytest.approx(0.1) and row["becca"] is None
    assert row["normalised"] is None and not row["adequate"]
    assert row["policies"]["becca"]["errors"] == ["boom"]
    assert breadth([row]) == {"adequate": 0, "total": 1, "score": 0.0}


def test_trivial_policies_hold_each_channel_or_none_and_count_events():
    assert trivial_policies(3) == ["idle", "hold:0", "hold:1", "hold:2"]
    up = run_job(Job("grid1d_ms", "hold:0", 0, 400, bus=False))  # always one cell up: a lap
    idle = run_job(Job("grid1d_ms", "idle", 0, 400, bus=False))
    assert up["error"] is None and idle["error"] is None
    assert set(up["events"]) == {"rewarded_cell", "punished_cell"}
    assert 5 <= up["events"]["rewarded_cell"] <= 20  # one lap in nine steps, 100 steps counted

    def paid(run):  # the last quarter's reward from its events: +1 and -1 cells, per step
        e = run["events"]
        return (e["rewarded_cell"] - e["punished_cell"]) / 100

    assert idle["score"] == pytest.approx(paid(idle))  # never acting costs no energy
    punished = up["events"]["punished_cell"]  # -1 - 0.01 is clipped to -1 there
    assert up["score"] == pytest.approx(paid(up) - 0.01 * (100 - punished) / 100)


def test_table_shows_every_column_missing_values_and_breadths():
    results = [
        _run("a", "random", 0, 0.0),
        _run("a", "idle", 0, 0.1),
        _run("a", "oracle", 0, 1.0),
        _run("a", "becca", 0, 0.55, {"goals": 12, "falls": 0.5}),
        _run("a", "qlearn", 0, 0.2),
        _run("b", "random", 0, 0.0),
        _run("b", "becca", 0, 0.1),
    ]
    rows = aggregate(["a", "b"], results)
    result = {
        "steps": 100,
        "seeds": 1,
        "in_process": True,
        "rows": rows,
        "breadth": breadth(rows),
        "qlearn_breadth": breadth(rows, "qlearn_normalised"),
        "breadth_vs_random": breadth(rows, "vs_random"),
    }
    text = format_table(result)
    assert "+0.100 (idle)" in text and "goals 12, falls 0.5" in text
    assert "breadth: 1/2 tasks adequate" in text and "qlearn 0/2" in text
    md = format_table(result, markdown=True)
    assert md.splitlines()[2].startswith("| task | becca | qlearn | random | floor (policy) |")
    assert (
        "| a | +0.550 | +0.200 | +0.000 | +0.100 (idle) | +1.000 | 0.50 | 0.11 | 0.55 | yes |" in md
    )
    assert "| b | +0.100 | n/a | +0.000 | +0.000 (random) | n/a | n/a | n/a | n/a | no |" in md


def test_short_suite_in_process_writes_table_json_and_png(tmp_path, capsys):
    tasks = ("grid1d", "image1d", "arm1d", "gym:FrozenLake-v1", "gym:CartPole-v1")
    result = bench_suite(
        steps=300,
        tasks=tasks,
        in_process=True,
        out=tmp_path,
        workers=2,
        block_steps=100,
        progress=False,
    )
    printed = capsys.readouterr().out
    assert [r["task"] for r in result["rows"]] == list(tasks)
    assert "breadth:" in printed and "floor (policy)" in printed
    assert result["failures"] == 0
    for row in result["rows"]:
        trivial = {n: p["score"] for n, p in row["policies"].items() if is_trivial(n)}
        assert row["floor"] == max(trivial.values()) and row["floor_policy"] in trivial
        assert len(trivial) == 2 + len(row["policies"]) - 5  # random, idle, one hold per channel
        assert row["normalised"] == pytest.approx(
            normalise(row["becca"], row["floor"], row["oracle"])
        )
        assert row["oracle"] > row["floor"], f"{row['task']}: the oracle does not beat the floor"
        assert len(row["policies"]["becca"]["curve"]) == 3  # 300 steps in blocks of 100
    saved = json.loads((tmp_path / "suite.json").read_text())
    assert saved["breadth"] == result["breadth"]
    n_jobs = sum(len(r["policies"]) for r in result["rows"])
    assert len(saved["runs"]) == n_jobs
    md = (tmp_path / "suite.md").read_text()
    assert "| task | becca | qlearn | random | floor (policy) |" in md
    assert (tmp_path / "curves.png").read_bytes()[:8] == PNG_MAGIC

    again = bench_suite(  # the floor from the first: only the learners and the oracle run
        steps=300,
        tasks=tasks[:2],
        in_process=True,
        out=tmp_path / "again",
        workers=2,
        block_steps=100,
        progress=False,
        verbose=False,
        floor_from=tmp_path / "suite.json",
    )
    for row, first in zip(again["rows"], result["rows"][:2], strict=False):
        assert (row["floor"], row["floor_policy"]) == (first["floor"], first["floor_policy"])
    assert "read from" in format_table(again)
    becca_only = bench_suite(  # qlearn and the oracle from the first too: only BECCA runs
        steps=300,
        tasks=tasks[:1],
        in_process=True,
        out=tmp_path / "becca_only",
        block_steps=100,
        progress=False,
        verbose=False,
        floor_from=tmp_path / "suite.json",
        reuse=("qlearn", "oracle"),
    )
    key = lambda r: (r["job"]["task"], r["job"]["policy"], r["job"]["seed"])  # noqa: E731
    earlier = {key(r): r for r in result["runs"]}
    for run in becca_only["runs"]:
        if run["job"]["policy"] != "becca":  # the very runs, wall time and all
            assert run == earlier[key(run)]
    assert {r["job"]["policy"] for r in becca_only["runs"]} >= {"becca", "qlearn", "oracle"}
    with pytest.raises(ValueError, match="reuse takes policies"):
        bench_suite(
            steps=300, tasks=tasks[:1], reuse=("becca",), floor_from=tmp_path / "suite.json"
        )
    with pytest.raises(ValueError, match="does not apply"):
        bench_suite(
            steps=200,
            tasks=tasks[:1],
            in_process=True,
            out=tmp_path / "x",
            progress=False,
            verbose=False,
            floor_from=tmp_path / "suite.json",
        )


def test_bus_runs_match_their_in_process_reference(tmp_path):
    result = bench_suite(
        steps=200, tasks=("grid1d_ms",), out=tmp_path, progress=False, verbose=False
    )
    row = result["rows"][0]
    assert result["failures"] == 0, row
    for name in ("becca", "qlearn", "random"):
        assert row["policies"][name]["bus_matches_inprocess"], name
    on_bus = {r["job"]["policy"] for r in result["runs"] if r["bus"] is not None}
    assert on_bus == {"becca", "qlearn", "random"}  # the oracle and trivial policies stay here


def test_cli_bench_suite(tmp_path, capsys):
    argv = ["bench", "suite", "--steps", "200", "--in-process", "--tasks", "grid1d", "grid2d"]
    with pytest.raises(SystemExit) as exit_info:
        cli.main([*argv, "--out", str(tmp_path)])
    assert exit_info.value.code == 0
    assert "breadth:" in capsys.readouterr().out
    assert {p.name for p in tmp_path.iterdir()} == {"suite.json", "suite.md", "curves.png"}
