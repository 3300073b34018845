"""One conformance check, applied to every registered task (dm_env test_utils / Gymnasium
test_envs style): spec conformance, ranges, finiteness, no extra keys, the wire accepting what
the task produces, and the same seed giving the same trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from schemas.interface import Interface
from schemas.messages import Action, Command, Observation, Reward, Sensors, decode, encode
from world_procs.base import Task
from world_procs.registry import make, names

STEPS = 60
"""Steps per trajectory: enough to hit every kind of action below, small enough for MuJoCo."""


def _make(name: str) -> Task:
    try:
        return make(name)
    except ImportError as e:  # an optional dependency (MuJoCo, pymavlink) is not installed
        pytest.skip(f"task {name!r} needs a missing dependency: {e}")


def _actions(n_actions: int, rng: np.random.Generator) -> list[np.ndarray]:
    """Edge cases first (nothing, everything, each channel alone), then random in [0, 1]."""
    out = [np.zeros(n_actions), np.ones(n_actions)]
    out += [np.eye(n_actions)[i] for i in range(n_actions)]
    while len(out) < STEPS:
        out.append(
            rng.random(n_actions) if len(out) % 2 else (rng.random(n_actions) < 0.3).astype(float)
        )
    return out[:STEPS]


def _check_arrays(what: str, arrays: dict, specs: dict) -> None:
    assert isinstance(arrays, dict), f"{what} must be a dict of named arrays"
    assert arrays.keys() == specs.keys(), (
        f"{what} keys {sorted(arrays)} != spec keys {sorted(specs)}"
    )
    for k, spec in specs.items():
        assert isinstance(arrays[k], np.ndarray), f"{what}[{k!r}] is {type(arrays[k]).__name__}"
        spec.validate(arrays[k])  # shape, dtype, finiteness (and bounds for bounded specs)


def _check_unit_vector(what: str, v: np.ndarray, n: int) -> None:
    assert isinstance(v, np.ndarray) and v.shape == (n,), (
        f"{what} shape {getattr(v, 'shape', None)} != ({n},)"
    )
    assert v.dtype.kind == "f", f"{what} dtype {v.dtype}"
    assert np.isfinite(v).all(), f"{what} not finite: {v}"
    assert v.min(initial=0.0) >= 0.0 and v.max(initial=1.0) <= 1.0, f"{what} outside [0, 1]: {v}"


def _check_wire(iface: Interface, k: int, obs, sensors, basic, reward, action, cmd) -> None:
    """The run's own messages pass decoding against the run's interface."""
    head = dict(run="conformance", step=k, sender="test")
    for msg in (
        Observation(**head, arrays=obs),
        Sensors(**head, values=sensors, basic=basic),
        Reward(**head, value=reward),
        Action(**head, values=action),
        Command(**head, arrays=cmd),
    ):
        decode(encode(msg), type(msg), iface)


def trajectory(task: Task, seed: int, actions: list[np.ndarray], check: bool) -> list:
    """Steps the task as a lockstep run does; with `check`, checks every value on the way."""
    iface = task.interface()
    world, pre, calc = task.world, task.preprocess, task.reward
    out = []
    obs = world.reset(seed=seed)
    for k, action in enumerate(actions):
        sensors, basic, reward = pre.sensors(obs), pre.basic(obs), calc.reward(obs)
        cmd = pre.command(action)
        if check:
            _check_arrays(f"obs({k})", obs, world.obs_spec)
            _check_unit_vector(f"sensors({k})", sensors, iface.n_sensors)
            _check_unit_vector(f"basic({k})", basic, iface.n_basic)
            assert isinstance(reward, float), f"reward({k}) is {type(reward).__name__}"
            assert np.isfinite(reward) and -1.0 <= reward <= 1.0, f"reward({k}) = {reward}"
            _check_arrays(f"command({k})", cmd, world.command_spec)
            _check_wire(iface, k, obs, sensors, basic, reward, action, cmd)
            if getattr(task, "oracle", None) is not None:
                _check_unit_vector(
                    f"oracle action({k})",
                    np.asarray(task.oracle(obs), dtype=float),
                    iface.n_actions,
                )
        out.append(({n: a.copy() for n, a in obs.items()}, sensors.copy(), reward))
        obs = world.step(cmd)
    return out


def check_task(name: str, seed: int = 0) -> None:
    """Everything a registered task must satisfy to run as world, preprocess and reward processes."""
    task = _make(name)
    iface = task.interface()
    assert task.name == name
    assert iface.n_sensors >= 1 and iface.n_actions >= 1
    assert (
        iface.sensor_names == task.preprocess.sensor_names
        and len(set(iface.sensor_names)) == iface.n_sensors
    )
    assert (
        iface.action_names == task.preprocess.action_names
        and len(set(iface.action_names)) == iface.n_actions
    )
    assert iface.family and iface.family == task.world.family
    assert iface.obs_spec.keys() == task.world.obs_spec.keys()
    assert iface.command_spec.keys() == task.world.command_spec.keys()
    for spec_name, spec in {**task.world.obs_spec, **task.world.command_spec}.items():
        assert spec.name == spec_name, f"spec {spec_name!r} calls itself {spec.name!r}"

    actions = _actions(iface.n_actions, np.random.default_rng(seed))
    first = trajectory(task, seed, actions, check=True)
    again = trajectory(_make(name), seed, actions, check=False)  # a fresh task, the same seed
    for k, ((o1, s1, r1), (o2, s2, r2)) in enumerate(zip(first, again, strict=True)):
        assert o1.keys() == o2.keys()
        for n in o1:
            np.testing.assert_array_equal(
                o1[n], o2[n], err_msg=f"obs({k})[{n!r}] differs for the same seed"
            )
        np.testing.assert_array_equal(s1, s2, err_msg=f"sensors({k}) differ for the same seed")
        assert r1 == r2, f"reward({k}) differs for the same seed"
    reset_again = trajectory(task, seed, actions, check=False)  # the same task object, reset
    assert [r for *_, r in reset_again] == [r for *_, r in first], (
        "reset(seed) does not restart the trajectory"
    )

    task.world.close()
    task.world.close()  # idempotent


@pytest.mark.parametrize("name", names(), ids=names())
def test_task_conforms(name):
    check_task(name, seed=0)


@pytest.mark.parametrize("name", names(), ids=names())
def test_task_conforms_for_another_seed(name):
    check_task(name, seed=12345)


def test_the_check_catches_a_broken_task():
    """The conformance check itself fails on a task that breaks the contract."""
    task = make("grid1d")

    class OutOfRange(type(task.preprocess)):
        def sensors(self, obs):
            return super().sensors(obs) * 2.0

    bad = Task("grid1d", task.world, OutOfRange(), task.reward)
    with pytest.raises(AssertionError, match=r"outside \[0, 1\]"):
        trajectory(bad, 0, _actions(8, np.random.default_rng(0)), check=True)
