"""Launch files: a declarative TOML list of a run's processes; `becca run` builds one in code.

    # becca launch file
    [run]
    name = "demo"        # key prefix becca/demo
    task = "grid1d"      # registered task; every process gets it (--task), and --run and --seed
    steps = 10000
    seed = 0

    [process.world]      # steps the world in lockstep
    [process.preprocess] # obs -> sensors, action -> command
    [process.reward]     # obs -> reward
    [process.agent]      # sensors + reward -> action
    agent = "random"     # any other key becomes a flag of the process: --agent random

A process table may name its `module` (run as `python -m MODULE`); the four roles of a
lockstep run have default modules. `validate` checks the wiring before anything spawns.

A Gymnasium task (`gym:EnvId` or `gym:MODULE:EnvId`) takes `gymnasium.make`'s keyword arguments
as an `env_args` table in `[run]` or in `[process.world]`; they become part of the task id that
every process, the summary and the recording get (`gym:FrozenLake-v1(is_slippery=False,
map_name='8x8')` below; writing that id as `task` does the same):

    [run]
    task = "gym:FrozenLake-v1"
    env_args = { map_name = "8x8", is_slippery = false }

Across machines, each machine gets a table with its Zenoh endpoints and each process names its
machine (default: the supervisor's machine); `becca launch FILE --machine NAME` then starts only
NAME's processes:

    [run]
    name = "robot-demo"            # fixed: every machine must agree on the run id
    supervisor = "workstation"     # the machine that gates the start (default: the first)
    router = ["tcp/10.0.0.9:7447"] # optional: a `becca router` every machine connects to

    [machine.workstation]
    listen = ["tcp/10.0.0.1:7447"]
    [machine.robot]
    listen = ["tcp/10.0.0.2:7447"]
    connect = ["tcp/10.0.0.1:7447"]
    mode = "peer"                  # or "client": every process of the machine via the router

    [tls]                          # optional: mutual TLS; every endpoint is then tls/HOST:PORT
    ca = "certs/ca.pem"            # from `becca certs`; machine NAME uses certs/NAME.pem and
                                   # certs/NAME.key unless its table names `cert` and `key`
    acl = true                     # default: only the machine of process P may publish under
                                   # becca/<run>/P/ (certificate common name = machine name);
                                   # with [auth] the router's per-user policy does this instead

    [process.world]
    machine = "robot"

    [auth]                         # optional: one Zenoh user per process, through a router
    passwords = "certs/passwords.txt"  # `user:password` lines, from `becca certs`: the router's,
                                   # with every user; machine NAME holds only its own users in
                                   # certs/passwords-NAME.txt (or its table's `passwords`); needs
                                   # every machine in client mode and `becca router --launch
                                   # FILE`, which lets a user publish only under its own
                                   # process's keys; with [tls] it uses certs/router.pem and .key

A process may also have a restart policy: `restart = "on-failure"` (or "always"; default
"never"), `max_restarts = 3` and `backoff_s = 1.0` (doubled for each further restart in quick
succession, back to `backoff_s` once it had run for 5 s). Its launcher (the supervisor, or the
machine launcher of its machine) starts it again when it dies.
"""

from __future__ import annotations

import difflib
import importlib.util
import re
import secrets
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from schemas.errors import BeccaError
from schemas.keys import validate_name
from world_procs.registry import GYM_PREFIX, HARDWARE_TASKS, TASKS, VEHICLE_WORLD_MODULE

__all__ = [
    "LaunchError",
    "ROUTER",
    "MachineSpec",
    "ProcessSpec",
    "RunSpec",
    "load",
    "default_spec",
    "ROLE_MODULES",
    "LOCAL",
]

ROLE_MODULES: dict[str, str] = {
    "world": "world_procs.nodes.world",
    "preprocess": "world_procs.nodes.preprocess",
    "reward": "world_procs.nodes.reward",
    "agent": "agent_proc.node",
}
"""The processes every lockstep run needs, and the module each runs by default."""


