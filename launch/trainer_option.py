"""`becca run --trainer`: the run's reward stage becomes the trainer process.

The trainer (`world_procs.trainer.node`) runs *as* the reward stage: same process name, keys,
ledger and summary, with a person's clicks (`web`) or a script's (`script:FILE`) added to, or
in place of, the world's reward.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .launchfile import LaunchError, RunSpec

__all__ = ["TRAINER_MODULE", "TrainerChoice", "use_trainer"]

TRAINER_MODULE = "world_procs.trainer.node"
SCRIPT_PREFIX = "script:"
RUN_FLAGS = {"--token": "--trainer-token", "--period-s": "--trainer-period"}
"""The trainer process's flags as `becca run` spells them, for its error messages."""


@dataclass
class TrainerChoice:
    """What `becca run --trainer ...` asked for; None keeps the trainer process's default."""

    trainer: str | None
    """`web`, `script:FILE`, or None (no trainer: the other fields must be left unset)."""
    host: str | None = None
    port: int | None = None
    token: str | None = None
    period_s: float | None = None
    world_reward: bool = True


def use_trainer(spec: RunSpec, choice: TrainerChoice) -> None:
    """Makes `spec`'s reward process the trainer; raises `LaunchError` on a bad --trainer."""
    given = {
        "host": choice.host,
        "port": choice.port,
        "token": choice.token,
        "period_s": choice.period_s,
    }
    args: dict[str, Any] = {k: v for k, v in given.items() if v is not None}
    if choice.trainer is None:
        if args or not choice.world_reward:
            flags = [f"--trainer-{k.removesuffix('_s')}" for k in args]
            flags += [] if choice.world_reward else ["--no-world-reward"]
            raise LaunchError(f"{', '.join(flags)} need(s) --trainer web or --trainer script:FILE")
        return
    if choice.trainer == "web":
        args["web"] = True
    elif choice.trainer.startswith(SCRIPT_PREFIX):
        script = Path(choice.trainer[len(SCRIPT_PREFIX) :])
        from world_procs.trainer.script import ScriptError, load_script

        try:
            load_script(script)  # its observation is checked against the task at startup
        except ScriptError as e:
            raise LaunchError(f"--trainer {choice.trainer}: {e}") from None
        # a script needs no page and no pace: it clicks at lockstep speed
        args = {"script": str(script), "web": False, "period_s": 0.0} | args
    else:
        raise LaunchError(
            f"--trainer must be `web` or `script:FILE`, got {choice.trainer!r}"
            " (e.g. --trainer script:world_procs/trainer/scripts/arm1d_position1.toml)"
        )
    args["world_reward"] = choice.world_reward
    from world_procs.trainer.config import TrainerConfig

    try:
        TrainerConfig(task=spec.task, **args)  # the trainer's own checks, before anything starts
    except ValueError as e:
        why = str(e)
        for node_flag, run_flag in RUN_FLAGS.items():
            why = why.replace(node_flag, run_flag)
        raise LaunchError(f"--trainer {choice.trainer}: {why}") from None
    reward = spec.process("reward")
    reward.module = TRAINER_MODULE
    reward.args |= args
