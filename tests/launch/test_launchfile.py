"""Launch files: parsing a valid file, and a clear `LaunchError` for each kind of mistake."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from launch.launchfile import ROLE_MODULES, LaunchError, ProcessSpec, RunSpec, default_spec, load
from schemas.errors import BeccaError

ROLES = "\n".join(f"[process.{r}]" for r in ROLE_MODULES)

VALID = """
# a comment
[run]
name = "demo"
task = "grid1d"
steps = 2000
seed = 7

[process.world]
step_timeout_s = 5.0
[process.preprocess]
[process.reward]
[process.agent]
agent = "random"
internals_every = 0
[process.probe]
module = "launch.bench.pingpong"
sub = ["a", "b"]
verbose = true
quiet = false
"""


@pytest.fixture
def write(tmp_path):
    def write(text: str, name: str = "run.toml") -> Path:
        path = tmp_path / name
        path.write_text(textwrap.dedent(text))
        return path

    return write


def test_valid_file(write):
    path = write(VALID)
    spec = load(path)
    assert (spec.run, spec.task, spec.steps, spec.seed) == ("demo", "grid1d", 2000, 7)
    assert spec.source == str(path)
    assert [p.name for p in spec.processes] == ["world", "preprocess", "reward", "agent", "probe"]
    for role, module in ROLE_MODULES.items():
        assert spec.process(role).module == module
    assert spec.process("probe").module == "launch.bench.pingpong"
    assert spec.process("agent").args == {"agent": "random", "internals_every": 0}
    assert spec.process("world").args == {"step_timeout_s": 5.0}


def test_process_tables_become_flags(write):
    spec = load(write(VALID))
    assert spec.process("agent").argv() == ["--agent", "random", "--internals-every", "0"]
    assert spec.process("probe").argv() == ["--sub", "a", "b", "--verbose", "--no-quiet"]
    assert spec.process("reward").argv() == []


def test_defaults_and_fresh_run_id(write):
    path = write(ROLES)
    a, b = load(path), load(path)
    assert a.task == "grid1d" and a.steps == 10_000 and a.seed == 0
    assert a.run.startswith("grid1d-") and a.run != b.run


def test_overrides_replace_the_files_values_and_none_is_ignored(write):
    spec = load(write(VALID), {"steps": 50, "seed": None})
    assert spec.steps == 50 and spec.seed == 7


def test_the_documented_example_loads(write):
    """The format documented in launch/launchfile.py's docstring is a valid launch file."""
    import launch.launchfile as lf

    doc = lf.__doc__
    example = doc[doc.index("[run]") : doc.index("A process table")]
    spec = load(write(example))
    assert spec.run == "demo" and spec.process("agent").args == {"agent": "random"}


def _error(path: Path, *overrides) -> str:
    with pytest.raises(LaunchError) as e:
        load(path, *overrides)
    assert isinstance(e.value, BeccaError)
    return str(e.value)


def test_bad_toml(write):
    path = write("[run\nname = 'x'\n")
    msg = _error(path)
    assert str(path) in msg and "not valid TOML" in msg


def test_missing_file(tmp_path):
    msg = _error(tmp_path / "nope.toml")
    assert "cannot read launch file" in msg and "nope.toml" in msg


def test_unknown_task_lists_known(write):
    msg = _error(write(f'[run]\ntask = "nosuchtask"\n{ROLES}'))
    assert "unknown task 'nosuchtask'" in msg and "grid1d" in msg


@pytest.mark.parametrize("role", ROLE_MODULES)
def test_missing_role(write, role):
    text = "\n".join(f"[process.{r}]" for r in ROLE_MODULES if r != role)
    msg = _error(write(text))
    assert "missing" in msg and repr(role) in msg


def test_duplicate_process_tables_are_a_toml_error(write):
    msg = _error(write(ROLES + "\n[process.agent]\n"))
    assert "not valid TOML" in msg


def test_duplicate_names_in_a_spec():
    procs = [ProcessSpec(r, m) for r, m in ROLE_MODULES.items()] + [
        ProcessSpec("agent", "agent_proc.node")
    ]
    with pytest.raises(LaunchError, match=r"unique, repeated: \['agent'\]"):
        RunSpec("demo", "grid1d", 10, 0, procs).validate()


def test_unknown_module(write):
    msg = _error(write(ROLES + '\n[process.extra]\nmodule = "no_such_module"\n'))
    assert "'extra'" in msg and "module 'no_such_module' not found" in msg


def test_unknown_module_in_an_unknown_package(write):
    msg = _error(write(ROLES + '\n[process.extra]\nmodule = "no_such_pkg.nowhere"\n'))
    assert "module 'no_such_pkg.nowhere' not found" in msg


