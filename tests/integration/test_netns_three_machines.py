"""World and preprocessing in one network namespace, the agent side in a second, the recorder in
a third, joined by veth pairs to a bridge in a fourth: the run completes and the log is complete.

Each namespace has only loopback and its end of a veth pair, with an address that exists nowhere
else. Needs root (`ip netns add`); every namespace made here is deleted afterwards (and with them
the veth pairs and the bridge).
"""

from __future__ import annotations

import secrets
import textwrap
from collections.abc import Iterator

import pytest
from becca_procs import SPLIT_ROLES, delete_netns, ip, launch_in_netns, require_netns, wait_gone
from test_becca_run import reference

from recorder.reader import info

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 300
PORT = 7447
MACHINES = ("A", "B", "C")
LOCKSTEP = ("preprocess/sensors", "reward/reward", "agent/action", "preprocess/command")
"""Streams with exactly one message per step."""


@pytest.fixture
def namespaces() -> Iterator[dict[str, tuple[str, str]]]:
    """Machine name → (namespace, address) for A, B and C on one bridged subnet."""
    require_netns()
    tag = secrets.token_hex(3)
    subnet = f"10.214.{int(tag[:2], 16)}"
    hub = f"becca-{tag}-hub"
    ns = {m: f"becca-{tag}-{m.lower()}" for m in MACHINES}
    made: list[str] = []
    try:
        for n in (hub, *ns.values()):
            ip("netns", "add", n)
            made.append(n)
        ip("-n", hub, "link", "add", "br0", "type", "bridge")
        ip("-n", hub, "link", "set", "br0", "up")
        for i, m in enumerate(MACHINES, start=1):
            end, port = f"bc{tag}{i}", f"bh{tag}{i}"
            ip("link", "add", end, "netns", ns[m], "type", "veth", "peer", "name", port,
                "netns", hub)  # fmt: skip
            ip("-n", hub, "link", "set", port, "master", "br0")
            ip("-n", hub, "link", "set", port, "up")
            ip("-n", ns[m], "link", "set", "lo", "up")
            ip("-n", ns[m], "addr", "add", f"{subnet}.{i}/24", "dev", end)
            ip("-n", ns[m], "link", "set", end, "up")
    except RuntimeError as e:
        delete_netns(made)
        pytest.skip(f"network namespaces can't be made here: {e}")
    try:
        yield {m: (ns[m], f"{subnet}.{i}") for i, m in enumerate(MACHINES, start=1)}
    finally:
        delete_netns(made)


def test_world_agent_and_recorder_in_three_namespaces(becca, tmp_path, namespaces):
    addr = {m: a for m, (_, a) in namespaces.items()}
    log = tmp_path / "run.mcap"
    path = tmp_path / "three.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "netns-three"
        steps = {STEPS}

        [machine.A]      # the workstation: supervisor, reward, agent
        listen = ["tcp/{addr["A"]}:{PORT}"]
        [machine.B]      # the robot: world and preprocessing
        listen = ["tcp/{addr["B"]}:{PORT}"]
        connect = ["tcp/{addr["A"]}:{PORT}"]
        [machine.C]      # the logger
        listen = ["tcp/{addr["C"]}:{PORT}"]
        connect = ["tcp/{addr["A"]}:{PORT}"]
        [process.recorder]
        module = "recorder.node"
        machine = "C"
        out = "{log}"
        """)
        + SPLIT_ROLES
    )

    procs = launch_in_netns(becca, str(path), namespaces, ("C", "B", "A"))
    a, b, c = procs["A"], procs["B"], procs["C"]
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    assert c.wait(30) == 0, c.stderr
    s = a.summary()
    assert s["rewards_received"] == STEPS
    assert s["reward_digest"] == reference(STEPS, 0)[0]
    assert {p["name"]: p["machine"] for p in s["processes"]}["recorder"] == "C"

    i = info(log)
    assert i["complete"] and not i["bad_chunks"], i
    counts = {ch["topic"]: ch["messages"] for ch in i["channels"]}
    for stream in LOCKSTEP:
        assert counts[f"becca/netns-three/{stream}"] == STEPS, (stream, counts)
    assert i["gaps"]["in_file"]["gap_count"] == 0
    children = {**a.child_modules(), **b.child_modules(), **c.child_modules()}
    assert not wait_gone(children, 10)
