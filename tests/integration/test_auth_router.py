"""A run with one Zenoh user per process (`[auth]`), every machine a client of `becca router
--launch FILE`: it completes; a session with a wrong password, or none, cannot join; and the
router's policy drops actions from every user but the agent's, so a process that is not the
agent cannot publish actions (its puts never reach the preprocessing)."""

from __future__ import annotations

import json
import signal
import textwrap
from pathlib import Path

import pytest
import zenoh
from becca_procs import (
    ROLES,
    SPLIT_ROLES,
    assert_routed_run_completes,
    becca_ok,
    flood,
    long_routed_run,
    rejected_by,
    start_routed,
    wait_gone,
)

from launch.auth import STATUS_USER, as_user
from launch.launchfile import load
from runtime.zenoh_config import ZenohSettings, build_config, free_port
from schemas.keys import RunKeys

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

RUN = "auth-run"


def auth_run(tmp: Path, steps: int) -> tuple[str, str]:
    """A launch file split over client machines A and B, with its passwords; (file, router)."""
    router = f"tcp/127.0.0.1:{free_port()}"
    path = tmp / f"{RUN}.toml"
    path.write_text(
        textwrap.dedent(f"""\
        [run]
        name = "{RUN}"
        steps = {steps}
        router = ["{router}"]

        [auth]
        passwords = "secrets/passwords.txt"

        [machine.A]
        mode = "client"
        [machine.B]
        mode = "client"
        """)
        + SPLIT_ROLES
    )
    made = becca_ok("certs", str(tmp / "secrets"), "--launch", str(path)).stdout.split()
    assert str(tmp / "secrets" / "passwords.txt") in made
    return str(path), router


LISTENING = r"router \S+ listening on"


def test_a_run_with_a_user_per_process_completes(becca, tmp_path):
    path, router = auth_run(tmp_path, 200)
    procs = start_routed(path, ["--listen", router, "--launch", path], LISTENING, becca)
    assert_routed_run_completes(procs, 200)
    r, a, b = procs
    r.wait_for_line(r"run auth-run: process agent alive", 1)
    r.proc.send_signal(signal.SIGINT)
    assert r.wait(10) == 0
    assert not wait_gone({**a.child_modules(), **b.child_modules()}, 10)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A long [auth] run through its router: (launch file, router endpoint)."""
    path, router = auth_run(tmp_path_factory.mktemp("auth"), 10_000_000)
    with long_routed_run(path, ["--listen", router, "--launch", path], LISTENING):
        yield path, router


def client(router: str) -> ZenohSettings:
    return ZenohSettings(mode="client", connect=(router,), multicast=False)


def test_a_wrong_password_or_none_cannot_join(guarded):
    path, router = guarded
    spec = load(Path(path))
    with zenoh.open(build_config(as_user(spec, client(router), STATUS_USER))):
        pass  # the right password joins
    wrong = ZenohSettings(
        mode="client", connect=(router,), multicast=False,
        cfg=('transport/auth/usrpwd:{"user": "agent", "password": "not-it"}',),
    )  # fmt: skip
    for settings in (wrong, client(router)):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            zenoh.open(build_config(settings))
    rows = json.loads(becca_ok("status", "--launch", path, "--json").stdout)["processes"]
    assert {r["process"] for r in rows} >= set(ROLES)


def test_only_the_agents_user_may_publish_actions(guarded):
    path, router = guarded
    spec = load(Path(path))
    action = RunKeys(RUN).action
    before = rejected_by(path, "preprocess")
    flood(as_user(spec, client(router), "world"), action)  # a valid user, not the agent: dropped
    flood(as_user(spec, client(router), "reward"), action)
    assert rejected_by(path, "preprocess") == before
    flood(as_user(spec, client(router), "agent"), action)  # the agent's user: let through, and
    assert rejected_by(path, "preprocess") > before  # then rejected by the wire contract as garbage
