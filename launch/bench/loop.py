"""`becca bench loop`: what the transport costs per step.

Measures, in one invocation, grid1d with the random agent (a) in one process with no
transport, (b) as separate processes over Zenoh, as `becca run` starts them, and (c) a raw
Zenoh ping-pong over the same four hops as the loop's critical path, and prints steps/s for each
and the per-step transport overhead of (b) over (a) against the raw floor (c). (b) runs as `becca
run` does by default, which times the run's first seconds on one CPU and where the OS puts it
and keeps the faster (`launch.placement_trial`), and with each placement forced: the loop
pinned to one CPU, and left to the OS (`--no-pin`); for each, where a step went, from its
processes' own timers (`launch.bench.breakdown`). With targets on, the other runs the loop's
targets name (BECCA on grid1d and arm1d) the same three ways, each beside its target.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..placement import PinPolicy, describe_placement
from .breakdown import breakdown, format_breakdown
from .host import describe, format_host, reference_speed

__all__ = ["BenchLoop", "bench_loop", "medians"]

PING_BYTES = 160
"""About the size of a grid1d observation message."""
HOPS = ("obs", "sensors", "action", "command")
"""The loop's critical path: world → preprocess → agent → preprocess → world."""
PINGPONG_STALL_S = 15.0
"""The ping-pong has failed when no ping came back for this long (a round trip takes < 1 ms)."""


@dataclass
class BenchLoop:
    """Steps/s of the lockstep loop against its floor, where a step's time goes, and the targets.

    grid1d with the random agent in one process, over Zenoh and as a raw Zenoh ping-pong; each
    hop's latency and each message's Python time; and the loop's targets side by side. See
    launch/bench/loop.py.
    """

    steps: int = 10_000
    """Steps of each measurement: `becca run`'s default, so that the default placement's figure
    holds the placement trial's first seconds (`launch.placement_trial`) as a user's run does."""
    targets: bool = True
    """Also run the targets' other runs (BECCA on grid1d, arm1d with the random agent and with
    BECCA) and print every target beside its figure."""
    rounds: int = 3
    """Runs of each measurement, interleaved; the median is given (one run on a shared virtual
    machine can be a third off)."""
    json: bool = False
    """Print the numbers as JSON on the last line."""

    def main(self) -> int:
        """Runs the measurements and prints them; returns the exit code."""
        if self.rounds < 1:
            raise SystemExit(f"--rounds must be at least 1, got {self.rounds}")
        result = bench_loop(self.steps, targets=self.targets, rounds=self.rounds)
        if self.json:
            print(json.dumps(result))
        return 0


def _inprocess(steps: int) -> float:
    from agent_proc.agents import make_agent
    from world_procs.inprocess import run_inprocess
    from world_procs.registry import make

    task = make("grid1d")
    agent = make_agent("random", task.interface(), seed=0)
    t0 = time.perf_counter()
    run_inprocess(task, agent, steps, seed=0)
    return steps / (time.perf_counter() - t0)


def _distributed(
    steps: int, task: str = "grid1d", agent: str = "random", pin: PinPolicy = "measured"
) -> tuple[float, dict[str, Any]]:
    from ..launchfile import default_spec
    from ..supervisor import Supervisor, SupervisorConfig

    spec = default_spec(task, agent, steps, seed=0)
    cfg = SupervisorConfig(progress=False, echo_logs=False, pin=pin)
    summary = Supervisor(spec, cfg).run()
    return summary["steps_per_s"], summary


