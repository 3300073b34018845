"""Importing MuJoCo and loading the bundled MJCF models (under `world_procs/mujoco/models/`).

Nothing here renders or steps: `physics` builds a world's model and data on these, and `camera`
renders them.
"""

from __future__ import annotations

import importlib.resources
from typing import Any

from schemas.errors import BeccaError

__all__ = ["MUJOCO_INSTALL", "DependencyNotInstalled", "import_mujoco", "load_model"]

MUJOCO_INSTALL = "uv add mujoco==4.0.1"
"""The install command a missing-MuJoCo error suggests (4.1.0 needs a mujoco-core not indexed)."""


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
    """Loads the MJCF model `filename` from `world_procs/mujoco/models/` as a `mujoco.MjModel`."""
    mujoco = import_mujoco()
    resource = importlib.resources.files(__package__) / "models" / filename
    with importlib.resources.as_file(resource) as path:
        if not path.is_file():
            raise FileNotFoundError(f"no MuJoCo model {filename!r} under world_procs/mujoco/models")
        return mujoco.MjModel.from_xml_path(str(path))
