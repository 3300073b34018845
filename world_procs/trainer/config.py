"""The trainer process's options and their checks, apart from the process (`node`) and its page.

`becca run --trainer` (launch/trainer_option.py) checks a run's trainer flags here before
anything starts; the trainer process parses the same `TrainerConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from runtime.hosts import is_loopback

from ..nodes.reward import RewardConfig

__all__ = ["DEFAULT_PERIOD_S", "DEFAULT_PORT", "MAX_PERIOD_S", "TrainerConfig"]

DEFAULT_PORT = 8765
"""The page's default port."""
DEFAULT_PERIOD_S = 0.5
"""Default pace of a run with the page: 2 steps/s, slow enough to watch and click, well
below the world's 1 s re-send of an unanswered observation."""
MAX_PERIOD_S = 5.0
"""Longest pace allowed: the world times out a step after 10 s."""


@dataclass
class TrainerConfig(RewardConfig):
    """Trainer process: the reward stage, with reward and punish clicks from a page or a script."""

    script: Path | None = None
    """A trainer script (TOML: clicks by step, an optional rule) replayed step by step."""
    web: bool = True
    """Serve the trainer's page."""
    host: str = "127.0.0.1"
    """Interface the page is served on; anything but loopback needs --token."""
    port: int = DEFAULT_PORT
    """Port of the page (0: any free one, logged at startup)."""
    token: str | None = None
    """Secret every page request must carry as ?token=...; required off loopback."""
    period_s: float = DEFAULT_PERIOD_S
    """Hold each reward this long after the previous one (0: lockstep speed)."""
    world_reward: bool = True
    """Add the world's own reward to the clicks; --no-world-reward: the clicks are the reward."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.period_s <= MAX_PERIOD_S:
            raise ValueError(
                f"--period-s must be between 0 and {MAX_PERIOD_S:g} s (the world times out a"
                f" step after 10 s), got {self.period_s:g}"
            )
        if self.web and not is_loopback(self.host) and not self.token:
            raise ValueError(
                f"serving the trainer page on {self.host} lets anyone who reaches it train the"
                " robot: give --token SECRET (open the page as /?token=SECRET)"
            )
        if not self.web and self.script is None:
            raise ValueError("a trainer with --no-web needs --script FILE: nothing would click")