def test_role_with_an_unknown_module(write):
    text = ROLES.replace("[process.world]", '[process.world]\nmodule = "world_procs.nope_node"')
    assert "module 'world_procs.nope_node' not found" in _error(write(text))


def test_extra_process_needs_a_module(write):
    msg = _error(write(ROLES + "\n[process.recorder]\n"))
    assert "[process.recorder] needs a module" in msg


def test_unknown_top_level_table(write):
    msg = _error(write(ROLES + "\n[machines]\nlaptop = 'x'\n"))
    assert "unknown top-level tables ['machines']" in msg


def test_unknown_keys_in_run(write):
    msg = _error(write(f'[run]\nstep = 10\ntaks = "grid1d"\n{ROLES}'))
    assert "unknown keys in [run]: ['step', 'taks']" in msg


def test_process_must_be_a_table(write):
    msg = _error(write('[process]\nworld = "x"\n'))
    assert "[process.world] must be a table" in msg


@pytest.mark.parametrize("name", ["a/b", "demo*", "two words"])
def test_bad_run_name(write, name):
    assert "run name" in _error(write(f'[run]\nname = "{name}"\n{ROLES}'))


def test_empty_run_name_means_a_fresh_one(write):
    assert load(write(f'[run]\nname = ""\n{ROLES}')).run.startswith("grid1d-")


def test_bad_process_name(write):
    msg = _error(write(ROLES + '\n["process"."my probe"]\nmodule = "launch.bench.pingpong"\n'))
    assert "process name 'my probe'" in msg


@pytest.mark.parametrize("steps", [0, -5])
def test_steps_must_be_positive(write, steps):
    assert "steps must be ≥ 1" in _error(write(f"[run]\nsteps = {steps}\n{ROLES}"))


BAD_TYPES = [
    ('steps = "ten"', "steps"),
    ("steps = 1.5", "steps"),
    ('seed = "x"', "seed"),
    ("steps = [1]", "steps"),
]


@pytest.mark.parametrize("line,field", BAD_TYPES, ids=[b[0] for b in BAD_TYPES])
def test_bad_value_types_in_run(write, line, field):
    assert field in _error(write(f"[run]\n{line}\n{ROLES}"))


@pytest.mark.parametrize(
    "text", ["run = 5\n" + ROLES, "process = 5\n"], ids=["run-not-a-table", "process-not-a-table"]
)
def test_top_level_tables_must_be_tables(write, text):
    _error(write(text))


def test_run_id_override(write):
    assert load(write(VALID), {"run": "other"}).run == "other"


class TestDefaultSpec:
    def test_one_process_per_role(self):
        spec = default_spec("grid1d", "random", 100, 3, "myrun")
        assert [(p.name, p.module) for p in spec.processes] == list(ROLE_MODULES.items())
        assert (spec.run, spec.task, spec.steps, spec.seed) == ("myrun", "grid1d", 100, 3)
        assert spec.process("agent").args == {"agent": "random"}
        assert spec.source == "built-in"

    def test_agent_args(self):
        spec = default_spec(agent="becca", agent_args={"checkpoint": "x.becca"})
        assert spec.process("agent").args == {"agent": "becca", "checkpoint": "x.becca"}
        assert spec.process("agent").argv() == ["--agent", "becca", "--checkpoint", "x.becca"]

    def test_fresh_valid_run_ids(self):
        ids = {default_spec().run for _ in range(20)}
        assert len(ids) == 20

    def test_errors(self):
        with pytest.raises(LaunchError, match="unknown task 'nosuchtask'"):
            default_spec("nosuchtask")
        with pytest.raises(LaunchError, match="run name"):
            default_spec(run="a/b")
        with pytest.raises(LaunchError, match="steps must be"):
            default_spec(steps=0)

    def test_process_lookup(self):
        with pytest.raises(LaunchError, match="no process 'recorder'"):
            default_spec().process("recorder")


def test_a_moved_process_module_is_named_in_the_error(tmp_path):
    path = tmp_path / "old.toml"
    others = "\n".join(f"[process.{r}]" for r in ROLE_MODULES if r != "world")
    path.write_text(others + '\n[process.world]\nmodule = "world_procs.world_node"\n')
    with pytest.raises(LaunchError, match="it is 'world_procs.nodes.world' now"):
        load(path)


def test_a_renamed_package_is_named_in_the_error(tmp_path):
    path = tmp_path / "old.toml"
    roles = "\n".join(f"[process.{r}]" for r in ROLE_MODULES)
    path.write_text(roles + '\n[process.sim]\nmodule = "bridge.vehicle_sim"\n')
    with pytest.raises(
        LaunchError, match="'bridge.vehicle_sim' not found; it is 'mavlink.vehicle_sim'"
    ):
        load(path)
