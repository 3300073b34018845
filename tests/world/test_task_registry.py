import pytest

from schemas.errors import BeccaError
from world_procs import Task, TaskNotFound, make, names
from world_procs.registry import TASKS, spec


def test_names_sorted_and_include_grid1d():
    assert names() == sorted(TASKS)
    assert "grid1d" in names()


def test_entry_points_are_lazy_strings():
    for name, entry in TASKS.items():
        module, sep, func = entry.partition(":")
        assert sep and module and func, name


def test_make_builds_a_fresh_task_each_time():
    a, b = make("grid1d"), make("grid1d")
    assert isinstance(a, Task) and a.name == "grid1d"
    assert a.world is not b.world


@pytest.mark.parametrize("typo", ["grid1", "grid1dd", "Grid1d", "grid1D"])
def test_unknown_id_suggests_the_closest(typo):
    with pytest.raises(TaskNotFound) as e:
        make(typo)
    msg = str(e.value)
    assert f"no task {typo!r}" in msg
    assert "did you mean 'grid1d'?" in msg
    assert "known: " in msg and "grid1d" in msg.split("known: ")[1]


def test_unknown_id_without_a_close_match():
    with pytest.raises(TaskNotFound) as e:
        make("mujoco-humanoid-xyz")
    assert "did you mean" not in str(e.value)
    assert "known: " in str(e.value)


def test_task_not_found_is_a_becca_key_error_with_a_readable_message():
    with pytest.raises(BeccaError):
        make("nope")
    with pytest.raises(KeyError):
        make("nope")
    try:
        make("nope")
    except TaskNotFound as e:
        assert str(e).startswith("no task 'nope'")  # not KeyError's quoted repr


def test_a_declared_task_makes_only_the_parts_asked_for(monkeypatch):
    """The preprocessing and reward processes never load the world's MuJoCo model, the world
    process loads it once, and the interface needs none of it."""
    pytest.importorskip("mujoco", reason="MuJoCo worlds need the mujoco package")
    import world_procs.mujoco.physics as physics

    loaded = []
    real = physics.load_model
    monkeypatch.setattr(physics, "load_model", lambda f: loaded.append(f) or real(f))
    task = make("handeye")
    declared = task.interface()
    assert task.preprocess and task.reward and loaded == []
    assert task.world is task.world and loaded == ["handeye.xml"]
    assert task.interface() == declared
    task.close()


def test_a_gym_reward_calculator_makes_no_environment(monkeypatch):
    gymnasium = pytest.importorskip("gymnasium", reason="gym: tasks need gymnasium")
    made = []
    real = gymnasium.make
    monkeypatch.setattr(gymnasium, "make", lambda *a, **k: made.append(a) or real(*a, **k))
    task = make("gym:FrozenLake-v1")
    assert task.reward.reward is not None and made == []
    task.interface()  # Gymnasium declares spaces on an instance: one is made and closed
    assert len(made) == 1
    task.world  # noqa: B018
    assert len(made) == 2
    task.close()


@pytest.mark.parametrize("name", ["grid1d", "handeye", "gym:FrozenLake-v1"])
def test_the_reward_process_checks_observations_without_a_preprocessing(name, monkeypatch):
    """It decodes only observations: their specs come from the declaration, no preprocessing."""
    if name.startswith("gym:"):
        pytest.importorskip("gymnasium", reason="gym: tasks need gymnasium")
    declared = spec(name)
    full = declared.interface()

    def no_preprocessing():
        raise AssertionError("the reward process made a preprocessing")

    monkeypatch.setattr(declared, "preprocess", no_preprocessing)  # what make_preprocess calls
    seen = declared.observation_interface()
    assert (seen.obs_spec, seen.command_spec, seen.family) == (
        full.obs_spec,
        full.command_spec,
        full.family,
    )
    assert (seen.n_sensors, seen.n_actions) == (0, 0)
