"""Where a lockstep step's time went, from the processes' final stats (`runtime.timing`).

A run's summary carries each process's timing figures: the latency of every hop it received,
the Python time of each message's decode, handler, encode and put, and its CPU time and
wake-ups since it was ready. This module lays them out as the tables `becca bench loop`
prints: the hops of the critical path in order (the reward path beside them), the time per
message inside each process, and what each process costs per step.
"""

from __future__ import annotations

from typing import Any

__all__ = ["HOPS", "breakdown", "format_breakdown"]

HOPS: tuple[tuple[str, str, str], ...] = (
    ("world → preprocess", "preprocess", "obs"),
    ("preprocess → agent", "agent", "sensors"),
    ("agent → preprocess", "preprocess", "action"),
    ("preprocess → world", "world", "command"),
    ("world → reward", "reward", "obs"),
    ("reward → agent", "agent", "reward"),
)
"""(label, receiving process, stream): the four hops of the critical path, then the reward path
that runs beside its first two."""
CRITICAL = 4
"""The first CRITICAL hops are the critical path; the rest run in parallel with it."""
STAGES = ("decode", "handler", "encode", "put")
"""Per message, in the process: decode and validate, the handler (its own sends included),
and of each message sent, encode and put."""


def _pair(t: dict[str, Any], name: str) -> tuple[float, float] | None:
    p50, p99 = t.get(f"{name}.p50_us"), t.get(f"{name}.p99_us")
    return None if p50 is None or p99 is None else (float(p50), float(p99))


def breakdown(summary: dict[str, Any]) -> dict[str, Any]:
    """Hops, per-message stages and per-process costs of one run, from its summary."""
    timing: dict[str, dict[str, Any]] = summary.get("timing") or {}
    steps = max(int(summary.get("steps") or 0), 1)
    hops = []
    for label, proc, stream in HOPS:
        pair = _pair(timing.get(proc, {}), f"hop:{stream}")
        if pair is not None:
            hops.append({"hop": label, "p50_us": pair[0], "p99_us": pair[1]})
    stages = []
    for proc, t in sorted(timing.items()):
        streams = sorted({k.split(":", 1)[1].split(".")[0] for k in t if ":" in k})
        for stream in streams:
            if stream in ("stats", "control"):
                continue  # twice a second and once a run: not the step's own traffic
            row: dict[str, Any] = {"process": proc, "stream": stream}
            for stage in STAGES:
                pair = _pair(t, f"{stage}:{stream}")
                if pair is not None:
                    row[stage] = pair[0]
            stages.append(row)
    procs = [
        {
            "process": proc,
            "cpu_us_per_step": round(1e6 * float(t.get("cpu_s", 0.0)) / steps, 1),
            "wakeups_per_step": round(float(t.get("wakeups", 0)) / steps, 2),
            "preempted_per_step": round(float(t.get("preempted", 0)) / steps, 2),
        }
        for proc, t in sorted(timing.items())
    ]
    return {"hops": hops, "stages": stages, "processes": procs}


def format_breakdown(b: dict[str, Any]) -> str:
    """The three tables as text."""
    lines = ["  hop (latency: sender's stamp to receiver's callback)      p50 µs    p99 µs"]
    for i, h in enumerate(b["hops"]):
        tag = "" if i < CRITICAL else "  (beside the critical path)"
        lines.append(f"    {h['hop']:<28}{h['p50_us']:>28.1f}{h['p99_us']:>10.1f}{tag}")
    if b["hops"][:CRITICAL]:
        total = sum(h["p50_us"] for h in b["hops"][:CRITICAL])
        lines.append(f"    {'critical path, sum of p50s':<28}{total:>28.1f}")
    lines.append("  per message, p50 µs            decode   handler    encode       put")
    for r in b["stages"]:
        cells = "".join(f"{r[s]:>10.1f}" if s in r else f"{'':>10}" for s in STAGES)
        lines.append(f"    {r['process'] + ' ' + r['stream']:<26}{cells}")
    lines.append("  per process, per step       CPU µs   wake-ups  preempted")
    for p in b["processes"]:
        lines.append(
            f"    {p['process']:<24}{p['cpu_us_per_step']:>10.1f}{p['wakeups_per_step']:>11.2f}"
            f"{p['preempted_per_step']:>11.2f}"
        )
    return "\n".join(lines)
