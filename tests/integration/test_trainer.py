"""The trainer in real runs: its page in a headless browser, its script, its process alone.

`becca run arm1d --trainer web --no-world-reward` runs paced at 0.1 s a step; Chromium (through
chromedriver) loads the page, clicks Reward and presses P (punish); the test listens to the
run's real reward stream and checks every step's reward is exactly what those two clicks, at
the steps the page says they landed on, give. A scripted run's reward digest is that of its
clicks alone.
"""

from __future__ import annotations

import hashlib
import os
import re
import signal
import struct
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest
import zenoh
from becca_procs import pid_running
from browser import chromium
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait

from runtime.zenoh_config import ZenohSettings, build_config, free_port
from schemas.keys import RunKeys
from schemas.messages import Reward, decode
from world_procs.trainer.clicks import ACTIONS, CLICK_STEPS, DECAY

ROOT = Path(__file__).resolve().parents[2]
STEPS = 70
PERIOD_S = 0.1
"""Pace of the run: 7 s in all, time enough for the browser to click twice."""
TRAINER_MODULE = "world_procs.trainer.node"
SCRIPT_STEPS = 60


@pytest.fixture
def trainer_run(becca):
    """`becca` runs whose trainer is killed too if a test fails (the shared fixture knows
    the reward role only as world_procs.nodes.reward)."""
    runs = []

    def start(args):
        runs.append(becca(args))
        return runs[-1]

    yield start
    for run in runs:
        pid = run.children.get("reward")
        if pid is not None and pid_running(pid, TRAINER_MODULE):
            os.kill(pid, signal.SIGKILL)


def landed_at(browser: Any, action: str) -> str | None:
    """The step the page lists a click of `action` at, read in one go (the list is redrawn on
    every state, so an element found first may be gone when read)."""
    step = browser.execute_script(
        "const li = document.querySelector(`#clicks li[data-action=${arguments[0]}]`);"
        " return li ? li.dataset.step : null;",
        action,
    )
    return step  # a string, so step 0 is not taken for "not yet"


def expected(clicks: dict[int, str], step: int) -> float:
    """The reward at `step` with no world reward: each click fading by DECAY, clipped."""
    total = sum(
        ACTIONS[a] * DECAY ** (step - k) for k, a in clicks.items() if 0 <= step - k < CLICK_STEPS
    )
    return min(1.0, max(-1.0, total))


def test_a_click_on_the_page_is_the_reward_of_the_step_it_landed_on(trainer_run, tmp_path):
    bus_port, page_port = free_port(), free_port()
    run_id = f"trainer{bus_port}"
    zcfg = tmp_path / "zenoh.json5"
    zcfg.write_text(
        "{ mode: 'peer', listen: { endpoints: ['tcp/127.0.0.1:0'] },"
        f" connect: {{ endpoints: ['tcp/127.0.0.1:{bus_port}'] }},"
        " scouting: { multicast: { enabled: false } } }"
    )
    rewards: dict[int, float] = {}
    lock = threading.Lock()

    def on_reward(sample: zenoh.Sample) -> None:
        msg = decode(sample.payload.to_bytes(), Reward)
        with lock:
            rewards[msg.step] = msg.value

    own = ZenohSettings(listen=(f"tcp/127.0.0.1:{bus_port}",), multicast=False)
    browser = chromium()
    try:
        with zenoh.open(build_config(own)) as session:
            keys = RunKeys(run_id)
            session.declare_subscriber(keys.wire(keys.reward), on_reward)  # as the agent does
            run = trainer_run(
                ["run", "arm1d", "--agent", "random", "--steps", str(STEPS), "--run", run_id,
                 "--zenoh-config", str(zcfg), "--trainer", "web", "--trainer-port",
                 str(page_port), "--trainer-period", str(PERIOD_S), "--no-world-reward",
                 "--json", "--no-progress"]
            )  # fmt: skip
            run.wait_for_line(r"ready on becca/\S+/@alive/reward")
            browser.get(f"http://127.0.0.1:{page_port}/")
            wait = WebDriverWait(browser, 10)
            wait.until(lambda b: b.find_element(By.ID, "step").text.isdigit())
            assert browser.find_element(By.ID, "status").text == "connected"
            browser.find_element(By.ID, "reward").click()
            k_reward = int(wait.until(lambda b: landed_at(b, "reward")))
            time.sleep(3 * PERIOD_S)  # a few steps later, punish from the keyboard
            browser.find_element(By.TAG_NAME, "body").send_keys("p")
            k_punish = int(wait.until(lambda b: landed_at(b, "punish")))
            # the arm is drawn: a protractor's five ticks and the link
            assert len(browser.find_elements(By.CSS_SELECTOR, "#robot line")) == 6
            browser.save_screenshot(str(tmp_path / "trainer.png"))
            assert run.wait(60) == 0, run.stderr
            time.sleep(0.2)  # the last rewards are on their way to this session
    finally:
        browser.quit()
    summary = run.summary()
    assert summary["trainer"]["clicks"] == {"reward": 1, "punish": 1}
    assert summary["steps_per_s"] <= 1.05 / PERIOD_S  # the trainer paced the lockstep loop
    assert 0 < k_reward < k_punish < STEPS
    clicks = {k_reward: "reward", k_punish: "punish"}
    with lock:
        assert sorted(rewards) == list(range(STEPS))
        assert rewards[k_reward] == 1.0
        assert rewards[k_punish] == expected(clicks, k_punish) < 0
        assert {k: v for k, v in rewards.items() if v} == {
            k: expected(clicks, k) for k in range(STEPS) if expected(clicks, k)
        }
    assert (tmp_path / "trainer.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_trainer_process_alone_serves_its_page_and_stops_on_sigint():
    proc = subprocess.Popen(
        [sys.executable, "-m", TRAINER_MODULE, "--task", "grid1d", "--port", "0"],
        cwd=ROOT, stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )  # fmt: skip
    try:
        url = None
        assert proc.stderr is not None
        for line in proc.stderr:
            url = url or (re.search(r"trainer page on (http://\S+)", line) or [None, None])[1]
            if "ready on" in line:
                break
        assert url is not None
        with urllib.request.urlopen(url, timeout=5) as r:
            assert r.status == 200 and b"becca trainer" in r.read()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


SCRIPT_CLICKS = {10: "reward", 11: "reward", 30: "punish", 31: "reward"}


def test_scripted_clicks_alone_give_the_run_its_rewards(trainer_run, tmp_path):
    script = tmp_path / "clicks.toml"
    script.write_text(
        "".join(f'[[click]]\nstep = {k}\naction = "{a}"\n' for k, a in SCRIPT_CLICKS.items())
    )
    run = trainer_run(
        ["run", "grid1d", "--agent", "random", "--steps", str(SCRIPT_STEPS), "--trainer",
         f"script:{script}", "--no-world-reward", "--json", "--no-progress"]
    )  # fmt: skip
    assert run.wait(60) == 0, run.stderr
    summary = run.summary()
    rewards = [expected(SCRIPT_CLICKS, k) for k in range(SCRIPT_STEPS)]
    assert rewards[11] == 1.0 and rewards[31] == 0.5  # 1 + 0.5 clipped; -0.5 + 1
    digest = hashlib.sha256(b"".join(struct.pack("<d", r) for r in rewards)).hexdigest()
    assert summary["reward_digest"] == digest
    assert summary["trainer"]["clicks"] == {"reward": 3, "punish": 1}
    assert summary["trainer"]["rule_held_last_quarter"] is None  # no rule in this script