def _pingpong(steps: int) -> float:
    import zenoh

    from runtime.zenoh_config import ZenohSettings, build_config, free_port

    port = free_port()
    own = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), multicast=False)
    kids = ZenohSettings(
        connect=(f"tcp/127.0.0.1:{port}",), listen=("tcp/127.0.0.1:0",), multicast=False
    )
    k = [f"bench/pp/{h}" for h in HOPS]
    relays = {  # preprocess relays two hops, the agent one, as in the loop
        "preprocess": (k[0:3:2], k[1:4:2]),
        "agent": ((k[1],), (k[2],)),
    }
    procs = []
    with zenoh.open(build_config(own)) as session:
        alive: set[str] = set()
        session.liveliness().declare_subscriber(
            "bench/pp/@alive/*", lambda s: alive.add(str(s.key_expr)), history=True
        )
        for name, (subs, pubs) in relays.items():
            cmd = [
                sys.executable,
                "-m",
                "launch.bench.pingpong",
                "--sub",
                *subs,
                "--pub",
                *pubs,
                "--alive",
                f"bench/pp/@alive/{name}",
                *kids.to_args(),
            ]
            procs.append(subprocess.Popen(cmd, stdin=subprocess.DEVNULL))
        try:
            deadline = time.monotonic() + 30
            while len(alive) < len(relays):
                if time.monotonic() > deadline:
                    raise RuntimeError("ping-pong relays never came up")
                time.sleep(0.01)
            pub = session.declare_publisher(k[0], congestion_control=zenoh.CongestionControl.BLOCK)
            count = [0]
            done = threading.Event()
            started = threading.Event()
            measuring = threading.Event()
            payload = bytes(PING_BYTES)

            def on_back(_sample: zenoh.Sample) -> None:
                if not measuring.is_set():  # a warm-up ping ends here: one ping circulates
                    started.set()
                    return
                count[0] += 1
                if count[0] >= steps:
                    done.set()
                else:
                    pub.put(payload)

            session.declare_subscriber(k[3], on_back)
            deadline = time.monotonic() + PINGPONG_STALL_S
            while not started.is_set():  # routes may still be forming: ping until one returns
                if time.monotonic() > deadline:
                    raise RuntimeError(f"no ping came back within {PINGPONG_STALL_S:g} s")
                pub.put(payload)
                started.wait(0.2)
            time.sleep(0.2)  # the other warm-up pings, if several went out, come back first
            measuring.set()
            t0 = time.perf_counter()
            pub.put(payload)
            seen = 0
            while not done.wait(PINGPONG_STALL_S):
                if count[0] == seen:
                    raise RuntimeError(
                        f"ping-pong stalled after {seen} of {steps} round trips: none came back"
                        f" for {PINGPONG_STALL_S:g} s"
                    )
                seen = count[0]
            rate = steps / (time.perf_counter() - t0)
            time.sleep(0.05)  # a second ping in flight would come back by now
            if count[0] != steps:
                raise RuntimeError(f"{count[0] - steps} more pings circulated than the one timed")
            return rate
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                try:
                    p.wait(PINGPONG_STALL_S)
                except subprocess.TimeoutExpired:  # a relay stuck in its close must not hang us
                    p.kill()
                    p.wait()


def _cpu_ticks() -> tuple[int, int] | None:
    """(stolen, all) CPU ticks of the whole host so far, from /proc/stat; None elsewhere.

    On a virtual machine the hypervisor's other guests take ("steal") CPU time: every rate
    here is then lower than the machine gives when it has its cores to itself.
    """
    try:
        with open("/proc/stat") as f:
            ticks = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    return (ticks[7], sum(ticks[:8])) if len(ticks) >= 8 else None