MOVED_MODULES: dict[str, str] = {
    "world_procs.world_node": "world_procs.nodes.world",
    "world_procs.preprocess_node": "world_procs.nodes.preprocess",
    "world_procs.reward_node": "world_procs.nodes.reward",
    "world_procs.realtime_node": "world_procs.nodes.vehicle_world",
    "world_procs.nodes.realtime_world": "world_procs.nodes.vehicle_world",
    "recorder.bench_camera": "launch.bench.camera",
    "launch.pingpong": "launch.bench.pingpong",
    "bridge.vehicle_sim": "mavlink.vehicle_sim",
}
"""Process modules that moved when the house was reshaped (issue 15) or were renamed (issue 26:
`bridge` became `mavlink`, `realtime_world` `vehicle_world`): a launch file naming the old one is
told the new name."""

LOCAL = "local"
"""The one machine of a launch file that names none: every process runs here."""
RESTART_POLICIES = ("never", "on-failure", "always")
"""When a process that ends before the run does is started again: never, only when it failed
(a non-zero exit or a signal), or whatever its exit."""
ROUTER = "router"
"""The router's certificate: ROUTER.pem and ROUTER.key beside the CA, common name ROUTER (so no
machine of a TLS run with a router may take this name)."""
MODES = ("peer", "client")
"""Zenoh modes a machine's processes may use (a router is `becca router`, not a machine)."""


class LaunchError(BeccaError, ValueError):
    """A launch file or run description is malformed or inconsistent."""


@dataclass
class MachineSpec:
    """One machine of a run and how its processes join the bus."""

    name: str
    listen: tuple[str, ...] = ()
    """Endpoints the machine's launcher listens on, e.g. tcp/10.0.0.1:7447 (its processes listen
    on the same host, any port)."""
    connect: tuple[str, ...] = ()
    """Endpoints of other machines (or of the router) to connect to."""
    mode: str = "peer"
    """peer: the processes mesh directly; client: they all go through the router."""
    cert: str | None = None
    """With [tls]: the machine's certificate (default: NAME.pem beside the CA)."""
    key: str | None = None
    """With [tls]: the machine's private key (default: NAME.key beside the CA)."""
    passwords: str | None = None
    """With [auth]: the machine's own secrets file, the passwords of its processes' users, its
    launcher's and `becca status`'s only (default: passwords-NAME.txt beside the router's file,
    for `[auth] passwords = "certs/passwords.txt"`)."""


@dataclass
class ProcessSpec:
    """One process of the run."""

    name: str
    module: str
    args: dict[str, Any] = field(default_factory=dict)
    machine: str = LOCAL
    """The machine it runs on (a `[machine.NAME]` table)."""
    restart: str = "never"
    """Restart policy: never, on-failure or always (see RESTART_POLICIES)."""
    max_restarts: int = 3
    """Most restarts before its death fails the run."""
    backoff_s: float = 1.0
    """Wait before the first restart; doubled for each further one that follows a short life
    (`launch.children.STABLE_S`)."""

    def argv(self) -> list[str]:
        """The process's own flags, from its table."""
        out: list[str] = []
        for key, value in self.args.items():
            flag = "--" + key.replace("_", "-")
            if isinstance(value, bool):
                out.append(flag if value else "--no-" + key.replace("_", "-"))
            elif isinstance(value, list):
                out += [flag, *map(str, value)]
            else:
                out += [flag, str(value)]
        return out


