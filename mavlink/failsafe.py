"""The failsafe: what the vehicle does when its agent or its link goes silent.

NORMAL flies the agent's target. When no target has come for `agent_timeout_s`, or the agent is
known gone, or the vehicle's heartbeat has been silent for the link timeout, the failsafe HOLDs
(the setpoint stays where the vehicle is); if the silence lasts `land_after_s` more it LANDs,
and landing is final for the run. A target arriving while holding resumes NORMAL flight.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Failsafe", "FailsafeState"]


class FailsafeState(enum.Enum):
    """What the link lets the vehicle do."""

    NORMAL = "normal"
    HOLD = "hold"
    LAND = "land"


@dataclass
class Failsafe:
    """The hold-then-land state machine, fed with clock readings (s, monotonic)."""

    agent_timeout_s: float
    """Silence of the agent before holding."""
    land_after_s: float
    """Further silence (of agent or link) while holding before landing."""
    state: FailsafeState = FailsafeState.NORMAL
    reason: str = ""
    """Why the failsafe left NORMAL (for the log)."""
    _hold_since: float = 0.0

    def update(self, now: float, last_target: float, agent_gone: bool, link_ok: bool) -> bool:
        """Advances the state; returns True when it changed.

        Args:
            now: The current time.
            last_target: When the agent last gave a target.
            agent_gone: The agent's liveliness token is withdrawn.
            link_ok: The vehicle's heartbeat is fresh.
        """
        if self.state is FailsafeState.LAND:
            return False
        silent_for = now - last_target
        why = ""
        if not link_ok:
            why = "vehicle link lost"
        elif agent_gone:
            why = "agent gone"
        elif silent_for > self.agent_timeout_s:
            why = f"no target from the agent for {silent_for:.1f} s"
        if self.state is FailsafeState.NORMAL:
            if why:
                self.state, self.reason, self._hold_since = FailsafeState.HOLD, why, now
                return True
            return False
        if not why:
            self.state, self.reason = FailsafeState.NORMAL, "agent back"
            return True
        if now - self._hold_since > self.land_after_s:
            self.state = FailsafeState.LAND
            self.reason = f"{why}; held {now - self._hold_since:.1f} s"
            return True
        return False
