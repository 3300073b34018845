"""Rerun entities of a world's scene: each body's shapes and cameras once, its pose at every step.

A body is the entity `world/<body>`: its `Transform3D` (logged per step from the observation's
`body_xyz`/`body_quat`) moves its shapes, `world/<body>/<geom>`, logged once as static in the
body's frame, sized from the scene's geoms (a mesh geom as a `Mesh3D` of its mesh), and its
cameras, `world/<body>/cameras/<camera>`, each a static transform and pinhole (the frustum the
camera sees). The world's own geoms (a base, walls) are static under `world/scene/<geom>`, its
cameras under `world/scene/cameras/<camera>`. The scene comes from the log or the bus
(`schemas.scene`): nothing here needs the world's simulator.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from schemas.scene import CameraPlacement, GeomShape, Scene

__all__ = ["WORLD", "body_entity", "log_poses", "log_scene", "shape_archetype"]

WORLD = "world"
"""Root entity of the 3D view (z up, metres, as MuJoCo)."""
SCENE = f"{WORLD}/scene"
"""Parent of the fixed geoms and of the world's cameras."""
CAMERAS = "cameras"
"""Child of a body (or of `SCENE`) holding its cameras."""
FRUSTUM_M = 0.1
"""Depth of a camera's drawn frustum: visible beside the robot, not across the room."""


def body_entity(name: str) -> str:
    """The entity path of the body `name`."""
    return f"{WORLD}/{name}"


def _xyzw(wxyz: Any) -> list[float]:
    w, x, y, z = (float(q) for q in wxyz)
    return [x, y, z, w]


def _rotate(wxyz: tuple[float, ...], v: np.ndarray) -> np.ndarray:
    """`v` (a vector, or rows of vectors) rotated by the unit quaternion `wxyz`."""
    w, u = wxyz[0], np.asarray(wxyz[1:])
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def shape_archetype(rr: Any, g: GeomShape, scene: Scene) -> Any:
    """The Rerun archetype drawing the geom `g` of `scene` in its body's frame."""
    colour = [round(255 * c) for c in g.rgba]
    pos = np.asarray(g.pos)
    if g.kind == "mesh":
        mesh = scene.meshes[g.mesh]
        vertices = _rotate(g.quat, mesh.vertices.astype(np.float64)) + pos
        return rr.Mesh3D(
            vertex_positions=vertices, triangle_indices=mesh.faces, albedo_factor=colour
        )
    pose = {"quaternions": [_xyzw(g.quat)], "colors": [colour]}
    solid = rr.components.FillMode.Solid
    if g.kind in ("sphere", "ellipsoid"):
        half = [g.size[0]] * 3 if g.kind == "sphere" else list(g.size)
        return rr.Ellipsoids3D(half_sizes=[half], centers=[pos], fill_mode=solid, **pose)
    if g.kind == "box":
        return rr.Boxes3D(half_sizes=[list(g.size)], centers=[pos], fill_mode=solid, **pose)
    radius, half_length = g.size[0], g.size[1]
    if g.kind == "capsule":  # Rerun's capsule starts at its origin and runs along +z
        start = pos - _rotate(g.quat, np.array([0.0, 0.0, half_length]))
        return rr.Capsules3D(
            lengths=[2 * half_length], radii=[radius], translations=[start], **pose
        )
    if g.kind == "cylinder":
        return rr.Cylinders3D(
            lengths=[2 * half_length], radii=[radius], centers=[pos], fill_mode=solid, **pose
        )
    raise ValueError(f"geom {g.name!r}: no Rerun shape for kind {g.kind!r}")


def _log_camera(rec: Any, rr: Any, path: str, c: CameraPlacement) -> None:
    """The camera's placement and its frustum (MuJoCo's camera looks along -z, y up: RUB)."""
    aspect = c.resolution[0] / c.resolution[1] if c.resolution else 1.0
    rec.log(
        path,
        rr.Transform3D(translation=list(c.pos), quaternion=rr.Quaternion(xyzw=_xyzw(c.quat))),
        rr.Pinhole(
            fov_y=math.radians(c.fovy),
            aspect_ratio=aspect,
            camera_xyz=rr.ViewCoordinates.RUB,
            image_plane_distance=FRUSTUM_M,
        ),
        static=True,
    )


def log_scene(rec: Any, rr: Any, scene: Scene) -> list[str]:
    """Logs every shape and camera of `scene` as static; returns their entity paths."""
    paths = []
    for body, shapes in scene.bodies.items():
        for g in shapes:
            paths.append(f"{body_entity(body)}/{g.name}")
            rec.log(paths[-1], shape_archetype(rr, g, scene), static=True)
    for g in scene.fixed:
        paths.append(f"{SCENE}/{g.name}")
        rec.log(paths[-1], shape_archetype(rr, g, scene), static=True)
    for c in scene.cameras:
        paths.append(f"{body_entity(c.body) if c.body else SCENE}/{CAMERAS}/{c.name}")
        _log_camera(rec, rr, paths[-1], c)
    return paths


def log_poses(rec: Any, rr: Any, names: list[str], xyz: np.ndarray, quat: np.ndarray) -> list[str]:
    """Logs one Transform3D per body (rows of `xyz` and `quat`, w, x, y, z); returns the paths."""
    paths = [body_entity(n) for n in names]
    for path, p, q in zip(paths, xyz, quat, strict=True):
        rec.log(path, rr.Transform3D(translation=p, quaternion=rr.Quaternion(xyzw=_xyzw(q))))
    return paths
