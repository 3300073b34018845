"""Gymnasium task ids, `gym:[MODULE:]ENV_ID[(KEY=VALUE, ...)]`: parsed, checked, spelled one way.

The id says everything `gymnasium.make` is given, so a run is repeated from its log:

- `gym:CartPole-v1`: an environment Gymnasium registers itself;
- `gym:minigrid:MiniGrid-Empty-5x5-v0`: `MODULE:ENV_ID`, Gymnasium's own convention for a
  third-party package: the module is imported first, which registers its environments;
- `gym:FrozenLake-v1(map_name='8x8', is_slippery=False)`: keyword arguments of `gymnasium.make`,
  each value a Python literal (a string needs quotes), read with `ast.literal_eval`, never run.

`--env-arg KEY=VALUE` (`becca run`) and `env_args` (a launch file) add arguments to the id the
same way. The canonical spelling, `GymId.task`, sorts the arguments and writes each value's
`repr` without spaces between them, so one configuration has one id in every summary, log and
suite.json. Nothing here imports Gymnasium or the module; `import_module` and `check_env_id` do.
"""

from __future__ import annotations

import ast
import difflib
import importlib
import importlib.util
import pkgutil
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from schemas.errors import BeccaError

from ..base import TaskNotFound
from .third_party import ENV_PACKAGES, package_for_id, package_for_module

__all__ = [
    "GYM_PREFIX",
    "BadEnvArg",
    "GymDependencyMissing",
    "GymEnvNotFound",
    "GymId",
    "GymModuleNotFound",
    "check_env_id",
    "import_module",
    "parse_env_arg",
    "parse_task",
    "with_env_args",
]

GYM_PREFIX = "gym:"
"""Task ids that start with this name a Gymnasium environment."""
EXAMPLE = "gym:FrozenLake-v1(map_name='8x8', is_slippery=False)"
"""The spelling shown when an id's arguments cannot be read."""


class BadEnvArg(BeccaError, ValueError):
    """An environment argument is not KEY=VALUE with VALUE a Python literal."""


class GymEnvNotFound(TaskNotFound):
    """No Gymnasium environment is registered under the requested id."""


class GymModuleNotFound(TaskNotFound):
    """The module of a `gym:MODULE:ENV_ID` task cannot be imported: there is no such module."""


class GymDependencyMissing(BeccaError, ImportError):
    """The Gymnasium environment needs a package that is not installed (box2d, minigrid...)."""


@dataclass(frozen=True)
class GymId:
    """One Gymnasium environment and the arguments it is made with."""

    env_id: str
    """The id in Gymnasium's registry, e.g. `MiniGrid-Empty-5x5-v0` or `ALE/Pong-v5`."""
    module: str | None = None
    """Imported before the environment is made (it registers the id); None: Gymnasium's own."""
    kwargs: tuple[tuple[str, Any], ...] = ()
    """Keyword arguments of `gymnasium.make`, sorted by name."""

    @property
    def make_id(self) -> str:
        """What `gymnasium.make` is given: `MODULE:ENV_ID` or `ENV_ID`."""
        return f"{self.module}:{self.env_id}" if self.module else self.env_id

    @property
    def task(self) -> str:
        """The canonical task id: the prefix, the make id and the sorted arguments."""
        args = ",".join(f"{k}={v!r}" for k, v in self.kwargs)
        return f"{GYM_PREFIX}{self.make_id}" + (f"({args})" if self.kwargs else "")

    def make_kwargs(self) -> dict[str, Any]:
        """The arguments as `gymnasium.make` takes them."""
        return dict(self.kwargs)

    def with_args(self, extra: Mapping[str, Any], where: str = "--env-arg") -> GymId:
        """This id with further arguments; a name given twice is refused.

        Raises:
            BadEnvArg: A name is already an argument of the id, or a value is no literal.
        """
        twice = sorted(set(extra) & {k for k, _ in self.kwargs})
        if twice:
            raise BadEnvArg(f"{where}: {', '.join(twice)} already given in task {self.task}")
        for key, value in extra.items():
            _check_value(key, value, where)
        return GymId(self.env_id, self.module, _sorted({**dict(self.kwargs), **extra}))


