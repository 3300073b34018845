"""A real `becca run --record`: counts per channel, metadata, log info/echo, Rerun, replay."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
import zenoh

from recorder.reader import LogReader, info
from schemas.keys import LOCKSTEP
from schemas.layout import Layout
from schemas.messages import MESSAGE_TYPES, decode
from world_procs.registry import make

ROOT = Path(__file__).resolve().parents[2]
BECCA = [sys.executable, "-c", "from launch.cli import main; main()"]

pytestmark = pytest.mark.slow
STEPS = 300


def _becca_ok(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    """Runs `becca ARGS` to the end and fails the test unless it exits 0."""
    r = subprocess.run([*BECCA, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr
    return r


def test_recorded_run_has_one_message_per_step_on_every_lockstep_channel(recorded_run):
    path, summary, _ = recorded_run
    assert {p["name"] for p in summary["processes"]} >= {"recorder", "world", "agent"}
    assert all(p["exit_code"] == 0 for p in summary["processes"])
    i = info(path)
    assert i["complete"] and not i["bad_chunks"]
    counts = {c["topic"]: c["messages"] for c in i["channels"]}
    run = summary["run"]
    for stream in LOCKSTEP:
        assert counts[f"becca/{run}/{stream}"] == STEPS, stream
    assert i["gaps"]["recorded"]["complete"] == "true"
    assert i["gaps"]["in_file"]["gap_count"] == 0
    meta = i["metadata"]
    assert meta["becca.recording"]["run"] == run
    assert meta["becca.recording"]["task"] == "grid1d"
    assert meta["becca.recording"]["git_revision"]
    assert "eclipse-zenoh" in json.loads(meta["becca.recording"]["versions"])
    assert meta["becca.start"]["seed"] == "3"
    assert meta["becca.start"]["steps"] == str(STEPS)


def test_recorded_times_and_sequences_come_from_the_envelope(recorded_run):
    path, summary, _ = recorded_run
    reader = LogReader(path)
    rewards = [m for m in reader.messages() if m.topic.endswith("/reward/reward")]
    assert [m.sequence for m in rewards] == list(range(STEPS))
    assert all(m.publish_time <= m.log_time for m in rewards)  # sent before it was received
    schemas = {s.name: s for s in reader.schemas.values()}
    assert schemas["becca.reward"].encoding == "jsonschema"
    assert json.loads(schemas["becca.reward"].data)["title"] == "becca.reward"
    encodings = {c.message_encoding for c in reader.channels.values()}
    assert encodings == {"msgpack", "json"}  # json: liveliness records


def test_every_lockstep_message_travels_in_its_fixed_layout(recorded_run):
    """The processes' publishers write the one-struct layout their receivers check fast."""
    path, summary, _ = recorded_run
    iface = make("grid1d").interface()
    streams = {f"becca/{summary['run']}/{s}": s for s in LOCKSTEP}
    seen = 0
    for m in LogReader(path).messages():
        if m.topic not in streams:
            continue
        cls = MESSAGE_TYPES[m.schema]
        msg = decode(m.data, cls, iface)
        fixed = Layout(cls, iface, msg.run, msg.sender).unpack(m.data)
        assert fixed is not None and (fixed.step, fixed.seq) == (msg.step, msg.seq), m.topic
        seen += 1
    assert seen == STEPS * len(LOCKSTEP)


def test_log_info_and_echo_commands(recorded_run):
    path, summary, _ = recorded_run
    out = _becca_ok("log", "info", str(path), timeout=30)
    assert "state:      complete" in out.stdout and "gaps:       none" in out.stdout
    assert f"becca/{summary['run']}/reward/reward" in out.stdout
    echo = _becca_ok(
        "log", "echo", str(path), "--key", "**/reward/reward", "--limit", "3", timeout=30
    )
    lines = echo.stdout.strip().splitlines()
    assert len(lines) == 3 and all("becca.reward" in line for line in lines)
    assert '"step": 2' in lines[2]


def _convert(
    log: Path, rrd: Path
) -> tuple[dict[str, int], dict[str, set[str]], dict[str, set[str]]]:
    """`becca replay LOG --rrd RRD`, then rows, timelines and columns per entity of the .rrd."""
    from rerun.chunk import RrdReader

    _becca_ok("replay", str(log), "--rrd", str(rrd))
    rows: dict[str, int] = {}
    timelines: dict[str, set[str]] = {}
    columns: dict[str, set[str]] = {}
    for chunk in RrdReader(rrd).stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
        timelines.setdefault(chunk.entity_path, set()).update(chunk.timeline_names)
        columns.setdefault(chunk.entity_path, set()).update(chunk.to_record_batch().schema.names)
    return rows, timelines, columns


def test_rrd_holds_the_reward_series_and_verifies(recorded_run, tmp_path):
    path, summary, _ = recorded_run
    rrd = tmp_path / "run.rrd"
    rows, timelines, _ = _convert(path, rrd)
    for entity in ("/reward/value", "/reward/mean", "/sensors/values", "/actions/values"):
        assert rows[entity] == STEPS, entity
        assert timelines[entity] == {"step", "log_time"}
    assert rows["/logs/control"] >= 3  # start, done, stop
    rerun = Path(sys.executable).with_name("rerun")  # the CLI that rerun-sdk installs
    verify = subprocess.run(
        [str(rerun), "rrd", "verify", str(rrd)],
        capture_output=True,
        text=True,
        timeout=60,
        env={**os.environ, "CI": "1"},  # no first-run analytics banner
    )
    assert verify.returncode == 0, verify.stdout + verify.stderr


