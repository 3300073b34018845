"""The suite's report: its table as text or Markdown, and its normalised learning curves.

The same numbers go to the terminal, `suite.md`, `suite.json` and `curves.png`. The curves are
normalised as the scores are, each 1,000-step block's mean reward placed between the task's
floor (0) and its oracle (1), so tasks whose rewards span very different ranges (a Gymnasium
environment's -0.01 per step, a grid's +1 per step) share one scale.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .suite_scores import ADEQUATE, normalise

__all__ = ["format_events", "format_table", "plot_curves"]

CURVE_POLICIES = {"becca": "tab:blue", "qlearn": "tab:orange", "random": "tab:gray"}
"""The policies drawn in each task's panel, with their colours."""
CURVE_LIMITS = (-1.0, 1.3)
"""Normalised range shown; a curve far below the floor is cut at the bottom."""


def _fmt(x: float | None, spec: str = "+.3f") -> str:
    return "n/a" if x is None else format(x, spec)


def format_events(events: dict[str, float]) -> str:
    """Events as `name count` pairs (mean counts over seeds, whole where they are whole)."""
    parts = []
    for name, count in events.items():
        text = f"{count:,.0f}" if float(count).is_integer() else f"{count:,.1f}"
        parts.append(f"{name} {text}")
    return ", ".join(parts) or "-"


def _cells(row: dict[str, Any]) -> tuple[str, ...]:
    floor = _fmt(row["floor"])
    if row["floor_policy"] is not None:
        floor += f" ({row['floor_policy']})"
    return (
        row["task"],
        _fmt(row["becca"]),
        _fmt(row["qlearn"]),
        _fmt(row["random"]),
        floor,
        _fmt(row["oracle"]),
        _fmt(row["normalised"], ".2f"),
        _fmt(row["qlearn_normalised"], ".2f"),
        _fmt(row["vs_random"], ".2f"),
        "yes" if row["adequate"] else "no",
        format_events(row["events"]),
    )


HEAD = (
    "task",
    "becca",
    "qlearn",
    "random",
    "floor (policy)",
    "oracle",
    "normalised",
    "qlearn norm.",
    "vs random",
    "adequate",
    "becca's events, last quarter",
)


def format_table(result: dict[str, Any], markdown: bool = False) -> str:
    """The suite's table and breadth, as plain text or Markdown."""
    mode = "in-process" if result["in_process"] else "agents over the bus"
    title = (
        f"BECCA suite: {result['steps']:,} steps x {result['seeds']} seed(s), {mode}; score = "
        f"mean reward per step over the last quarter; normalised = (score - floor) / "
        f"(oracle - floor), floor = the best of random, idle and every action held"
    )
    rows = [_cells(r) for r in result["rows"]]
    b, q, r = result["breadth"], result["qlearn_breadth"], result["breadth_vs_random"]
    breadth = (
        f"breadth: {b['adequate']}/{b['total']} tasks adequate (normalised >= {ADEQUATE}); "
        f"qlearn {q['adequate']}/{q['total']}; against the random agent alone "
        f"{r['adequate']}/{r['total']}"
    )
    lines: list[str] = []
    if markdown:
        lines += [f"# {title}", "", "| " + " | ".join(HEAD) + " |"]
        lines.append("|" + "|".join(["---"] + ["---:"] * 8 + [":---:", "---"]) + "|")
        lines += ["| " + " | ".join(c) + " |" for c in rows]
        lines += ["", f"**{breadth}**"]
    else:
        widths = [max(len(h), *(len(c[i]) for c in rows)) for i, h in enumerate(HEAD)]

        def line(cells: tuple[str, ...]) -> str:
            return "  ".join(
                c.ljust(w) if i in (0, len(HEAD) - 1) else c.rjust(w)
                for i, (c, w) in enumerate(zip(cells, widths, strict=True))
            ).rstrip()

        lines += [title, line(HEAD), *(line(c) for c in rows), breadth]
    notes = []
    for row in result["rows"]:
        for name, policy in row["policies"].items():
            notes += [f"{row['task']}/{name} failed: {msg}" for msg in policy["errors"]]
            if policy.get("bus_matches_inprocess") is False:
                notes.append(
                    f"{row['task']}/{name}: the bus run's rewards differ from the in-process "
                    f"reference (the curve shown is the reference's)"
                )
    if result.get("floor_from"):
        notes.append(f"the trivial policies' runs were read from {result['floor_from']}")
    if notes:
        lines += ([""] if markdown else []) + [("- " if markdown else "note: ") + n for n in notes]
    return "\n".join(lines)


def plot_curves(result: dict[str, Any], path: Path) -> None:
    """Writes a PNG with one panel per task: each policy's normalised reward per block."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["rows"]
    ncols = min(4, max(1, len(rows)))
    nrows = math.ceil(len(rows) / ncols) or 1
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(4 * ncols, 3 * nrows), squeeze=False, sharex=True, sharey=True
    )
    block = result["block_steps"]
    for ax, row in zip(axes.flat, rows, strict=False):
        floor, oracle = row["floor"], row["oracle"]
        for name, colour in CURVE_POLICIES.items():
            curve = row["policies"].get(name, {}).get("curve")
            if not curve or normalise(0.0, floor, oracle) is None:
                continue
            y = np.array([normalise(v, floor, oracle) for v in curve], dtype=np.float64)
            x = (np.arange(len(y)) + 1) * block / 1000
            ax.plot(x, np.clip(y, *CURVE_LIMITS), label=name, color=colour)
        ax.axhline(0.0, color="black", lw=0.6)
        ax.axhline(1.0, color="tab:green", lw=0.8, label="oracle")
        ax.axhline(ADEQUATE, color="tab:green", lw=0.6, ls="--")
        ax.set_title(f"{row['task']} (normalised {_fmt(row['normalised'], '.2f')})", fontsize=10)
        ax.set_ylim(*CURVE_LIMITS)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(rows) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("steps (thousands)")
    for ax in axes[:, 0]:
        ax.set_ylabel("normalised reward per block")
    axes.flat[0].legend(fontsize=8, loc="lower right")
    b = result["breadth"]
    fig.suptitle(
        f"BECCA suite: breadth {b['adequate']}/{b['total']} (0 = the best trivial policy, "
        f"1 = the oracle, dashed = adequate)",
        fontsize=12,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
