"""Poses and shapes of a MuJoCo world's robot bodies, so recordings and Rerun show the robot move.

Each MuJoCo world adds two arrays to its observation: `body_xyz` (n, 3), the named bodies'
positions in the world frame (m, z up), and `body_quat` (n, 4), their orientations (w, x, y, z,
MuJoCo's order). Their specs carry the body names as `labels`, so the run's interface says
which row is which. float32 keeps the cost small (28 bytes a body a step); preprocessing and
reward never read them. The shapes travel once: `scene_of` reads them, the meshes and the
cameras from the model into the world's `Scene` (`schemas.scene`), which the world process
publishes when the run starts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from schemas.scene import BODY_QUAT, BODY_XYZ, CameraPlacement, GeomShape, Mesh, Scene
from schemas.specs import ArraySpec

__all__ = ["BodyPoses", "body_specs", "scene_of"]

POSE_DTYPE = "float32"
"""Millimetre precision within 100 m at half float64's size."""
MESH = 7
"""mjGEOM_MESH: a geom drawn from its mesh's vertices and faces."""
SHAPE_KINDS = {2: "sphere", 3: "capsule", 4: "ellipsoid", 5: "cylinder", 6: "box", MESH: "mesh"}
"""MuJoCo geom types (mjtGeom) a scene draws; planes and height fields are left out."""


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


def _floats(values: Any) -> tuple[float, ...]:
    return tuple(float(v) for v in values)


def _mesh(model: Any, mesh: int) -> Mesh:
    """Mesh `mesh` of the model: its vertices, in the frame of the geoms that use it, and faces."""
    v0, nv = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
    f0, nf = int(model.mesh_faceadr[mesh]), int(model.mesh_facenum[mesh])
    return Mesh(
        vertices=np.array(model.mesh_vert[v0 : v0 + nv], dtype=np.float32),
        faces=np.array(model.mesh_face[f0 : f0 + nf], dtype=np.uint32),
    )


def _shapes(model: Any, body: int, meshes: dict[str, Mesh]) -> tuple[GeomShape, ...]:
    """The drawn geoms of `body`; the meshes they use are added to `meshes`."""
    out = []
    for g in range(int(model.ngeom)):
        kind = SHAPE_KINDS.get(int(model.geom_type[g]))
        if int(model.geom_bodyid[g]) != body or kind is None:
            continue
        mesh = ""
        if kind == "mesh":
            m = int(model.geom_dataid[g])
            mesh = model.mesh(m).name or f"mesh_{m}"
            meshes.setdefault(mesh, _mesh(model, m))
        mat = int(model.geom_matid[g])
        rgba = model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]
        out.append(
            GeomShape(
                name=model.geom(g).name or f"geom_{g}",
                kind=kind,
                size=_floats(model.geom_size[g]),  # type: ignore[arg-type]
                pos=_floats(model.geom_pos[g]),  # type: ignore[arg-type]
                quat=_floats(model.geom_quat[g]),  # type: ignore[arg-type]
                rgba=_floats(rgba),  # type: ignore[arg-type]
                mesh=mesh,
            )
        )
    return tuple(out)


def _cameras(
    model: Any, bodies: tuple[str, ...], eye: str | None, eye_size: tuple[int, int]
) -> tuple[CameraPlacement, ...]:
    """The model's cameras on the world body or on one of `bodies`, the eye with its frames' size.

    A camera on another body is left out: nothing would move it with what it rides on.
    """
    out = []
    for c in range(int(model.ncam)):
        body_id = int(model.cam_bodyid[c])
        body = "" if body_id == 0 else model.body(body_id).name
        if body and body not in bodies:
            continue
        name = model.cam(c).name or f"camera_{c}"
        out.append(
            CameraPlacement(
                name=name,
                body=body,
                pos=_floats(model.cam_pos[c]),  # type: ignore[arg-type]
                quat=_floats(model.cam_quat[c]),  # type: ignore[arg-type]
                fovy=float(model.cam_fovy[c]),
                resolution=eye_size if name == eye else (),
            )
        )
    return tuple(out)


def scene_of(
    model: Any, names: tuple[str, ...], eye: str | None = None, eye_size: tuple[int, int] = (0, 0)
) -> Scene:
    """The scene of `model`: the shapes of the bodies `names` and of its world body, and more.

    Also the meshes the shapes use and the cameras (`eye`, the one the agent sees through,
    renders `eye_size` frames).
    """
    meshes: dict[str, Mesh] = {}
    bodies = {n: _shapes(model, int(model.body(n).id), meshes) for n in names}
    fixed = _shapes(model, 0, meshes)
    return Scene(bodies, fixed, meshes, _cameras(model, names, eye, eye_size))
