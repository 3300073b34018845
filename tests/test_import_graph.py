"""The house's one import direction, read from the source with `ast` (no package is imported).

    schemas  <-  runtime  <-  agent_proc, world_procs, mavlink, recorder  <-  launch

`launch` names process modules only as strings when it spawns them; among the process packages
only a world may use the MAVLink link (the MAVLink world); the recorder imports nothing of the
worlds (it draws a robot from the scene the world published, `schemas.scene`), the agent never
imports a world, nor a world the agent. Within the packages no file imports a file that
imports it back, at any distance.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("schemas", "runtime", "agent_proc", "world_procs", "mavlink", "recorder", "launch")
ALLOWED: dict[str, set[str]] = {
    "schemas": set(),
    "runtime": {"schemas"},
    "agent_proc": {"schemas", "runtime"},
    "world_procs": {"schemas", "runtime", "mavlink"},
    "mavlink": {"schemas", "runtime"},
    "recorder": {"schemas", "runtime"},
    "launch": {"schemas", "runtime", "agent_proc", "world_procs", "mavlink", "recorder"},
}
"""Package → the packages of ours it may import."""


def _module_of(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _files() -> dict[str, Path]:
    return {_module_of(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


FILES = _files()


def _type_checking_only(tree: ast.Module) -> set[ast.AST]:
    """The imports under `if TYPE_CHECKING:`, which never run."""
    out: set[ast.AST] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", None) == "TYPE_CHECKING":
            out |= {n for stmt in node.body for n in ast.walk(stmt)}
    return out


def _imports(module: str, path: Path) -> set[str]:
    """The modules of ours that `module` imports, anywhere in the file (lazy ones too)."""
    is_package = path.name == "__init__.py"
    out: set[str] = set()
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_only(tree)
    for node in ast.walk(tree):
        if node in skip:
            continue
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")[: len(module.split(".")) - node.level + is_package]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            # `from pkg import name` may name a submodule
            names = [target] + [f"{target}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in FILES:  # `a.b.C` is the module `a.b`
                name = name.rpartition(".")[0]
            if name and name != module:
                out.add(name)
    return out


GRAPH = {m: _imports(m, p) for m, p in FILES.items()}


def test_the_packages_are_all_there():
    assert {m.split(".")[0] for m in FILES} == set(PACKAGES)


@pytest.mark.parametrize("package", PACKAGES)
def test_one_import_direction(package):
    wrong = sorted(
        f"{m} imports {t}"
        for m, targets in GRAPH.items()
        if m.split(".")[0] == package
        for t in targets
        if t.split(".")[0] != package and t.split(".")[0] not in ALLOWED[package]
    )
    assert not wrong, f"{package} may import only {sorted(ALLOWED[package])}:\n" + "\n".join(wrong)


def test_no_file_imports_a_file_that_imports_it_back():
    """Tarjan's strongly connected components: every one must be a single file."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []
    sys.setrecursionlimit(10_000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in GRAPH[v]:
            # importing a submodule runs its package's __init__ first: not an edge back
            if v.startswith(w + "."):
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(GRAPH):
        if v not in index:
            visit(v)
    assert not cycles, "files that import each other:\n" + "\n".join(map(str, cycles))


def test_launch_names_process_modules_only_as_strings():
    """The roof spawns processes by module name; it never imports a process's entry point."""
    entry_points = {"agent_proc.node", "recorder.node", "recorder.rerun_node"}
    entry_points |= {m for m in FILES if m.startswith("world_procs.nodes.")}
    entry_points |= {"world_procs.trainer.node"}
    wrong = sorted(
        f"{m} imports {t}"
        for m, targets in GRAPH.items()
        if m.startswith("launch")
        for t in targets
        if t in entry_points and t != "world_procs.nodes"
    )
    assert not wrong, "\n".join(wrong)


def _reached_from(module: str) -> set[str]:
    """Every module of ours `module` imports, at any depth, and itself."""
    seen: set[str] = set()
    todo = [module]
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        seen.add(m)
        todo.extend(GRAPH[m])
    return seen


def test_the_recorder_needs_no_world_code():
    """Recording, replay and Rerun read the world's scene from the log or the bus: a machine
    that converts or shows a log needs neither MuJoCo nor Gymnasium, nor any world."""
    seen = set().union(*(_reached_from(m) for m in FILES if m.startswith("recorder")))
    assert {m.split(".")[0] for m in seen} <= {"recorder", "runtime", "schemas"}, sorted(seen)


def test_the_agent_process_needs_no_world_code():
    """Everything `agent_proc.node` imports, at any depth, is the agent's, the runtime's or the
    wire contract's: a workstation that runs only the agent needs neither MuJoCo nor Gymnasium."""
    seen = _reached_from("agent_proc.node")
    assert {m.split(".")[0] for m in seen} <= {"agent_proc", "runtime", "schemas"}, sorted(seen)