def test_replay_at_rate_0_delivers_every_message_in_order(recorded_run, bus):
    path, summary, _ = recorded_run
    expected = [m.data for m in LogReader(path).messages() if m.encoding == "msgpack"]
    got: list[bytes] = []
    lock = threading.Lock()

    def on_sample(sample: zenoh.Sample) -> None:
        with lock:
            got.append(sample.payload.to_bytes())

    sub = bus.session.declare_subscriber(f"becca/{summary['run']}/**", on_sample)
    out = _becca_ok(
        "replay", str(path), "--bus", "--rate", "0", "--connect", bus.endpoint,
        "--wait-subscribers-s", "10",
    )  # fmt: skip
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result["messages"] == len(expected)
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        with lock:
            if len(got) >= len(expected):
                break
        time.sleep(0.02)
    sub.undeclare()
    assert got == expected


def test_launch_file_recorder_entry_attaches_the_launch_file(tmp_path):
    out = tmp_path / "launch.mcap"
    launch = tmp_path / "demo.toml"
    launch.write_text(
        "[run]\ntask = 'grid1d'\nsteps = 50\nseed = 2\n\n"
        "[process.world]\n[process.preprocess]\n[process.reward]\n"
        "[process.agent]\nagent = 'random'\n\n"
        f"[process.recorder]  # records the run\nmodule = 'recorder.node'\nout = '{out}'\n"
    )
    _becca_ok("launch", str(launch), "--no-progress", "--json", "--quiet")
    i = info(out)
    counts = {c["topic"].split("/", 2)[2]: c["messages"] for c in i["channels"]}
    assert all(counts[s] == 50 for s in LOCKSTEP)
    assert i["metadata"]["becca.recording"]["launch_file"] == str(launch)
    assert {a["name"] for a in i["attachments"]} == {"demo.toml"}


def test_live_rerun_process_streams_the_run(tmp_path):
    from rerun.chunk import RrdReader

    rrd = tmp_path / "live.rrd"
    launch = tmp_path / "live.toml"
    launch.write_text(
        "[run]\ntask = 'grid1d'\nsteps = 40\n\n"
        "[process.world]\n[process.preprocess]\n[process.reward]\n"
        "[process.agent]\nagent = 'random'\n\n"
        f"[process.rerun]  # the live view, saved: no viewer here\nmodule = 'recorder.rerun_node'\nsave = '{rrd}'\n"
    )
    _becca_ok("launch", str(launch), "--no-progress", "--json", "--quiet")
    rows: dict[str, int] = {}
    for chunk in RrdReader(rrd).stream():
        rows[chunk.entity_path] = rows.get(chunk.entity_path, 0) + chunk.num_rows
    assert rows["/reward/value"] == 40 and rows["/sensors/values"] == 40


def test_replay_selects_keys_and_window_and_renames_the_run(recorded_run, bus):
    from recorder.envelope import peek
    from recorder.replay import ReplayOptions, parse_remaps, replay, selected

    path, summary, _ = recorded_run
    everything = list(selected(path, ReplayOptions()))
    assert len(everything) == len(
        [m for m in LogReader(path).messages() if m.encoding == "msgpack"]
    )
    t0 = everything[0].log_time
    rewards = [m for m in everything if m.topic.endswith("/reward/reward")]
    start, end = rewards[100].log_time, rewards[199].log_time
    window = ReplayOptions(start_s=(start - t0) / 1e9, duration_s=(end - start) / 1e9)
    picked = list(selected(path, window))
    assert all(start <= m.log_time <= end for m in picked)
    assert 95 <= sum(m.topic.endswith("/reward/reward") for m in picked) <= 100
    got: list[bytes] = []
    sub = bus.session.declare_subscriber(
        "becca/renamed/**", lambda s: got.append(s.payload.to_bytes())
    )
    opts = ReplayOptions(rate=0, keys="**/reward/reward", run="renamed")
    result = replay(bus.session, path, opts)
    assert result["messages"] == STEPS
    deadline = time.monotonic() + 5
    while len(got) < STEPS and time.monotonic() < deadline:
        time.sleep(0.02)
    sub.undeclare()
    envs = [peek(d) for d in got]
    assert [e.step for e in envs] == list(range(STEPS))
    assert {e.run for e in envs} == {"renamed"}
    assert parse_remaps(["becca/a/world=becca/b/world"]) == (("becca/a/world", "becca/b/world"),)
    with pytest.raises(ValueError, match="FROM=TO"):
        parse_remaps(["nonsense"])


@pytest.mark.timeout(120)
def test_rrd_of_a_quad3d_run_holds_the_body_pose_every_step(tmp_path):
    log = tmp_path / "quad.mcap"
    run = subprocess.run(
        [
            *BECCA,
            "run",
            "quad3d",
            "--agent",
            "random",
            "--steps",
            "40",
            "--no-progress",
            "--record",
            str(log),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=90,
    )
    assert run.returncode == 0, run.stderr
    rows, _, columns = _convert(log, tmp_path / "quad.rrd")
    assert rows["/world/quad"] == 40
    assert {"Transform3D:translation", "Transform3D:quaternion"} <= columns["/world/quad"]
    assert "/world/body" not in rows  # the named body replaces the anonymous one
    assert rows["/world/path"] == 40
