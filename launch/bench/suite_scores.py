"""The suite's scoring: per-task means over seeds, the floor, normalised scores and breadth.

A task counts as learned only when an agent beats the best policy that needs no learning at
all. The floor is therefore the best mean score of the trivial policies: the uniformly random
agent, every single action channel held for the whole run ("hold:<channel>", for a Gymnasium
environment each discrete action), and doing nothing ("idle", the world's no-op or the bridge's
default). Against it

    normalised = (score - floor) / (oracle - floor)

is 0 for an agent no better than the best trivial policy and 1 for one as good as the oracle;
adequate is normalised >= `ADEQUATE`. A task whose oracle does no better than its floor cannot
tell learning from luck and gets no normalised score. The score against the random agent alone
(the suite's measure before this floor) is kept beside it, as `vs_random`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "ADEQUATE",
    "IDLE",
    "HOLD",
    "LEARNERS",
    "aggregate",
    "breadth",
    "is_trivial",
    "normalise",
    "trivial_policies",
]

ADEQUATE = 0.5
"""Normalised score at or above which a task counts as done adequately."""
LEARNERS = ("becca", "qlearn")
"""The learning agents scored against the floor: BECCA and the textbook baseline."""
RANDOM = "random"
"""The chance baseline: a column of its own, and one of the trivial policies."""
IDLE = "idle"
"""The trivial policy that never turns an action channel on."""
HOLD = "hold:"
"""Prefix of the trivial policies that hold one action channel on: `hold:<channel>`."""
MIN_SPAN = 1e-9
"""Smallest oracle-minus-floor gap that still gives a normalised score."""


def trivial_policies(n_actions: int) -> list[str]:
    """The policies that need no learning, besides the random agent: idle and every hold."""
    return [IDLE, *(f"{HOLD}{c}" for c in range(n_actions))]


def is_trivial(policy: str) -> bool:
    """Whether `policy` is one of the floor's policies."""
    return policy in (RANDOM, IDLE) or policy.startswith(HOLD)


def normalise(score: float | None, floor: float | None, oracle: float | None) -> float | None:
    """(score - floor) / (oracle - floor), or None when any is missing or the gap is empty."""
    if score is None or floor is None or oracle is None or oracle - floor <= MIN_SPAN:
        return None
    return (score - floor) / (oracle - floor)


def _per_policy(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean score, per-seed scores, mean curve, mean events and errors of one policy's runs."""
    runs = sorted(runs, key=lambda r: r["job"]["seed"])
    ok = [r for r in runs if r["error"] is None and r["score"] is not None]
    complete = bool(ok) and len(ok) == len(runs)
    events: dict[str, float] = {}
    for name in ok[0]["events"] if ok else ():
        events[name] = float(np.mean([r["events"][name] for r in ok]))
    out: dict[str, Any] = {
        "score": float(np.mean([r["score"] for r in ok])) if complete else None,
        "per_seed": [r["score"] for r in runs],
        "curve": np.mean([r["curve"] for r in ok], axis=0).tolist() if ok else None,
        "events": events,
        "errors": [r["error"]["message"] for r in runs if r["error"]],
    }
    bus = [r["bus"] for r in runs if r.get("bus") is not None]
    if bus:
        out["bus_matches_inprocess"] = all(b["matches_inprocess"] for b in bus)
    return out


def aggregate(tasks: Sequence[str], results: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per task: every policy's means over seeds, the floor and the normalised scores.

    Each row holds `policies` (name -> `score`, `per_seed`, `curve`, `events`, `errors`), the
    columns `becca`, `qlearn`, `random`, `oracle` (mean scores), `floor` and `floor_policy`,
    `normalised` and `qlearn_normalised` (against the floor), `vs_random` (BECCA against the
    random agent), `adequate`, and `events` (BECCA's, last quarter, mean over seeds).
    """
    rows = []
    for task in tasks:
        mine = [r for r in results if r["job"]["task"] == task]
        names = sorted({r["job"]["policy"] for r in mine})
        policies = {
            name: _per_policy([r for r in mine if r["job"]["policy"] == name]) for name in names
        }
        score = {name: p["score"] for name, p in policies.items()}
        trivial = {n: s for n, s in score.items() if is_trivial(n)}
        floor_policy = None
        if trivial and all(s is not None for s in trivial.values()):
            floor_policy = max(trivial, key=lambda n: (trivial[n], n == RANDOM))
        floor = None if floor_policy is None else trivial[floor_policy]
        oracle = score.get("oracle")
        row: dict[str, Any] = {
            "task": task,
            "policies": policies,
            **{name: score.get(name) for name in (*LEARNERS, RANDOM, "oracle")},
            "floor": floor,
            "floor_policy": floor_policy,
            "normalised": normalise(score.get("becca"), floor, oracle),
            "qlearn_normalised": normalise(score.get("qlearn"), floor, oracle),
            "vs_random": normalise(score.get("becca"), score.get(RANDOM), oracle),
            "events": policies.get("becca", {}).get("events", {}),
        }
        row["adequate"] = row["normalised"] is not None and row["normalised"] >= ADEQUATE
        rows.append(row)
    return rows


def breadth(rows: list[dict[str, Any]], key: str = "normalised") -> dict[str, Any]:
    """Tasks whose `key` score reaches `ADEQUATE`, out of all rows (no score: not adequate)."""
    adequate = sum(1 for r in rows if r[key] is not None and r[key] >= ADEQUATE)
    return {"adequate": adequate, "total": len(rows), "score": adequate / max(1, len(rows))}
