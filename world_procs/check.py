"""The conformance check of a task: what it must satisfy to run as world, preprocess and reward.

`check_task` is the public face of the conformance tests (`tests/world/test_conformance.py`
calls it for every registered task, and `becca check TASK` runs it for yours), in the manner of
Gymnasium's `check_env`: the declaration agrees with the world it makes; every observation,
sensor vector, basic-feature vector, reward, command and oracle action fits its spec, is finite
and has no extra keys; the run's own messages, and the world's scene if it has one (which names
the rows of its body poses), pass the wire's validation; the same seed gives the same
trajectory, in a fresh task and after a reset; a world's snapshot (`World.state`), loaded into
a fresh world, gives the same future as the world it was taken from; `close()` is idempotent.
The trajectories are stepped by the one in-process loop (`inprocess.rollout`) with a fixed
action sequence: nothing, everything, each channel alone, then random ones; the snapshot's
check steps its two worlds by hand (`check_snapshot` says why).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import tyro

from runtime.plain import seal, unseal
from schemas.errors import BeccaError
from schemas.interface import Interface
from schemas.messages import (
    Action,
    Command,
    Observation,
    Reward,
    Sensors,
    WorldScene,
    decode,
    encode,
)
from schemas.scene import BODY_XYZ

from .base import Arrays, Task, TaskSpec
from .inprocess import Step, rollout
from .registry import spec as declaration_of

__all__ = [
    "STEPS",
    "Check",
    "TaskCheckFailed",
    "actions_for",
    "check_snapshot",
    "check_task",
    "trajectory",
]

STEPS = 60
"""Steps per trajectory: enough to try every kind of action below, small enough for MuJoCo."""


class TaskCheckFailed(BeccaError, AssertionError):
    """A task breaks the contract a run relies on; the message says where and how."""


def _require(ok: bool, what: str) -> None:
    if not ok:
        raise TaskCheckFailed(what)


def actions_for(n_actions: int, rng: np.random.Generator, steps: int = STEPS) -> list[np.ndarray]:
    """Edge cases first (nothing, everything, each channel alone), then random in [0, 1]."""
    out = [np.zeros(n_actions), np.ones(n_actions)]
    out += [np.eye(n_actions)[i] for i in range(n_actions)]
    while len(out) < steps:
        out.append(
            rng.random(n_actions) if len(out) % 2 else (rng.random(n_actions) < 0.3).astype(float)
        )
    return out[:steps]


def _check_arrays(what: str, arrays: Any, specs: dict[str, Any]) -> None:
    _require(isinstance(arrays, dict), f"{what} must be a dict of named arrays")
    _require(
        arrays.keys() == specs.keys(), f"{what} keys {sorted(arrays)} != spec keys {sorted(specs)}"
    )
    for k, spec in specs.items():
        _require(isinstance(arrays[k], np.ndarray), f"{what}[{k!r}] is {type(arrays[k]).__name__}")
        try:
            spec.validate(arrays[k])  # shape, dtype, finiteness (and bounds for bounded specs)
        except ValueError as e:
            raise TaskCheckFailed(f"{what}: {e}") from None


def _check_unit_vector(what: str, v: Any, n: int) -> None:
    _require(
        isinstance(v, np.ndarray) and v.shape == (n,),
        f"{what} shape {getattr(v, 'shape', None)} != ({n},)",
    )
    _require(v.dtype.kind == "f", f"{what} dtype {v.dtype}")
    _require(bool(np.isfinite(v).all()), f"{what} not finite: {v}")
    _require(v.min(initial=0.0) >= 0.0 and v.max(initial=1.0) <= 1.0, f"{what} outside [0, 1]: {v}")


def _check_wire(iface: Interface, s: Step) -> None:
    """The run's own messages pass decoding against the run's interface."""
    head = dict(run="conformance", step=s.k, sender="check")
    for msg in (
        Observation(**head, arrays=s.obs),
        Sensors(**head, values=s.sensors, basic=s.basic),
        Reward(**head, value=s.reward),
        Action(**head, values=s.action),
        Command(**head, arrays=s.command),
    ):
        try:
            decode(encode(msg), type(msg), iface)
        except BeccaError as e:
            raise TaskCheckFailed(f"{msg.SCHEMA}({s.k}) is refused on the wire: {e}") from None


def _check_step(task: Task, iface: Interface, s: Step) -> None:
    """Everything one step of a run carries fits the task's specs and the wire."""
    world = task.world
    _check_arrays(f"obs({s.k})", s.obs, world.obs_spec)
    _check_unit_vector(f"sensors({s.k})", s.sensors, iface.n_sensors)
    _check_unit_vector(f"basic({s.k})", s.basic, iface.n_basic)
    _require(isinstance(s.reward, float), f"reward({s.k}) is {type(s.reward).__name__}")
    _require(bool(np.isfinite(s.reward)) and -1.0 <= s.reward <= 1.0, f"reward({s.k}) = {s.reward}")
    _check_arrays(f"command({s.k})", s.command, world.command_spec)
    _check_wire(iface, s)
    if task.oracle is not None:
        _check_unit_vector(
            f"oracle action({s.k})", np.asarray(task.oracle(s.obs), dtype=float), iface.n_actions
        )


