"""`becca bench suite --ray`: the same suite.json scores as the local pool, on a real local Ray
cluster; without `--ray` Ray is never imported."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import time

import pytest

from launch import cli
from launch.bench.suite import bench_suite

TASKS = ("grid1d", "gym:FrozenLake-v1(is_slippery=False)")
"""Two tasks of two families, one with gymnasium.make arguments in its id."""


def _scores(result: dict) -> tuple[str, str]:
    """The rows and the runs as suite.json writes them, without the runs' wall times."""
    runs = [{k: v for k, v in r.items() if k != "wall_s"} for r in result["runs"]]
    return json.dumps(result["rows"], indent=2), json.dumps(runs, indent=2)


@pytest.mark.slow
def test_the_suite_on_a_local_ray_cluster_gives_the_local_suite_s_scores(tmp_path):
    if importlib.util.find_spec("ray") is None:  # not imported here: RayPool sets it up first
        pytest.skip("--ray needs the ray extra: uv sync --extra ray")
    common = dict(steps=200, tasks=TASKS, in_process=True, progress=False, verbose=False)
    local = bench_suite(**common, out=tmp_path / "local", workers=2)
    t0 = time.perf_counter()
    on_ray = bench_suite(**common, out=tmp_path / "ray", ray=True)
    print(f"the suite on a local Ray cluster took {time.perf_counter() - t0:.1f} s")
    assert local["failures"] == on_ray["failures"] == 0
    assert [r["task"] for r in on_ray["rows"]] == ["grid1d", "gym:FrozenLake-v1(is_slippery=False)"]
    assert _scores(on_ray) == _scores(local)  # byte for byte
    saved = json.loads((tmp_path / "ray" / "suite.json").read_text())
    assert saved["ray"] == {"address": "local", "nodes": 1, "cpus": on_ray["workers"]}
    assert "ray" not in json.loads((tmp_path / "local" / "suite.json").read_text())


def test_without_ray_the_suite_never_imports_it(tmp_path):
    code = (
        "import sys\n"
        "from launch.bench.suite import bench_suite\n"
        "if __name__ == '__main__':\n"
        f"    r = bench_suite(steps=50, tasks=('grid1d',), in_process=True, out={str(tmp_path)!r},"
        " workers=1, progress=False, verbose=False)\n"
        "    assert r['failures'] == 0, r\n"
        "    print('ray' in sys.modules)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True
    )
    assert out.stdout.strip() == "False"


def test_ray_takes_one_address_at_most(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["bench", "suite", "--ray", "a:6379", "b:6379", "--tasks", "grid1d"])
    assert exit_info.value.code == 2
    assert "--ray takes at most one address" in capsys.readouterr().err


def test_an_address_with_no_cluster_is_a_clear_error(tmp_path, capsys):
    if importlib.util.find_spec("ray") is None:
        pytest.skip("--ray needs the ray extra: uv sync --extra ray")
    argv = ["bench", "suite", "--ray", "auto", "--tasks", "grid1d", "--out", str(tmp_path)]
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    assert "--ray auto: no Ray cluster to join" in capsys.readouterr().err
