"""A run with one Zenoh user per process (`[auth]`), every machine a client of `becca router
--launch FILE`, each machine holding only its own secrets file: it completes; a session with a
wrong password, or none, cannot join; and the router's policy drops actions from every user but
the agent's. A process of machine B, with B's file, cannot join as the agent's user (B holds no
password of it) and cannot publish actions as any user B has."""

from __future__ import annotations

import json
import shutil
import signal
import textwrap
from concurrent.futures import ThreadPoolExecutor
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

from launch.auth import STATUS_USER, as_user, machine_users
from launch.launchfile import load
from runtime.zenoh_config import ZenohSettings, build_config, free_port, read_passwords
from schemas.keys import RunKeys

pytestmark = [pytest.mark.slow, pytest.mark.timeout(120)]

RUN = "auth-run"
MACHINES = ("A", "B")


def auth_run(tmp: Path, steps: int) -> tuple[str, str, dict[str, str]]:
    """A launch file split over client machines A and B, its secrets made and handed out as the
    README says: (the router's copy, the router's endpoint, machine → its own copy).

    Each copy sits in a folder of its own with only its holder's secrets file beside it: the
    router's full one, or a machine's own.
    """
    router = f"tcp/127.0.0.1:{free_port()}"
    text = (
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
    made_in = tmp / "made"
    (made_in / "secrets").mkdir(parents=True)
    (made_in / f"{RUN}.toml").write_text(text)
    made = becca_ok("certs", str(made_in / "secrets"), "--launch", str(made_in / f"{RUN}.toml"))
    files = {"router": "passwords.txt", **{m: f"passwords-{m}.txt" for m in MACHINES}}
    assert {Path(p).name for p in made.stdout.split()} >= set(files.values())
    copies = {}
    for holder, secret in files.items():
        (tmp / holder / "secrets").mkdir(parents=True)
        (tmp / holder / f"{RUN}.toml").write_text(text)
        shutil.copy2(made_in / "secrets" / secret, tmp / holder / "secrets" / secret)
        copies[holder] = str(tmp / holder / f"{RUN}.toml")
    return copies.pop("router"), router, copies


LISTENING = r"router \S+ listening on"


def test_a_run_with_a_user_per_process_and_a_file_per_machine_completes(becca, tmp_path):
    path, router, copies = auth_run(tmp_path, 200)
    procs = start_routed(path, ["--listen", router, "--launch", path], LISTENING, becca, copies)
    assert_routed_run_completes(procs, 200)
    r, a, b = procs
    r.wait_for_line(r"run auth-run: process agent alive", 1)
    r.proc.send_signal(signal.SIGINT)
    assert r.wait(10) == 0
    assert not wait_gone({**a.child_modules(), **b.child_modules()}, 10)


@pytest.fixture(scope="module")
def guarded(tmp_path_factory):
    """A long [auth] run through its router: (router's file, router endpoint, machine copies)."""
    path, router, copies = auth_run(tmp_path_factory.mktemp("auth"), 10_000_000)
    with long_routed_run(path, ["--listen", router, "--launch", path], LISTENING, copies):
        yield path, router, copies


def client(router: str) -> ZenohSettings:
    return ZenohSettings(mode="client", connect=(router,), multicast=False)


def as_password(router: str, user: str, password: str) -> ZenohSettings:
    """A client session that claims `user` with `password`."""
    creds = json.dumps({"user": user, "password": password})
    return ZenohSettings(
        mode="client", connect=(router,), multicast=False, cfg=(f"transport/auth/usrpwd:{creds}",)
    )


def test_a_wrong_password_or_none_cannot_join(guarded):
    _, router, copies = guarded
    spec = load(Path(copies["A"]))
    with zenoh.open(build_config(as_user(spec, client(router), STATUS_USER, "A"))):
        pass  # the right password joins
    for settings in (as_password(router, "agent", "not-it"), client(router)):
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            zenoh.open(build_config(settings))
    rows = json.loads(becca_ok("status", "--launch", copies["A"], "--json").stdout)["processes"]
    assert {r["process"] for r in rows} >= set(ROLES)


def test_machine_bs_file_joins_as_bs_users_only_and_publishes_no_actions(guarded):
    _, router, copies = guarded
    spec = load(Path(copies["B"]))
    mine = read_passwords(Path(spec.machine("B").passwords or ""))
    assert sorted(mine) == sorted(["world", "preprocess", "launcher-B", STATUS_USER])
    for password in mine.values():  # a taken-over B tries every password it holds as the agent
        with pytest.raises(zenoh.ZError, match="Unable to connect"):
            zenoh.open(build_config(as_password(router, "agent", password)))
    action = RunKeys(RUN).wire(RunKeys(RUN).action)  # where the loop takes actions
    before = rejected_by(copies["A"], "preprocess")
    b_users = [as_user(spec, client(router), user, "B") for user in machine_users(spec, "B")]
    with ThreadPoolExecutor(len(b_users)) as pool:  # B's own users join (flood opens a session)
        list(pool.map(lambda settings: flood(settings, action, seconds=0.5), b_users))
    assert rejected_by(copies["A"], "preprocess") == before  # ... and their actions are dropped
    agent = as_user(load(Path(copies["A"])), client(router), "agent", "A")
    flood(agent, action, seconds=0.5)  # the agent's user, from A's file: let through, and then
    assert rejected_by(copies["A"], "preprocess") > before  # rejected by the wire contract
