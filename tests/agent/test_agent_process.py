"""The agent process on a real bus: lockstep stepping, re-send answers, checkpoint query.

The test peer stands in for the run's preprocessing: it serves the run's interface, which the
agent process (knowing no world) asks for before it announces itself."""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import zenoh

from agent_proc import Agent
from runtime.node import Node, NodeConfig
from runtime.zenoh_config import ZenohSettings, free_port
from schemas.messages import Action, Reward, Sensors, decode
from world_procs import make

pytestmark = pytest.mark.timeout(60)


@pytest.fixture
def bus():
    """A test peer listening on a free loopback port, and an agent process connected to it."""
    port = free_port()
    run = f"agenttest{port}"
    cfg = NodeConfig(
        run=run, zenoh=ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    )
    iface = make("grid1d").interface()
    with Node("tester", cfg, iface) as node:
        node.serve_interface()
        kids = ZenohSettings(
            connect=(f"tcp/127.0.0.1:{port}",), listen=("tcp/127.0.0.1:0",), multicast=False
        )
        cmd = [
            sys.executable,
            "-m",
            "agent_proc.node",
            "--run",
            run,
            "--seed",
            "3",
            *kids.to_args(),
        ]
        proc = subprocess.Popen(cmd, stderr=subprocess.PIPE)
        try:
            alive = threading.Event()
            node.session.liveliness().declare_subscriber(
                node.keys.alive("agent"), lambda s: alive.set(), history=True
            )
            assert alive.wait(20), "agent process never declared its liveliness token"
            yield node, proc
        finally:
            proc.terminate()
            _, err = proc.communicate(timeout=20)
            assert proc.returncode == 0, err.decode()


def _step(node, sensors_out, reward_out, actions, k, sensors, reward, timeout=5.0):
    """Publishes sensors(k) and reward(k), re-sending until action(k) arrives."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sensors_out.send(Sensors, k, values=sensors)
        reward_out.send(Reward, k, value=reward)
        t = time.monotonic()
        while time.monotonic() - t < 0.2:
            if k in actions:
                return actions[k]
            time.sleep(0.002)
    raise AssertionError(f"no action({k}) from the agent process")


def test_agent_process_steps_like_the_in_process_agent_and_serves_its_checkpoint(bus):
    node, _proc = bus
    actions: dict[int, list[np.ndarray]] = {}

    def on_action(msg: Action) -> None:
        actions.setdefault(msg.step, []).append(msg.values)

    node.subscribe(node.keys.action, Action, on_action)
    sensors_out = node.publisher(node.keys.sensors)
    reward_out = node.publisher(node.keys.reward)
    twin = Agent(9, 8, seed=3, family="grid1d")
    rng = np.random.default_rng(0)
    for k in range(30):
        sensors = np.eye(9)[rng.integers(9)]
        reward = float(rng.uniform(-1, 1))
        got = _step(node, sensors_out, reward_out, actions, k, sensors, reward)
        expected = twin.step(sensors, reward)
        np.testing.assert_array_equal(got[0], expected)
    # every answer to a re-sent step is the same action: the agent stepped once per step
    for answers in actions.values():
        for a in answers[1:]:
            np.testing.assert_array_equal(a, answers[0])

    replies = list(node.session.get(node.keys.checkpoint, timeout=10.0))
    assert len(replies) == 1 and replies[0].ok is not None, "no checkpoint reply"
    restored = Agent.from_bytes(replies[0].ok.payload.to_bytes())
    assert restored.step_count == 30
    probe = np.eye(9)[4]
    np.testing.assert_array_equal(restored.step(probe, 0.5), twin.step(probe, 0.5))


def test_agent_process_rejects_bad_sensors_and_keeps_running(bus):
    node, proc = bus
    stats: list[dict] = []
    node.session.declare_subscriber(
        node.keys.stats("agent"), lambda s: stats.append(decode(s.payload.to_bytes()).values)
    )
    pub = node.session.declare_publisher(
        node.keys.wire(node.keys.sensors), congestion_control=zenoh.CongestionControl.BLOCK
    )
    pub.put(b"\xc1 not msgpack")
    bad = Sensors(run=node.keys.run, step=0, sender="tester", values=np.full(9, 2.0))
    from schemas.messages import encode

    pub.put(encode(bad))
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        if stats and sum(stats[-1]["rejected"].values()) >= 2:
            break
        time.sleep(0.05)
    assert stats, "agent published no stats"
    assert stats[-1]["rejected"].get("not_msgpack") == 1
    assert stats[-1]["rejected"].get("out_of_range") == 1
    assert proc.poll() is None, "the agent process died on bad input"


def test_the_agent_process_imports_no_world_code():
    """A workstation that runs only the agent needs neither MuJoCo nor Gymnasium."""
    code = (
        "import sys, agent_proc.node\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in"
        " ('world_procs', 'mujoco', 'gymnasium', 'mavlink', 'pymavlink', 'launch'))\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_an_agent_waits_for_the_interface_and_serves_its_checkpoint_meanwhile(tmp_path):
    """Started from a file with no run to join, the agent still serves its checkpoint."""
    path = tmp_path / "a.becca"
    Agent(9, 8, seed=1, family="grid1d").save(path)
    port = free_port()
    run = f"serveonly{port}"
    cfg = NodeConfig(
        run=run, zenoh=ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    )
    with Node("tester", cfg) as node:
        kids = ZenohSettings(
            connect=(f"tcp/127.0.0.1:{port}",), listen=("tcp/127.0.0.1:0",), multicast=False
        )
        cmd = [sys.executable, "-m", "agent_proc.node", "--run", run, "--checkpoint", str(path)]
        proc = subprocess.Popen([*cmd, *kids.to_args()], stderr=subprocess.PIPE)
        try:
            deadline, data = time.monotonic() + 20, None
            while data is None and time.monotonic() < deadline:
                for reply in node.session.get(node.keys.checkpoint, timeout=1.0):
                    if reply.ok is not None:
                        data = reply.ok.payload.to_bytes()
            assert data is not None, "the agent did not serve its checkpoint"
            assert Agent.from_bytes(data).to_bytes() == Agent.load(path).to_bytes()
            alive = list(node.session.liveliness().get(node.keys.alive("agent"), timeout=1.0))
            assert not alive, "the agent announced itself without knowing the run's interface"
        finally:
            proc.terminate()
            _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err.decode()
        assert "served checkpoint" in err.decode() and "Traceback" not in err.decode()
