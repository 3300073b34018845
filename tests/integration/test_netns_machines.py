"""A run across two network namespaces joined by a veth pair: two machines as far as Zenoh sees.

The world side runs in one namespace and the agent side in the other; each namespace has only
loopback and its end of the veth pair, with an address that exists nowhere else, so the
processes can meet only through the launch file's endpoints. Cutting the link for a few seconds
pauses the run (the supervisor says so) and it resumes. Needs root (`ip netns add`); the
namespaces (and with them the veth pair) are deleted afterwards.
"""

from __future__ import annotations

import secrets
import signal
import textwrap
import time
from collections.abc import Iterator

import pytest
from becca_procs import SPLIT_ROLES, delete_netns, ip, launch_in_netns, require_netns, wait_gone
from test_becca_run import reference

from launch.supervisor import PAUSE_WARN_S

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

STEPS = 300
PORT = 7447
CUT_S = 3.0
"""How long the link is down: past the pause warning, well inside Zenoh's 10 s lease and the
world's 10 s step timeout (TCP retransmits within a few seconds of the link coming back)."""


@pytest.fixture
def two_namespaces() -> Iterator[dict[str, tuple[str, str, str]]]:
    """Machine name → (namespace, address, veth): A and B on one veth link, 10.213.X.1 and .2."""
    require_netns()
    tag = secrets.token_hex(3)
    subnet = f"10.213.{int(tag[:2], 16)}"
    ns = {"A": f"becca-{tag}-a", "B": f"becca-{tag}-b"}
    veth = {"A": f"bca{tag}", "B": f"bcb{tag}"}
    made: list[str] = []
    try:
        for name in ("A", "B"):
            ip("netns", "add", ns[name])
            made.append(ns[name])
        peer = ["peer", "name", veth["B"], "netns", ns["B"]]
        ip("link", "add", veth["A"], "netns", ns["A"], "type", "veth", *peer)
        for i, name in enumerate(("A", "B"), start=1):
            ip("-n", ns[name], "link", "set", "lo", "up")
            ip("-n", ns[name], "addr", "add", f"{subnet}.{i}/24", "dev", veth[name])
            ip("-n", ns[name], "link", "set", veth[name], "up")
    except RuntimeError as e:
        delete_netns(made)
        pytest.skip(f"network namespaces can't be made here: {e}")
    try:
        yield {
            name: (ns[name], f"{subnet}.{i}", veth[name]) for i, name in enumerate(("A", "B"), 1)
        }
    finally:
        delete_netns(made)


def _launch_file(tmp_path, two_namespaces, steps: int) -> str:
    addr_a, addr_b = two_namespaces["A"][1], two_namespaces["B"][1]
    path = tmp_path / "netns.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "netns-run"
        steps = {steps}

        [machine.A]      # the workstation: supervisor, reward, agent
        listen = ["tcp/{addr_a}:{PORT}"]
        [machine.B]      # the robot: world and preprocessing
        listen = ["tcp/{addr_b}:{PORT}"]
        connect = ["tcp/{addr_a}:{PORT}"]
        """)
        + SPLIT_ROLES
    )
    return str(path)


def _start(becca, two_namespaces, path: str):
    """`becca launch PATH --machine B` in B's namespace, then A in A's; returns (a, b)."""
    procs = launch_in_netns(becca, path, two_namespaces, ("B", "A"))
    return procs["A"], procs["B"]


def test_a_run_across_two_network_namespaces(becca, tmp_path, two_namespaces):
    path = _launch_file(tmp_path, two_namespaces, STEPS)
    a, b = _start(becca, two_namespaces, path)
    assert a.wait(60) == 0, a.stderr
    assert b.wait(30) == 0, b.stderr
    s = a.summary()
    assert s["rewards_received"] == STEPS
    assert s["reward_digest"] == reference(STEPS, 0)[0]
    assert {p["name"]: p["machine"] for p in s["processes"]} == {
        "world": "B",
        "preprocess": "B",
        "reward": "A",
        "agent": "A",
    }
    assert b.summary()["stop"] == "end of run"
    assert not wait_gone({**a.child_modules(), **b.child_modules()}, 10)


def test_a_cut_link_pauses_the_run_and_it_resumes(becca, tmp_path, two_namespaces):
    path = _launch_file(tmp_path, two_namespaces, 10_000_000)
    a, b = _start(becca, two_namespaces, path)
    a.wait_for_line(r"supervisor INFO first step", timeout_s=60)
    ns_a, _, veth_a = two_namespaces["A"]
    ip("-n", ns_a, "link", "set", veth_a, "down")
    try:
        paused = a.wait_for_line(r"run paused at step \d+: no new step for", timeout_s=10)
        time.sleep(max(0.0, CUT_S - PAUSE_WARN_S))
    finally:
        ip("-n", ns_a, "link", "set", veth_a, "up")
    assert "the run fails after 15 s without progress" in paused, paused
    a.wait_for_line(r"run resumed at step \d+ after", timeout_s=20)
    children = {**a.child_modules(), **b.child_modules()}
    a.proc.send_signal(signal.SIGINT)
    assert a.wait(30) == 130, a.stderr
    assert b.wait(30) == 1, b.stderr
    assert not wait_gone(children, 15)