def trajectory(
    task: Task, seed: int, actions: list[np.ndarray], check: bool
) -> list[tuple[Arrays, np.ndarray, float]]:
    """Steps the task as a lockstep run does; with `check`, checks every value on the way.

    Returns:
        (obs, sensors, reward) of each step, copied.

    Raises:
        TaskCheckFailed: With `check`, the first value that breaks the contract.
    """
    iface = task.interface()
    todo = iter(actions)
    out: list[tuple[Arrays, np.ndarray, float]] = []

    def record(s: Step) -> None:
        if check:
            _check_step(task, iface, s)
        out.append(({n: a.copy() for n, a in s.obs.items()}, s.sensors.copy(), s.reward))

    rollout(task, len(actions), seed, act=lambda obs, inputs, reward: next(todo), on_step=record)
    return out


def _check_declaration(declared: TaskSpec, task: Task) -> Interface:
    """The declaration's interface is the world's, and its names, family and specs are sound."""
    before = declared.interface()
    task.world  # noqa: B018 - made now, so the interface below is read from it
    iface = task.interface()
    _require(
        before == iface,
        f"task {declared.name!r}: the declared interface differs from the world's: {before}"
        f" != {iface} (the preprocessing and reward processes read the declaration)",
    )
    _require(task.name == declared.name, f"task calls itself {task.name!r}, not {declared.name!r}")
    _require(iface.n_sensors >= 1 and iface.n_actions >= 1, f"no sensors or actions: {iface}")
    pre = task.preprocess
    _require(
        iface.sensor_names == tuple(pre.sensor_names)
        and len(set(iface.sensor_names)) == iface.n_sensors,
        f"sensor names must be unique, one per sensor: {pre.sensor_names}",
    )
    _require(
        iface.action_names == tuple(pre.action_names)
        and len(set(iface.action_names)) == iface.n_actions,
        f"action names must be unique, one per action: {pre.action_names}",
    )
    _require(
        bool(iface.family) and iface.family == task.world.family,
        f"the world needs a family (recorded in checkpoints), got {iface.family!r}",
    )
    for spec_name, spec in {**task.world.obs_spec, **task.world.command_spec}.items():
        _require(spec.name == spec_name, f"spec {spec_name!r} calls itself {spec.name!r}")
    _check_scene(task)
    return iface


def _check_scene(task: Task) -> None:
    """The world's scene, if it has one, passes the wire and names the rows of its body poses."""
    scene = task.world.scene()
    if scene is None:
        return
    msg = WorldScene(run="conformance", step=0, sender="check", scene=scene)
    try:
        back = decode(encode(msg), WorldScene)
    except BeccaError as e:
        raise TaskCheckFailed(f"the world's scene is refused on the wire: {e}") from None
    _require(back.scene == scene, "the world's scene does not come back the same from the wire")
    poses = task.world.obs_spec.get(BODY_XYZ)
    if poses is not None:
        _require(
            tuple(scene.bodies) == poses.labels,
            f"the scene's bodies {tuple(scene.bodies)} are not the rows of {BODY_XYZ} "
            f"{poses.labels}",
        )


