"""A trainer's clicks: validated, rate-limited, queued, then applied to steps with a short decay.

Pure logic, no I/O: the web page and the scripted trainer both feed `ClickQueue`, and the
trainer's reward source drains it into `HumanSignal` once per step.
"""

from __future__ import annotations

import collections
import json
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

__all__ = [
    "ACTIONS",
    "Applied",
    "Click",
    "ClickQueue",
    "ClickRejected",
    "HumanSignal",
    "RateLimiter",
    "parse_message",
    "validate_action",
]

ACTIONS: dict[str, float] = {"reward": 1.0, "punish": -1.0}
"""The only two things a trainer can do, and the reward each gives on the step it lands on."""
DECAY = 0.5
"""Factor per step by which a click's reward fades: +1, +0.5, +0.25 over three steps, so a
click a little late still reaches the behaviour it meant, without lingering."""
CLICK_STEPS = 3
"""Steps a click's reward lasts (the step it is applied at and the next two)."""
RATE_PER_S = 4.0
"""Clicks per second a person's page may send on average: faster is a held key or a script."""
BURST = 4
"""Clicks a page may send at once before the rate limit applies."""
QUEUE_MAX = 16
"""Clicks waiting for the next step; more are refused (the step is held, not the person)."""
MESSAGE_MAX_CHARS = 64
"""Longest message a page may send: `{"action": "punish"}` is 20."""
APPLIED_KEPT = 20
"""Applied clicks remembered for the page's history."""


class ClickRejected(ValueError):
    """A click was refused; `reason` is the counter it is booked under."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f"{reason}: {detail}")
        self.reason = reason


@dataclass(frozen=True)
class Click:
    """One reward or punish click, waiting for the next step."""

    action: str
    source: str


@dataclass(frozen=True)
class Applied:
    """A click and the step whose reward it landed on."""

    action: str
    source: str
    step: int

    def value_at(self, step: int) -> float:
        """The click's reward at `step`: full at its own, fading by `DECAY` per step after."""
        age = step - self.step
        return ACTIONS[self.action] * DECAY**age if 0 <= age < CLICK_STEPS else 0.0


class RateLimiter:
    """A token bucket: `BURST` clicks at once, then `RATE_PER_S` a second on average."""

    def __init__(
        self,
        rate_per_s: float = RATE_PER_S,
        burst: int = BURST,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.rate_per_s = rate_per_s
        self.burst = burst
        self._clock = clock
        self._tokens = float(burst)
        self._last = clock()

    def allow(self) -> bool:
        """Takes one token if there is one."""
        now = self._clock()
        self._tokens = min(self.burst, self._tokens + (now - self._last) * self.rate_per_s)
        self._last = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True


def parse_message(text: object) -> str:
    """The action of a page's message `{"action": "reward"|"punish"}`; raises `ClickRejected`."""
    if not isinstance(text, str):
        raise ClickRejected("not_text", f"a click is a text message, got {type(text).__name__}")
    if len(text) > MESSAGE_MAX_CHARS:
        raise ClickRejected("too_long", f"{len(text)} characters, at most {MESSAGE_MAX_CHARS}")
    try:
        msg = json.loads(text)
    except ValueError:
        raise ClickRejected("bad_json", f"not JSON: {text[:40]!r}") from None
    if not isinstance(msg, dict) or set(msg) != {"action"}:
        raise ClickRejected("bad_message", f'expected {{"action": ...}}, got {text[:40]!r}')
    return validate_action(msg["action"])


def validate_action(action: object) -> str:
    """The action if it is one of `ACTIONS`; raises `ClickRejected` otherwise."""
    if not isinstance(action, str) or action not in ACTIONS:
        raise ClickRejected("bad_action", f"expected one of {sorted(ACTIONS)}, got {action!r}")
    return action


class ClickQueue:
    """Clicks waiting for the next step, from any thread; page clicks are rate-limited."""

    def __init__(self, limiter: RateLimiter | None = None) -> None:
        self.limiter = limiter or RateLimiter()
        self.rejected: collections.Counter[str] = collections.Counter()
        self._pending: collections.deque[Click] = collections.deque()
        self._lock = threading.Lock()

    def submit_message(self, text: object, source: str) -> Click:
        """Queues the click a page's message asks for (rate-limited); raises `ClickRejected`."""
        try:
            action = parse_message(text)
        except ClickRejected as e:
            with self._lock:
                self.rejected[e.reason] += 1
            raise
        return self.submit(action, source)

    def submit(self, action: object, source: str, limited: bool = True) -> Click:
        """Queues a click; raises `ClickRejected` (and counts it) if it is refused.

        Args:
            action: What was asked for; anything but "reward" or "punish" is refused.
            source: Who clicked (a page's address, "script"), for the log.
            limited: Apply the rate limit (page clicks); a script's schedule is exempt.
        """
        with self._lock:
            try:
                checked = validate_action(action)
                if limited and not self.limiter.allow():
                    raise ClickRejected(
                        "rate_limited", f"more than {self.limiter.rate_per_s:g} clicks/s"
                    )
                if len(self._pending) >= QUEUE_MAX:
                    raise ClickRejected("queue_full", f"{QUEUE_MAX} clicks already wait")
            except ClickRejected as e:
                self.rejected[e.reason] += 1
                raise
            click = Click(checked, source)
            self._pending.append(click)
            return click

    def drain(self) -> list[Click]:
        """Takes every waiting click."""
        with self._lock:
            out = list(self._pending)
            self._pending.clear()
            return out


class HumanSignal:
    """The trainer's part of each step's reward: applied clicks, fading by `DECAY` per step."""

    def __init__(self) -> None:
        self.applied: collections.deque[Applied] = collections.deque(maxlen=APPLIED_KEPT)
        self.counts: collections.Counter[str] = collections.Counter()
        self._active: list[Applied] = []

    def step(self, step: int, clicks: list[Click]) -> float:
        """Applies `clicks` at `step` and returns the trainer's reward for it; once per step."""
        for c in clicks:
            landed = Applied(c.action, c.source, step)
            self._active.append(landed)
            self.applied.append(landed)
            self.counts[c.action] += 1
        self._active = [c for c in self._active if step - c.step < CLICK_STEPS]
        return sum(c.value_at(step) for c in self._active)
