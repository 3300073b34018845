"""What the MuJoCo worlds share: importing MuJoCo, loading the bundled models, the step ratio.

Each MuJoCo world keeps three parts apart (STYLE point 4, after dm_control): a `Physics` class
with named accessors over one `mujoco.MjModel`/`MjData` pair, the rules (a lattice of cells
from `world_procs.lattice`, which also give the oracle), and the `World` that composes them,
runs a world-side controller for `control_timestep` seconds per agent step and owns the RNG.
The models are MJCF files under `world_procs/models/`, shipped as package data. The camera
worlds (handeye, visual_search) render through `world_procs.camera` and turn frames into
sensors with `world_procs.camera_sensors`.
"""

from __future__ import annotations

import importlib.resources
import math
from typing import Any

from schemas.errors import BeccaError

__all__ = ["DependencyNotInstalled", "import_mujoco", "load_model", "physics_steps"]

MUJOCO_INSTALL = "uv add mujoco==4.0.1"
"""The install command a missing-MuJoCo error suggests (4.1.0 needs a mujoco-core not indexed)."""
STEP_RATIO_TOLERANCE = 1e-9
"""How far control_timestep / timestep may be from an integer (float rounding of e.g. 0.1/0.002)."""


class DependencyNotInstalled(BeccaError, ImportError):
    """An optional dependency a world needs (MuJoCo) is not installed."""


def import_mujoco() -> Any:
    """Imports MuJoCo, or raises `DependencyNotInstalled` with the install command."""
    try:
        import mujoco
    except ImportError as e:
        raise DependencyNotInstalled(
            f"MuJoCo worlds need the mujoco package, which is not importable ({e}); "
            f"install it with `{MUJOCO_INSTALL}`"
        ) from e
    return mujoco


def load_model(filename: str) -> Any:
    """Loads the MJCF model `filename` from `world_procs/models/` as a `mujoco.MjModel`."""
    mujoco = import_mujoco()
    resource = importlib.resources.files("world_procs") / "models" / filename
    with importlib.resources.as_file(resource) as path:
        if not path.is_file():
            raise FileNotFoundError(f"no MuJoCo model {filename!r} under world_procs/models")
        return mujoco.MjModel.from_xml_path(str(path))


def physics_steps(control_timestep: float, timestep: float) -> int:
    """Physics steps per agent step; raises unless `control_timestep` is a multiple of `timestep`.

    Args:
        control_timestep: Simulated seconds per agent step.
        timestep: The model's physics step in seconds (`model.opt.timestep`).

    Raises:
        ValueError: `control_timestep` is not a positive integer multiple of `timestep`.
    """
    ratio = control_timestep / timestep
    n = round(ratio)
    if n < 1 or not math.isclose(ratio, n, rel_tol=0.0, abs_tol=STEP_RATIO_TOLERANCE * max(1, n)):
        raise ValueError(
            f"control_timestep must be a positive integer multiple of the physics timestep, "
            f"control_timestep={control_timestep}, timestep={timestep}, ratio={ratio:.6g}"
        )
    return n
