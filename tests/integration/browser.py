"""Headless Debian Chromium through its chromedriver, for the tests that open our pages."""

from __future__ import annotations

import json
import shutil
import urllib.parse
from typing import Any

import pytest

webdriver = pytest.importorskip("selenium.webdriver", reason="the browser tests need selenium")
from selenium.webdriver.chrome.service import Service  # noqa: E402

LOOPBACK = ("127.0.0.1", "localhost", "::1", "[::1]")


def chromium(size: str = "1000,760", webgl: bool = False, network_log: bool = False) -> Any:
    """A headless browser; nothing is fetched from the network to start it.

    Args:
        size: Window width,height in pixels.
        webgl: Render WebGL in software (SwiftShader): the Rerun viewer draws with it.
        network_log: Keep Chrome's performance log, to read every request the page made.
    """
    binary, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not binary or not driver:
        pytest.skip(
            "needs Debian's chromium and chromium-driver (apt-get install -y chromium chromium-driver)"
        )
    opts = webdriver.ChromeOptions()
    opts.binary_location = binary
    args = ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", f"--window-size={size}"]
    args += (
        ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"] if webgl else ["--disable-gpu"]
    )
    for arg in args:
        opts.add_argument(arg)
    if network_log:
        opts.set_capability("goog:loggingPrefs", {"performance": "ALL"})
    return webdriver.Chrome(service=Service(executable_path=driver), options=opts)


def off_machine_requests(browser: Any) -> dict[str, str]:
    """URL → outcome of every request the page made to a host other than this machine.

    The outcome is `blocked:<reason>` (e.g. `blocked:csp`, the page's policy refused it),
    `failed:<error>`, or `answered:<status>` (it reached the other host).
    """
    urls: dict[str, str] = {}
    outcome: dict[str, str] = {}
    for entry in browser.get_log("performance"):
        msg = json.loads(entry["message"])["message"]
        p = msg.get("params", {})
        if msg["method"] == "Network.requestWillBeSent":
            urls[p["requestId"]] = p["request"]["url"]
        elif msg["method"] == "Network.loadingFailed":
            reason = p.get("blockedReason")
            outcome[p["requestId"]] = f"blocked:{reason}" if reason else f"failed:{p['errorText']}"
        elif msg["method"] == "Network.responseReceived":
            outcome.setdefault(p["requestId"], f"answered:{p['response']['status']}")
    return {
        url: outcome.get(rid, "pending")
        for rid, url in urls.items()
        if urllib.parse.urlsplit(url).hostname not in LOOPBACK and not url.startswith("data:")
    }