def _sorted(kwargs: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    return tuple(sorted(kwargs.items()))


def _check_value(key: str, value: Any, where: str) -> None:
    """Refuses a name that is not an identifier or a value whose repr does not read back."""
    if not key.isidentifier():
        raise BadEnvArg(f"{where}: {key!r} is not a keyword argument name")
    try:
        same = ast.literal_eval(repr(value)) == value
    except (ValueError, SyntaxError):
        same = False
    if not same:
        raise BadEnvArg(
            f"{where}: {key} = {value!r} ({type(value).__name__}) is not a Python literal "
            "(strings, numbers, True/False/None, and tuples, lists and dicts of them)"
        )


def _literal(key: str, text: str, where: str, quoted: str) -> Any:
    """`text` read as a Python literal; `quoted` shows how a string value is written."""
    try:
        return ast.literal_eval(text.strip())
    except (ValueError, SyntaxError):
        raise BadEnvArg(
            f"{where}: the value of {key}, {text.strip()!r}, is not a Python literal (a string "
            f"needs quotes: {quoted}; numbers, True/False/None, tuples, lists and dicts are "
            "written as in Python)"
        ) from None


def parse_env_arg(text: str) -> tuple[str, Any]:
    """`KEY=VALUE` (an `--env-arg`) as the name and the value, read as a Python literal.

    Raises:
        BadEnvArg: No `=`, a name that is not an identifier, or a value that is no literal.
    """
    where = f"--env-arg {text!r}"
    key, eq, value = text.partition("=")
    key = key.strip()
    if not eq or not key.isidentifier():
        raise BadEnvArg(
            f"{where}: expected KEY=VALUE with KEY a keyword of gymnasium.make, e.g. "
            "--env-arg \"map_name='8x8'\" --env-arg is_slippery=False"
        )
    hint = f"--env-arg \"{key}='{value.strip()}'\", the outer quotes for the shell"
    return key, _literal(key, value, where, hint)


def _parse_args(task: str, inner: str) -> tuple[tuple[str, Any], ...]:
    """The `(KEY=VALUE, ...)` of a task id, read as a call's keywords of literals."""
    try:
        call = ast.parse(f"make({inner})", mode="eval").body
    except SyntaxError:
        for part in inner.split(","):  # name the first argument that does not read
            key, eq, value = part.partition("=")
            if eq and key.strip().isidentifier():
                _literal(key.strip(), value, task, f"{key.strip()}={value.strip()!r}")
        raise BadEnvArg(
            f"{task}: the arguments ({inner}) are not KEY=VALUE pairs of Python literals, "
            f"e.g. {EXAMPLE}"
        ) from None
    assert isinstance(call, ast.Call)
    if call.args or any(kw.arg is None for kw in call.keywords):
        raise BadEnvArg(f"{task}: gymnasium.make takes keyword arguments only here, e.g. {EXAMPLE}")
    out: dict[str, Any] = {}
    for kw in call.keywords:
        assert kw.arg is not None
        if kw.arg in out:
            raise BadEnvArg(f"{task}: {kw.arg} is given twice")
        source = ast.get_source_segment(f"make({inner})", kw.value) or ""
        out[kw.arg] = _literal(kw.arg, source, task, f"{kw.arg}={source!r}")
    return _sorted(out)


def parse_task(task: str) -> GymId:
    """The parts of a `gym:` task id (without looking anything up).

    Raises:
        BadEnvArg: The id's arguments are not KEY=VALUE pairs of literals.
        GymEnvNotFound: The id names no environment (`gym:` alone, or an empty module).
    """
    rest = task.removeprefix(GYM_PREFIX).strip()
    kwargs: tuple[tuple[str, Any], ...] = ()
    if "(" in rest:
        rest, _, inner = rest.partition("(")
        if not inner.endswith(")"):
            raise BadEnvArg(f"{task}: the arguments must end with ')', e.g. {EXAMPLE}")
        kwargs = _parse_args(task, inner[:-1])
    module, _, env_id = rest.strip().rpartition(":")
    if not env_id or (_ and not module):
        raise GymEnvNotFound(
            f"{task!r} names no environment: write gym:ENV_ID or gym:MODULE:ENV_ID"
        )
    return GymId(env_id, module or None, kwargs)


def with_env_args(task: str, args: Iterable[str] | Mapping[str, Any], where: str) -> str:
    """The canonical id of `task` with `--env-arg` strings or a launch file's `env_args` added.

    Raises:
        BadEnvArg: For a task that is not `gym:`, or a bad argument.
    """
    extra = dict(args) if isinstance(args, Mapping) else dict(map(parse_env_arg, args))
    if not task.startswith(GYM_PREFIX):
        if extra:
            raise BadEnvArg(
                f"{where} is for gym: tasks (arguments of gymnasium.make), not {task!r}"
            )
        return task
    return parse_task(task).with_args(extra, where).task


def import_module(gid: GymId) -> None:
    """Imports the id's module, as `gymnasium.make` would, with errors that say what to do.

    Raises:
        GymModuleNotFound: No such module (the closest installed or known one is suggested).
        GymDependencyMissing: The module is an environment package not installed here, or it
            needs one that is not.
    """
    if gid.module is None:
        return
    try:
        importlib.import_module(gid.module)
    except ModuleNotFoundError as e:
        missing = e.name or gid.module
        package = package_for_module(gid.module)
        if package is not None:
            raise GymDependencyMissing(
                f"task {gid.task}: module {gid.module!r} is not installed ({e}); {package.hint}"
            ) from None
        if not (gid.module == missing or gid.module.startswith(missing + ".")):
            raise GymDependencyMissing(
                f"task {gid.task}: module {gid.module!r} needs {missing!r}, which is not installed"
            ) from None
        known = {p.module for p in ENV_PACKAGES if p.module} | {
            m.name for m in pkgutil.iter_modules()
        }
        close = difflib.get_close_matches(gid.module, sorted(known), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise GymModuleNotFound(
            f"task {gid.task}: no module {gid.module!r} to import (Gymnasium imports it to "
            f"register its environments){hint}"
        ) from None


def _ids_of(module: str, registry: Mapping[str, Any]) -> list[str]:
    """The registered ids whose entry point lies in `module`'s package."""
    root = module.split(".")[0]
    mine = []
    for env_id, spec in registry.items():
        entry = spec.entry_point
        where = entry if isinstance(entry, str) else getattr(entry, "__module__", "")
        if where.split(".")[0].split(":")[0] == root:
            mine.append(env_id)
    return mine


def check_env_id(gid: GymId) -> None:
    """Imports the id's module and checks that Gymnasium then registers its environment.

    Raises:
        GymModuleNotFound: See `import_module`.
        GymDependencyMissing: See `import_module`.
        GymEnvNotFound: No such id (the closest id of the module, or of Gymnasium, is suggested).
    """
    import gymnasium

    import_module(gid)
    if gid.env_id in gymnasium.registry:
        return
    mine = _ids_of(gid.module, gymnasium.registry) if gid.module else []
    close = difflib.get_close_matches(gid.env_id, mine or list(gymnasium.registry), n=1)
    prefix = f"{GYM_PREFIX}{gid.module}:" if gid.module and mine else GYM_PREFIX
    hint = f"; did you mean {prefix}{close[0]}?" if close else ""
    package = None if gid.module else package_for_id(gid.env_id)
    if package is not None and package.module:
        installed = importlib.util.find_spec(package.module) is not None
        hint = (
            f"; module {package.module!r} registers it when imported: {GYM_PREFIX}"
            f"{package.module}:{gid.env_id}" + ("" if installed else f" ({package.hint})")
        )
    counted = (
        f"module {gid.module!r} registers {len(mine)} ids"
        if mine
        else f"gymnasium {gymnasium.__version__} registers {len(gymnasium.registry)} ids"
    )
    owner = f"module {gid.module!r}" if gid.module else "Gymnasium"
    raise GymEnvNotFound(
        f"no Gymnasium environment {gid.env_id!r} in {owner} (task {gid.task}){hint} ({counted})"
    )