def check_snapshot(
    declared: TaskSpec, seed: int, actions: list[np.ndarray], task: Task | None = None
) -> int:
    """A snapshot taken halfway through, loaded into a fresh world, gives the same future.

    The state goes through the bytes a snapshot file holds (`runtime.plain`), and the fresh
    world is reset with the same seed first, as a restarted world process does. It steps the
    two worlds by hand, not through `rollout`: the restored world goes on from its loaded state
    (`rollout` begins with a reset), in step with the one it was taken from, and only the
    worlds and the reward take part (the commands are made once, up front).

    Args:
        declared: The task's declaration, which makes the fresh world.
        seed: Seed of the trajectory.
        actions: The trajectory's actions.
        task: A task of `declared` to take the snapshot from (default: a new one).

    Returns:
        The steps compared after the snapshot; 0 for a world that gives no state (its restarts
        replay from the seed).

    Raises:
        TaskCheckFailed: An observation or reward after the snapshot differs.
    """
    half = len(actions) // 2
    going = task or declared()
    try:
        world, calc = going.world, going.reward
        world.reset(seed=seed)
        commands = [going.preprocess.command(a) for a in actions]
        for command in commands[:half]:
            world.step(command)
        state = world.state()
        if state is None:
            return 0
        stored = unseal(seal(state, "check", 1), "check", 1, "world state", declared.name)
        with declared() as restored:
            restored.world.reset(seed=seed)
            restored.world.load_state(stored)
            for k, command in enumerate(commands[half:], half + 1):
                o1, o2 = world.step(command), restored.world.step(command)
                for n in o1:
                    _require(
                        np.array_equal(o1[n], o2[n]),
                        f"obs({k})[{n!r}] differs after a snapshot at step {half} was loaded",
                    )
                r1, r2 = calc.reward(o1), restored.reward.reward(o2)
                _require(r1 == r2, f"reward({k}) differs after a snapshot: {r1} != {r2}")
    finally:
        if task is None:
            going.close()
    return len(commands) - half


def check_task(name: str, seed: int = 0, steps: int = STEPS) -> int:
    """Checks task `name` (a registered id, or `module:make_task`) against the contract.

    Args:
        name: The task.
        seed: Seed of the trajectories.
        steps: Steps per trajectory.

    Returns:
        The number of steps checked.

    Raises:
        TaskCheckFailed: The first thing that breaks the contract.
        TaskNotFound: No such task.
        ImportError: The task needs a package that is not installed.
    """
    try:
        declared = declaration_of(name)
    except TypeError as e:  # a `module:make_task` that names something else
        raise TaskCheckFailed(str(e)) from None
    task = declared()
    iface = _check_declaration(declared, task)
    actions = actions_for(iface.n_actions, np.random.default_rng(seed), steps)
    first = trajectory(task, seed, actions, check=True)
    with declared() as fresh:  # a fresh task, the same seed
        again = trajectory(fresh, seed, actions, check=False)
    for k, ((o1, s1, r1), (o2, s2, r2)) in enumerate(zip(first, again, strict=True)):
        _require(o1.keys() == o2.keys(), f"obs({k}) keys differ for the same seed")
        for n in o1:
            _require(np.array_equal(o1[n], o2[n]), f"obs({k})[{n!r}] differs for the same seed")
        _require(np.array_equal(s1, s2), f"sensors({k}) differ for the same seed")
        _require(r1 == r2, f"reward({k}) differs for the same seed: {r1} != {r2}")
    reset_again = trajectory(task, seed, actions, check=False)  # the same task, reset
    _require(
        [r for *_, r in reset_again] == [r for *_, r in first],
        "reset(seed) does not restart the trajectory",
    )
    after_snapshot = check_snapshot(declared, seed, actions, task)
    task.close()
    task.close()  # idempotent
    return 3 * steps + after_snapshot


@dataclass
class Check:
    """Check tasks against the contract a run relies on (the conformance tests' checks).

    Specs, ranges, finiteness, no extra keys, the wire accepting what the task produces, the same
    seed giving the same trajectory, a snapshot giving the same future, the declared interface
    being the world's. A task is a
    registered id or, for one not registered yet, `module:make_task`.
    """

    tasks: tyro.conf.Positional[tuple[str, ...]] = ()
    """Tasks to check (default: every registered task)."""
    seed: int = 0
    """Seed of the trajectories."""
    steps: int = STEPS
    """Steps per trajectory."""

    def main(self) -> int:
        """Checks each task and prints ok or what is wrong; returns 1 if any failed."""
        from .registry import names

        failed = 0
        for name in self.tasks or names():
            t0 = time.perf_counter()
            try:
                n = check_task(name, self.seed, self.steps)
            except (TaskCheckFailed, ImportError) as e:
                failed += 1
                print(f"{name}: FAILED: {e}")
                continue
            print(f"{name}: ok ({n} steps checked in {time.perf_counter() - t0:.1f} s)")
        return 1 if failed else 0