def medians(runs: list[Callable[[], Any]], rounds: int) -> list[Any]:
    """Each of `runs` `rounds` times, interleaved (A, B, A, B…), and the median result of each.

    A run returns a rate, or (rate, summary): the summary of the median run comes with it.
    """
    results: list[list[Any]] = [[] for _ in runs]
    for _ in range(rounds):
        for run, out in zip(runs, results, strict=True):
            out.append(run())
    rate = lambda r: r[0] if isinstance(r, tuple) else r  # noqa: E731
    return [sorted(out, key=rate)[len(out) // 2] for out in results]


TARGETS = (
    ("grid1d, random agent, over Zenoh", "grid1d", "random", 2_000),
    ("grid1d, BECCA agent (becca run)", "grid1d", "becca", 1_500),
    ("arm1d, BECCA agent (becca run)", "arm1d", "becca", 1_000),
)
"""(label, task, agent, steps/s the loop should reach on a 2-core machine)."""
OVERHEAD_TARGET = 2.0
"""The transport's cost per step should be at most this many times the raw Zenoh floor."""


def bench_loop(
    steps: int = 5_000, verbose: bool = True, targets: bool = True, rounds: int = 1
) -> dict[str, Any]:
    """Runs the measurements and returns (and prints) steps/s, overheads in µs and the breakdown.

    Each figure is the median of `rounds` interleaved runs; a breakdown is its median run's.
    """
    host = describe()
    ticks_at_start = _cpu_ticks()
    (inproc, (dist, summary), (pinned, pinned_summary), (free, free_summary), raw) = medians(
        [
            lambda: _inprocess(steps),
            lambda: _distributed(steps),
            lambda: _distributed(steps, pin="always"),
            lambda: _distributed(steps, pin="never"),
            lambda: _pingpong(steps),
        ],
        rounds,
    )
    floor_us = 1e6 / raw

    def over_floor(rate: float) -> float:
        return round((1e6 / rate - 1e6 / inproc) / floor_us, 2)

    overhead_us = 1e6 / dist - 1e6 / inproc
    result: dict[str, Any] = {
        "steps": steps,
        "rounds": rounds,
        "inprocess_steps_per_s": round(inproc, 1),
        "distributed_steps_per_s": round(dist, 1),
        "raw_pingpong_steps_per_s": round(raw, 1),
        "overhead_us_per_step": round(overhead_us, 1),
        "raw_floor_us_per_step": round(floor_us, 1),
        "overhead_over_floor": over_floor(dist),
        "first_step_s": summary["first_step_s"],
        "placement": summary.get("placement"),
        "breakdown": breakdown(summary),
        "pinned_steps_per_s": round(pinned, 1),
        "pinned_overhead_over_floor": over_floor(pinned),
        "pinned_breakdown": breakdown(pinned_summary),
        "unpinned_steps_per_s": round(free, 1),
        "unpinned_overhead_over_floor": over_floor(free),
        "unpinned_breakdown": breakdown(free_summary),
    }
    if verbose:
        print(
            f"grid1d + random agent, {steps} steps each, 4 hops on the critical path"
            f"{f', median of {rounds} interleaved runs' if rounds > 1 else ''}\n"
            f"  (a) one process, no transport   {inproc:10.0f} steps/s\n"
            f"  (b) processes over Zenoh        {dist:10.0f} steps/s   first step {summary['first_step_s']:.2f} s after launch\n"
            f"      placed as by default: {describe_placement(summary.get('placement') or {})}\n"
            f"  (c) raw Zenoh ping-pong, 4 hops {raw:10.0f} round trips/s\n"
            f"  transport overhead {overhead_us:.1f} µs/step vs raw floor {floor_us:.1f} µs/step "
            f"({result['overhead_over_floor']:.2f}× the floor)\n"
            f"where a step of (b) goes\n{format_breakdown(result['breakdown'])}\n"
            f"  (b') the loop pinned to one CPU: {pinned:.0f} steps/s, "
            f"overhead {result['pinned_overhead_over_floor']:.2f}× the floor\n"
            f"{format_breakdown(result['pinned_breakdown'])}\n"
            f"  (b'') with --no-pin (the OS places the processes): {free:.0f} steps/s, "
            f"overhead {result['unpinned_overhead_over_floor']:.2f}× the floor\n"
            f"{format_breakdown(result['unpinned_breakdown'])}",
            flush=True,
        )
    if targets:
        result["targets"] = []
        for label, task, agent, want in TARGETS:
            if (task, agent) == ("grid1d", "random"):  # it ran above
                rates = (dist, pinned, free)
            else:
                rates = medians(
                    [
                        lambda t=task, a=agent, p=p: _distributed(steps, t, a, p)[0]
                        for p in ("measured", "always", "never")
                    ],
                    rounds,
                )
            rate = rates[0]
            result["targets"].append(
                {
                    "run": label,
                    "steps_per_s": round(rate, 1),
                    "pinned_steps_per_s": round(rates[1], 1),
                    "unpinned_steps_per_s": round(rates[2], 1),
                    "target": want,
                    "met": rate >= want,
                }
            )
            if verbose:
                if len(result["targets"]) == 1:
                    print(
                        "targets (this machine)              default   pinned   --no-pin   target"
                    )
                print(
                    f"  {label:<34}{rate:>9.0f}{rates[1]:>9.0f}{rates[2]:>11.0f}   ≥ {want:,} "
                    f"steps/s  {'met' if rate >= want else 'NOT met'}",
                    flush=True,
                )
        ratio = result["overhead_over_floor"]
        result["overhead_target_met"] = ratio <= OVERHEAD_TARGET
        if verbose:
            print(
                f"  {'overhead over the raw floor':<34}{ratio:>8.2f}×"
                f"{result['pinned_overhead_over_floor']:>8.2f}×"
                f"{result['unpinned_overhead_over_floor']:>10.2f}×   ≤ {OVERHEAD_TARGET:g}×  "
                f"{'met' if ratio <= OVERHEAD_TARGET else 'NOT met'}"
            )
    ticks = _cpu_ticks()
    if ticks is not None and ticks_at_start is not None:
        stolen, total = (a - b for a, b in zip(ticks, ticks_at_start, strict=True))
        result["stolen_cpu_share"] = round(stolen / max(total, 1), 3)
        if verbose:
            print(
                f"CPU time taken by the hypervisor's other guests during these runs (steal, "
                f"/proc/stat): {100 * result['stolen_cpu_share']:.0f}%"
            )
    result["host"] = {**host, "after": reference_speed()}
    if verbose:
        print(format_host(result["host"]))
    return result
