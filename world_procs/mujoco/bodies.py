"""Poses and shapes of a MuJoCo world's robot bodies, so recordings and Rerun show the robot move.

Each MuJoCo world adds two arrays to its observation: `body_xyz` (n, 3), the named bodies'
positions in the world frame (m, z up), and `body_quat` (n, 4), their orientations (w, x, y, z,
MuJoCo's order). Their specs carry the body names as `labels`, so the run's interface says
which row is which. float32 keeps the cost small (28 bytes a body a step); preprocessing and
reward never read them. The shapes do not travel on the bus: `scene_for_task` rebuilds them
from the task's own model, where the live viewer and the converter know the task's name.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from schemas.specs import ArraySpec

__all__ = [
    "BODY_QUAT",
    "BODY_XYZ",
    "BodyPoses",
    "GeomShape",
    "Scene",
    "body_specs",
    "scene_for_task",
    "scene_of",
]

BODY_XYZ = "body_xyz"
"""Observation array of the bodies' positions, (n, 3), m."""
BODY_QUAT = "body_quat"
"""Observation array of the bodies' orientations, (n, 4), w, x, y, z."""
POSE_DTYPE = "float32"
"""Millimetre precision within 100 m at half float64's size."""
SHAPE_KINDS = {2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box"}
"""MuJoCo geom types (mjtGeom) drawn as simple shapes; planes, height fields and meshes are not."""


def body_specs(names: tuple[str, ...]) -> dict[str, ArraySpec]:
    """The observation specs of the poses of the bodies `names`, labelled with the names."""
    n = len(names)
    return {
        BODY_XYZ: ArraySpec(BODY_XYZ, (n, 3), POSE_DTYPE, labels=names),
        BODY_QUAT: ArraySpec(BODY_QUAT, (n, 4), POSE_DTYPE, labels=names),
    }


class BodyPoses:
    """Reads the world poses of named bodies from a MuJoCo model's data.

    Args:
        model: The `mujoco.MjModel`.
        names: The bodies, in the order of the rows.

    Raises:
        KeyError: A name is not a body of the model.
    """

    def __init__(self, model: Any, names: tuple[str, ...]) -> None:
        self._ids = [int(model.body(n).id) for n in names]

    def arrays(self, data: Any) -> dict[str, np.ndarray]:
        """`body_xyz` and `body_quat` as MuJoCo last computed them.

        After `mj_step` that is the start of the last physics step (one step, 2 ms, behind the
        joints): calling `mj_forward` here would be exact, but it costs a step's kinematics.
        """
        return {
            BODY_XYZ: data.xpos[self._ids].astype(POSE_DTYPE),
            BODY_QUAT: data.xquat[self._ids].astype(POSE_DTYPE),
        }


@dataclass(frozen=True)
class GeomShape:
    """One geom as a simple shape, in its body's frame, with MuJoCo's size convention."""

    name: str
    kind: str
    """sphere, capsule, ellipsoid, cylinder or box."""
    size: tuple[float, ...]
    """MuJoCo's `geom_size`: radius (sphere), radius and half-length (capsule, cylinder), half
    sizes (box, ellipsoid)."""
    pos: tuple[float, ...]
    quat: tuple[float, ...]
    """w, x, y, z: the geom's frame in its body's; capsules and cylinders lie along its z."""
    rgba: tuple[float, ...]


@dataclass(frozen=True)
class Scene:
    """What a converter draws: each body's shapes in the order of the pose rows, and the fixed ones."""

    bodies: dict[str, tuple[GeomShape, ...]]
    fixed: tuple[GeomShape, ...]
    """Geoms of the world body (a base, a post, walls), in the world frame."""


def _floats(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _shapes(model: Any, body: int) -> tuple[GeomShape, ...]:
    out = []
    for g in range(int(model.ngeom)):
        kind = SHAPE_KINDS.get(int(model.geom_type[g]))
        if int(model.geom_bodyid[g]) != body or kind is None:
            continue
        mat = int(model.geom_matid[g])
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        out.append(
            GeomShape(
                name=model.geom(g).name or f"geom_{g}",
                kind=kind,
                size=_floats(model.geom_size[g]),
                pos=_floats(model.geom_pos[g]),
                quat=_floats(model.geom_quat[g]),
                rgba=_floats(rgba),
            )
        )
    return tuple(out)


def scene_of(model: Any, names: tuple[str, ...]) -> Scene:
    """The shapes of the bodies `names` of `model`, and of its world body."""
    return Scene(
        bodies={n: _shapes(model, int(model.body(n).id)) for n in names},
        fixed=_shapes(model, 0),
    )


def scene_for_task(task: str) -> Scene | None:
    """The scene of the task's world, or None if its observation has no body poses.

    Reads the task's declared interface first; only a world that has body poses is made
    (which loads its model, never a GL context), and it is closed again.

    Raises:
        TaskNotFound: No task is registered under `task`.
        DependencyNotInstalled: The world needs MuJoCo, which is missing.
    """
    from ..registry import spec as task_spec

    declared = task_spec(task)
    if BODY_XYZ not in declared.interface().obs_spec:
        return None
    world = declared.make_world()
    try:
        spec = world.obs_spec.get(BODY_XYZ)
        physics = getattr(world, "physics", None)
        if spec is None or physics is None:
            return None
        return scene_of(physics.model, spec.labels)
    finally:
        world.close()
