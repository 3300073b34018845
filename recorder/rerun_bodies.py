"""Rerun entities of a MuJoCo world's robot: each body's shapes once, its pose at every step.

A body is the entity `world/<body>`: its `Transform3D` (logged per step from the observation's
`body_xyz`/`body_quat`) moves its shapes, `world/<body>/<geom>`, logged once as static in the
body's frame, sized from the model's geoms. The world body's geoms (a base, walls) are static
under `world/scene/<geom>`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from world_procs.mujoco.bodies import GeomShape, Scene

__all__ = ["WORLD", "body_entity", "log_poses", "log_scene", "shape_archetype"]

WORLD = "world"
"""Root entity of the 3D view (z up, metres, as MuJoCo)."""
SCENE = f"{WORLD}/scene"
"""Parent of the fixed geoms."""


def body_entity(name: str) -> str:
    """The entity path of the body `name`."""
    return f"{WORLD}/{name}"


def _xyzw(wxyz: Any) -> list[float]:
    w, x, y, z = (float(q) for q in wxyz)
    return [x, y, z, w]


def _rotate(wxyz: tuple[float, ...], v: np.ndarray) -> np.ndarray:
    """`v` rotated by the unit quaternion `wxyz`."""
    w, u = wxyz[0], np.asarray(wxyz[1:])
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def shape_archetype(rr: Any, g: GeomShape) -> Any:
    """The Rerun archetype drawing the geom `g` in its body's frame."""
    pose = {"quaternions": [_xyzw(g.quat)], "colors": [[round(255 * c) for c in g.rgba]]}
    solid = rr.components.FillMode.Solid
    pos = np.asarray(g.pos)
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


def log_scene(rec: Any, rr: Any, scene: Scene) -> list[str]:
    """Logs every shape of `scene` as static; returns their entity paths."""
    paths = []
    for body, shapes in scene.bodies.items():
        for g in shapes:
            paths.append(f"{body_entity(body)}/{g.name}")
            rec.log(paths[-1], shape_archetype(rr, g), static=True)
    for g in scene.fixed:
        paths.append(f"{SCENE}/{g.name}")
        rec.log(paths[-1], shape_archetype(rr, g), static=True)
    return paths


def log_poses(rec: Any, rr: Any, names: list[str], xyz: np.ndarray, quat: np.ndarray) -> list[str]:
    """Logs one Transform3D per body (rows of `xyz` and `quat`, w, x, y, z); returns the paths."""
    paths = [body_entity(n) for n in names]
    for path, p, q in zip(paths, xyz, quat, strict=True):
        rec.log(path, rr.Transform3D(translation=p, quaternion=rr.Quaternion(xyzw=_xyzw(q))))
    return paths