@dataclass
class RunSpec:
    """A whole run: its id, task, length, seed and processes."""

    run: str
    task: str
    steps: int
    seed: int
    processes: list[ProcessSpec]
    source: str = "built-in"
    machines: dict[str, MachineSpec] = field(default_factory=lambda: {LOCAL: MachineSpec(LOCAL)})
    """Machines by name, in file order; one local machine unless the file names some."""
    supervisor: str = LOCAL
    """The machine whose launcher gates the start and follows the run."""
    router: tuple[str, ...] = ()
    """Endpoints of a router every machine connects to."""
    run_named: bool = True
    """False when the run id was made up here, so other machines would not share it."""
    tls_ca: str | None = None
    """With a [tls] table: the CA every process's certificate must be signed by (mutual TLS)."""
    acl: bool = False
    """With [tls]: every process refuses messages under `becca/<run>/<process>/` from any
    machine but the one that runs <process> (a certificate's common name is its machine)."""
    passwords: str | None = None
    """With an [auth] table: the router's `user:password` file, the only one with every user;
    each machine holds its own (`MachineSpec.passwords`), and every process joins as its own
    user."""

    def on(self, machine: str) -> list[ProcessSpec]:
        """The processes that run on `machine`."""
        return [p for p in self.processes if p.machine == machine]

    def machine(self, name: str) -> MachineSpec:
        """The machine called `name`; raises `LaunchError` with the closest name."""
        if name in self.machines:
            return self.machines[name]
        close = difflib.get_close_matches(name, self.machines, n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise LaunchError(
            f"{self.source}: no machine {name!r} (machines: {', '.join(self.machines)}){hint}"
        )

    def process(self, name: str) -> ProcessSpec:
        """The process called `name`."""
        for p in self.processes:
            if p.name == name:
                return p
        raise LaunchError(f"run has no process {name!r}")

    def validate(self) -> RunSpec:
        """Checks names, roles, modules and the task; raises `LaunchError` naming the problem."""
        where = f"{self.source}:"
        try:
            validate_name("run", self.run)
            for p in self.processes:
                validate_name("process", p.name)
        except ValueError as e:
            raise LaunchError(f"{where} {e}") from None
        if self.task.startswith(GYM_PREFIX):
            self._validate_gym(where)
        elif self.task not in TASKS and self.task not in HARDWARE_TASKS:
            raise LaunchError(
                f"{where} unknown task {self.task!r}"
                f" (known: {', '.join(sorted([*TASKS, *HARDWARE_TASKS]))})"
            )
        if self.steps < 1:
            raise LaunchError(f"{where} steps must be ≥ 1, got {self.steps}")
        names = [p.name for p in self.processes]
        dupes = sorted({n for n in names if names.count(n) > 1})
        if dupes:
            raise LaunchError(f"{where} process names must be unique, repeated: {dupes}")
        missing = [r for r in ROLE_MODULES if r not in names]
        if missing:
            raise LaunchError(
                f"{where} a lockstep run needs processes {sorted(ROLE_MODULES)}; missing {missing}"
            )
        self._validate_machines(where)
        for p in self.processes:
            if not _module_exists(p.module):
                moved = MOVED_MODULES.get(p.module)
                hint = f"; it is {moved!r} now" if moved else ""
                raise LaunchError(
                    f"{where} process {p.name!r}: module {p.module!r} not found{hint}"
                )
        agent = self.process("agent").args.get("agent")
        if agent is not None:
            from agent_proc.agents import agent_class

            try:
                agent_class(str(agent))
            except KeyError as e:
                raise LaunchError(f"{where} process 'agent': {e}") from None
        return self

    def _validate_machines(self, where: str) -> None:
        try:
            for m in self.machines.values():
                validate_name("machine", m.name)
        except ValueError as e:
            raise LaunchError(f"{where} {e}") from None
        if self.supervisor not in self.machines:
            raise LaunchError(
                f"{where} [run] supervisor = {self.supervisor!r} is not a machine"
                f" (machines: {', '.join(self.machines)})"
            )
        if self.tls_ca is not None and self.router and ROUTER in self.machines:
            raise LaunchError(
                f"{where} [machine.{ROUTER}]: with [tls] and a router, {ROUTER}.pem is the"
                " router's certificate; give the machine another name"
            )
        for m in self.machines.values():
            if m.mode not in MODES:
                raise LaunchError(
                    f"{where} [machine.{m.name}] mode must be one of {list(MODES)}, got {m.mode!r}"
                )
            if m.mode == "client" and not (m.connect or self.router):
                raise LaunchError(
                    f"{where} [machine.{m.name}] is in client mode but connects to nothing;"
                    " name a router ([run] router = [...]) or `connect`"
                )
            for ep in (*m.listen, *m.connect, *self.router):
                if "/" not in ep:
                    raise LaunchError(
                        f"{where} [machine.{m.name}] endpoint {ep!r} needs a protocol,"
                        " e.g. tcp/10.0.0.1:7447"
                    )
                if self.acl and m.mode == "client":
                    raise LaunchError(
                        f"{where} [machine.{m.name}] is in client mode, where every message comes"
                        " through the router, so the access control of [tls] (acl = true) cannot"
                        " tell the machines apart; use peer mode or set acl = false"
                    )
                if self.tls_ca is not None and not ep.startswith("tls/"):
                    raise LaunchError(
                        f"{where} with [tls] every endpoint must be tls/HOST:PORT;"
                        f" [machine.{m.name}] has {ep!r}"
                    )
        if self.passwords is not None:
            files = [self.passwords, *(m.passwords for m in self.machines.values() if m.passwords)]
            shared = sorted({f for f in files if files.count(f) > 1})
            if shared:
                raise LaunchError(
                    f"{where} each machine needs a secrets file of its own, apart from the"
                    f" router's [auth] passwords; shared: {shared}"
                )
            peers = sorted(m.name for m in self.machines.values() if m.mode != "client")
            if peers or not self.router:
                raise LaunchError(
                    f"{where} [auth] needs every machine in client mode through a router ([run]"
                    f" router = [...], `becca router --launch FILE`): in Zenoh 1.x only the side"
                    f" that accepts a connection checks its user, so among peers half the links"
                    f" would carry no user"
                    + (f"; machines not in client mode: {peers}" if peers else "")
                )
        for p in self.processes:
            if p.restart not in RESTART_POLICIES:
                raise LaunchError(
                    f"{where} process {p.name!r}: restart must be one of {list(RESTART_POLICIES)},"
                    f" got {p.restart!r}"
                )
            if type(p.max_restarts) is not int or p.max_restarts < 0:
                raise LaunchError(
                    f"{where} process {p.name!r}: max_restarts must be a whole number ≥ 0,"
                    f" got {p.max_restarts!r}"
                )
            if type(p.backoff_s) not in (int, float) or p.backoff_s < 0:
                raise LaunchError(
                    f"{where} process {p.name!r}: backoff_s must be a number of seconds ≥ 0,"
                    f" got {p.backoff_s!r}"
                )
            if p.machine not in self.machines:
                close = difflib.get_close_matches(p.machine, self.machines, n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                raise LaunchError(
                    f"{where} process {p.name!r} runs on machine {p.machine!r}, which has no"
                    f" [machine.{p.machine}] table (machines: {', '.join(self.machines)}){hint}"
                )

    def _validate_gym(self, where: str) -> None:
        """A `gym:` task: the id is in Gymnasium's registry and its spaces map.

        Its spelling becomes the canonical one (`GymId.task`), which every process, the
        summary and the recording get.
        """
        from world_procs.registry import canonical, interface

        try:
            self.task = canonical(self.task)
            interface(self.task)  # reads the environment's spaces (and closes it again)
        except BeccaError as e:
            raise LaunchError(f"{where} {e}") from None
        except ImportError as e:
            raise LaunchError(
                f"{where} task {self.task!r} needs a package that is not installed: {e}"
            ) from None


def new_run_id(task: str) -> str:
    """A fresh run id, so two runs on one machine never share keys.

    The task id is made key-safe: each run of anything but letters, digits, `_`, `-` and `.`
    becomes one `-` (`gym:CartPole-v1` → `gym-CartPole-v1-1a2b3c`, `gym:FrozenLake-v1(map_name=
    '8x8')` → `gym-FrozenLake-v1-map_name-8x8-1a2b3c`).
    """
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "-", task).strip("-")
    return f"{safe}-{secrets.token_hex(3)}"


def default_spec(
    task: str = "grid1d",
    agent: str = "becca",
    steps: int = 10_000,
    seed: int = 0,
    run: str | None = None,
    agent_args: dict[str, Any] | None = None,
    world_args: dict[str, Any] | None = None,
) -> RunSpec:
    """The built-in launch of `becca run`: one process per role.

    A hardware task's world is the vehicle world process (given `world_args`, e.g. its
    vehicle and period), and its agent skips steps it missed rather than waiting for them.
    """
    procs = [ProcessSpec(name, role_module(name, task)) for name in ROLE_MODULES]
    procs[0].args = dict(world_args or {})
    procs[-1].args = {"agent": agent, **(agent_args or {})}
    if task in HARDWARE_TASKS:
        procs[-1].args["skip_missed_steps"] = True
    return RunSpec(run or new_run_id(task), task, steps, seed, procs).validate()


def role_module(role: str, task: str) -> str | None:
    """The module a role runs by default: the vehicle world process for hardware tasks."""
    if role == "world" and task in HARDWARE_TASKS:
        return VEHICLE_WORLD_MODULE
    return ROLE_MODULES.get(role)


def _module_exists(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # a parent package that does not exist, or a bad name
        return False


def _whole(path: Path, key: str, value: Any) -> int:
    if type(value) is not int:
        raise LaunchError(f"{path}: [run] {key} must be a whole number, got {value!r}")
    return value


def load(path: Path, overrides: dict[str, Any] | None = None) -> RunSpec:
    """Reads a TOML launch file; `overrides` (run, steps, seed) replace the file's values."""
    try:
        doc = tomllib.loads(path.read_text())
    except OSError as e:
        raise LaunchError(f"cannot read launch file {path}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise LaunchError(f"{path}: not valid TOML: {e}") from None
    unknown = set(doc) - {"run", "process", "machine", "tls", "auth"}
    if unknown:
        raise LaunchError(
            f"{path}: unknown top-level tables {sorted(unknown)}"
            " (expected [run], [process.NAME], [machine.NAME], [tls] and [auth])"
        )
    for table in ("run", "process", "machine", "tls", "auth"):
        if not isinstance(doc.get(table, {}), dict):
            raise LaunchError(f"{path}: {table} must be a table ([{table}]), got {doc[table]!r}")
    run = dict(doc.get("run", {}))
    given = {k: v for k, v in (overrides or {}).items() if v is not None}
    if "run" in given:
        given["name"] = given.pop("run")  # [run] calls the run id `name`
    run.update(given)
    task = _with_env_args(path, run.pop("task", "grid1d"), run.pop("env_args", None), doc)
    tls_ca, acl = _tls(path, doc.get("tls"), acl_default="auth" not in doc)
    passwords = _auth(path, doc.get("auth"))
    machines = _machines(path, doc.get("machine", {}), tls_ca, passwords)
    supervisor = str(run.pop("supervisor", next(iter(machines))))
    router = _endpoints(path, "[run] router", run.pop("router", []))
    procs = []
    for name, table in doc.get("process", {}).items():
        if not isinstance(table, dict):
            raise LaunchError(f"{path}: [process.{name}] must be a table")
        table = dict(table)
        module = table.pop("module", role_module(name, task))
        if module is None:
            raise LaunchError(
                f"{path}: [process.{name}] needs a module (not one of the roles {sorted(ROLE_MODULES)})"
            )
        machine = table.pop("machine", supervisor)
        if not isinstance(machine, str):
            raise LaunchError(f"{path}: [process.{name}] machine must be a string, got {machine!r}")
        policy = {k: table.pop(k) for k in ("restart", "max_restarts", "backoff_s") if k in table}
        if name == "agent" and task in HARDWARE_TASKS:
            table.setdefault("skip_missed_steps", True)  # a clock-driven world may move past a step
        procs.append(ProcessSpec(name, module, table, machine, **policy))
    run_name = run.pop("name", None)
    spec = RunSpec(
        run=str(run_name or new_run_id(task)),
        task=task,
        steps=_whole(path, "steps", run.pop("steps", 10_000)),
        seed=_whole(path, "seed", run.pop("seed", 0)),
        processes=procs,
        source=str(path),
        machines=machines,
        supervisor=supervisor,
        router=router,
        run_named=bool(run_name),
        tls_ca=tls_ca,
        acl=acl,
        passwords=passwords,
    )
    if run:
        raise LaunchError(f"{path}: unknown keys in [run]: {sorted(run)}")
    return spec.validate()


def _with_env_args(path: Path, task: str, in_run: Any, doc: dict[str, Any]) -> str:
    """The task id with `env_args` of `[run]` or `[process.world]` (popped from its table)."""
    from world_procs.gym.task_id import with_env_args

    world = doc.get("process", {}).get("world")
    in_world = world.pop("env_args", None) if isinstance(world, dict) else None
    args: dict[str, Any] = {}
    for where, table in (("[run] env_args", in_run), ("[process.world] env_args", in_world)):
        if table is None:
            continue
        if not isinstance(table, dict):
            raise LaunchError(
                f"{path}: {where} must be a table of gymnasium.make's arguments, e.g."
                f' env_args = {{ map_name = "8x8", is_slippery = false }}; got {table!r}'
            )
        twice = sorted(set(args) & set(table))
        if twice:
            raise LaunchError(f"{path}: {', '.join(twice)} given in both env_args tables")
        args.update(table)
    try:
        return with_env_args(str(task), args, f"{path}: env_args")
    except BeccaError as e:
        raise LaunchError(str(e)) from None


def _endpoints(path: Path, where: str, value: Any) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise LaunchError(
            f'{path}: {where} must be a list of endpoints like ["tcp/10.0.0.1:7447"], got {value!r}'
        )
    return tuple(value)


def _tls(path: Path, table: dict[str, Any] | None, acl_default: bool) -> tuple[str | None, bool]:
    """The CA of a `[tls]` table (a path relative to the launch file) and its `acl`.

    `acl` is off by default with [auth]: every machine is then a client, whose messages all come
    from the router's certificate, and the router's per-user policy guards the keys instead.
    """
    if table is None:
        return None, False
    table = dict(table)
    ca = table.pop("ca", None)
    acl = table.pop("acl", acl_default)
    if table:
        raise LaunchError(f"{path}: unknown keys in [tls]: {sorted(table)} (expected ca, acl)")
    if not isinstance(ca, str):
        raise LaunchError(
            f'{path}: [tls] needs ca = "certs/ca.pem" (make one with `becca certs`), got {ca!r}'
        )
    if not isinstance(acl, bool):
        raise LaunchError(f"{path}: [tls] acl must be true or false, got {acl!r}")
    return str(path.parent / ca), acl


def _auth(path: Path, table: dict[str, Any] | None) -> str | None:
    """The passwords file of an `[auth]` table (a path relative to the launch file)."""
    if table is None:
        return None
    table = dict(table)
    passwords = table.pop("passwords", None)
    if table:
        raise LaunchError(f"{path}: unknown keys in [auth]: {sorted(table)} (expected passwords)")
    if not isinstance(passwords, str):
        raise LaunchError(
            f'{path}: [auth] needs passwords = "certs/passwords.txt" (make it with `becca certs'
            f" DIR --launch {path}`), got {passwords!r}"
        )
    return str(path.parent / passwords)


def _machine_passwords(passwords: str, machine: str) -> str:
    """Where a machine's own secrets file is by default: passwords-NAME.txt beside the router's."""
    full = Path(passwords)
    return str(full.with_name(f"{full.stem}-{machine}{full.suffix}"))


def _machines(
    path: Path, tables: dict[str, Any], tls_ca: str | None = None, passwords: str | None = None
) -> dict[str, MachineSpec]:
    """The `[machine.NAME]` tables; one local machine when there are none."""
    if not tables:
        return {LOCAL: MachineSpec(LOCAL)}
    out = {}
    for name, table in tables.items():
        if not isinstance(table, dict):
            raise LaunchError(f"{path}: [machine.{name}] must be a table")
        table = dict(table)
        where = f"[machine.{name}]"
        out[name] = MachineSpec(
            name,
            listen=_endpoints(path, f"{where} listen", table.pop("listen", [])),
            connect=_endpoints(path, f"{where} connect", table.pop("connect", [])),
            mode=str(table.pop("mode", "peer")),
        )
        for attr in ("cert", "key"):
            value = table.pop(attr, None)
            if value is not None:
                setattr(out[name], attr, str(path.parent / str(value)))
            elif tls_ca is not None:
                ext = "pem" if attr == "cert" else "key"
                setattr(out[name], attr, str(Path(tls_ca).parent / f"{name}.{ext}"))
        own = table.pop("passwords", None)
        if own is not None and (passwords is None or not isinstance(own, str)):
            raise LaunchError(
                f"{path}: {where} passwords must be the path of the machine's own secrets file,"
                f" with an [auth] table; got {own!r}" + ("" if passwords else " and no [auth]")
            )
        if passwords is not None:
            out[name].passwords = (
                str(path.parent / own) if own else _machine_passwords(passwords, name)
            )
        if table:
            raise LaunchError(
                f"{path}: unknown keys in {where}: {sorted(table)}"
                " (expected listen, connect, mode, cert, key, passwords)"
            )
    return out
