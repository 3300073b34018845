"""What a world looks like, so a log describes itself: its bodies' shapes, meshes and cameras.

A world that has a body to draw publishes its `Scene` once, as a `becca.scene` message
(`schemas.messages.WorldScene`) on `becca/<run>/world/scene`, and answers queries there for
whoever joins later; the recorder keeps it in the log. A viewer then draws the robot from the
log or the bus alone, on a machine with no simulator: it never builds the world.

The scene's bodies move by the observation's `body_xyz` (n, 3) and `body_quat` (n, 4) arrays:
row i is the pose of the scene's i-th body, in the world frame (m, z up; w, x, y, z, MuJoCo's
order). Geoms and cameras sit in their body's frame; the fixed geoms (a floor, a base, walls) and
the cameras of no body in the world frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "BODY_QUAT",
    "BODY_XYZ",
    "GEOM_KINDS",
    "CameraPlacement",
    "GeomShape",
    "Mesh",
    "Scene",
]

BODY_XYZ = "body_xyz"
"""Observation array of the scene's bodies' positions, (n, 3), m, world frame."""
BODY_QUAT = "body_quat"
"""Observation array of the scene's bodies' orientations, (n, 4), w, x, y, z."""
GEOM_KINDS = ("sphere", "capsule", "ellipsoid", "cylinder", "box", "mesh")
"""The shapes a scene draws; planes and height fields are left out."""

Pack = Callable[[np.ndarray], Any]
"""How the wire form carries an array (`schemas.messages` packs it as raw bytes)."""
Unpack = Callable[[str, Any], np.ndarray]
"""The way back: (what it is, for the error) and the packed form → the array."""


@dataclass(frozen=True)
class GeomShape:
    """One geom in its body's frame, with MuJoCo's size convention."""

    name: str
    kind: str
    """One of `GEOM_KINDS`."""
    size: tuple[float, float, float]
    """MuJoCo's `geom_size`: radius (sphere), radius and half-length (capsule, cylinder), half
    sizes (box, ellipsoid); unused for a mesh."""
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    """w, x, y, z: the geom's frame in its body's; capsules and cylinders lie along its z."""
    rgba: tuple[float, float, float, float]
    mesh: str = ""
    """A mesh geom's mesh, a key of `Scene.meshes` (its vertices are in the geom's frame)."""


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh, in the frame of the geoms that use it.

    Its vertices are (n, 3) float32, its faces (m, 3) uint32, three indices into the vertices.
    Two meshes are equal when their arrays are (value, dtype and shape).
    """

    vertices: np.ndarray
    faces: np.ndarray

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Mesh):
            return NotImplemented
        return all(
            a.dtype == b.dtype and np.array_equal(a, b)
            for a, b in ((self.vertices, other.vertices), (self.faces, other.faces))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True)
class CameraPlacement:
    """A camera of the world, as MuJoCo places it: looking along its frame's -z, y up."""

    name: str
    body: str
    """The body it rides on; "": the world."""
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    """w, x, y, z in the body's frame."""
    fovy: float
    """Vertical field of view, degrees."""
    resolution: tuple[int, ...] = ()
    """(width, height) of the frames the world renders from it for the agent (its eye); ()
    for a camera the loop does not render from."""


@dataclass(frozen=True)
class Scene:
    """What a viewer draws of a world.

    Each body's shapes, in the order of the pose rows; the fixed shapes; the meshes the shapes
    use; the cameras.
    """

    bodies: dict[str, tuple[GeomShape, ...]]
    fixed: tuple[GeomShape, ...] = ()
    meshes: dict[str, Mesh] = field(default_factory=dict)
    cameras: tuple[CameraPlacement, ...] = ()

    def to_wire(self, pack: Pack) -> dict[str, Any]:
        """The scene as msgpack-able values; mesh arrays go through `pack`."""
        return {
            "bodies": [
                {"name": name, "geoms": [_geom_to_wire(g) for g in geoms]}
                for name, geoms in self.bodies.items()
            ],
            "fixed": [_geom_to_wire(g) for g in self.fixed],
            "meshes": {
                name: {"vertices": pack(m.vertices), "faces": pack(m.faces)}
                for name, m in self.meshes.items()
            },
            "cameras": [_camera_to_wire(c) for c in self.cameras],
        }

    @classmethod
    def from_wire(cls, obj: Any, unpack: Unpack) -> Scene:
        """The scene `to_wire` gave; raises `ValueError` naming what is malformed."""
        top = _map(obj, "scene", ("bodies", "fixed", "meshes", "cameras"))
        meshes = {
            name: _mesh_from_wire(f"meshes.{name}", m, unpack)
            for name, m in _map(top["meshes"], "meshes").items()
        }
        bodies: dict[str, tuple[GeomShape, ...]] = {}
        for i, b in enumerate(_list(top["bodies"], "bodies")):
            b = _map(b, f"bodies[{i}]", ("name", "geoms"))
            name = _text(b["name"], f"bodies[{i}].name")
            if name in bodies:
                raise ValueError(f"scene: body {name!r} is listed twice")
            geoms = _list(b["geoms"], f"bodies[{i}].geoms")
            bodies[name] = tuple(
                _geom_from_wire(f"{name}.geoms[{j}]", g, meshes) for j, g in enumerate(geoms)
            )
        fixed = tuple(
            _geom_from_wire(f"fixed[{j}]", g, meshes)
            for j, g in enumerate(_list(top["fixed"], "fixed"))
        )
        cameras = tuple(
            _camera_from_wire(f"cameras[{j}]", c, set(bodies))
            for j, c in enumerate(_list(top["cameras"], "cameras"))
        )
        return cls(bodies, fixed, meshes, cameras)


def _geom_to_wire(g: GeomShape) -> dict[str, Any]:
    return {
        "name": g.name,
        "kind": g.kind,
        "size": list(g.size),
        "pos": list(g.pos),
        "quat": list(g.quat),
        "rgba": list(g.rgba),
        "mesh": g.mesh,
    }


def _camera_to_wire(c: CameraPlacement) -> dict[str, Any]:
    return {
        "name": c.name,
        "body": c.body,
        "pos": list(c.pos),
        "quat": list(c.quat),
        "fovy": c.fovy,
        "resolution": list(c.resolution),
    }


def _map(obj: Any, where: str, keys: tuple[str, ...] = ()) -> dict[str, Any]:
    if not isinstance(obj, dict) or not all(isinstance(k, str) for k in obj):
        raise ValueError(f"scene: {where} must be a map, got {type(obj).__name__}")
    missing = [k for k in keys if k not in obj]
    if missing:
        raise ValueError(f"scene: {where} has no {', '.join(missing)}")
    return obj


def _list(obj: Any, where: str) -> list[Any]:
    if not isinstance(obj, list):
        raise ValueError(f"scene: {where} must be a list, got {type(obj).__name__}")
    return obj


def _text(obj: Any, where: str) -> str:
    if not isinstance(obj, str):
        raise ValueError(f"scene: {where} must be text, got {obj!r}")
    return obj


def _numbers(obj: Any, where: str, n: int) -> tuple[float, ...]:
    ok = (
        isinstance(obj, list)
        and len(obj) == n
        and all(isinstance(x, int | float) and not isinstance(x, bool) for x in obj)
    )
    if not ok or not all(math.isfinite(x) for x in obj):
        raise ValueError(f"scene: {where} must be {n} finite numbers, got {obj!r}")
    return tuple(float(x) for x in obj)


def _geom_from_wire(where: str, obj: Any, meshes: dict[str, Mesh]) -> GeomShape:
    g = _map(obj, where, ("name", "kind", "size", "pos", "quat", "rgba", "mesh"))
    kind = g["kind"]
    if kind not in GEOM_KINDS:
        raise ValueError(f"scene: {where}.kind must be one of {GEOM_KINDS}, got {kind!r}")
    size = _numbers(g["size"], f"{where}.size", 3)
    rgba = _numbers(g["rgba"], f"{where}.rgba", 4)
    if min(size) < 0 or not all(0.0 <= c <= 1.0 for c in rgba):
        raise ValueError(f"scene: {where}: sizes must be ≥ 0 and colours in [0, 1]")
    mesh = _text(g["mesh"], f"{where}.mesh")
    if (kind == "mesh") != bool(mesh) or (mesh and mesh not in meshes):
        raise ValueError(
            f"scene: {where}: a mesh geom names one of the scene's meshes {sorted(meshes)}, "
            f"and no other geom names one; got kind {kind!r}, mesh {mesh!r}"
        )
    return GeomShape(
        name=_text(g["name"], f"{where}.name"),
        kind=kind,
        size=size,  # type: ignore[arg-type]
        pos=_numbers(g["pos"], f"{where}.pos", 3),  # type: ignore[arg-type]
        quat=_numbers(g["quat"], f"{where}.quat", 4),  # type: ignore[arg-type]
        rgba=rgba,  # type: ignore[arg-type]
        mesh=mesh,
    )


def _mesh_from_wire(where: str, obj: Any, unpack: Unpack) -> Mesh:
    m = _map(obj, where, ("vertices", "faces"))
    vertices = unpack(f"{where}.vertices", m["vertices"])
    faces = unpack(f"{where}.faces", m["faces"])
    if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.dtype.kind != "f":
        raise ValueError(f"scene: {where}.vertices must be (n, 3) floats, got {vertices.shape}")
    if not np.isfinite(vertices).all():
        raise ValueError(f"scene: {where}.vertices contain NaN or inf")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.dtype.kind != "u":
        raise ValueError(f"scene: {where}.faces must be (m, 3) unsigned, got {faces.shape}")
    if faces.size and int(faces.max()) >= len(vertices):
        raise ValueError(f"scene: {where}.faces index vertex {int(faces.max())} of {len(vertices)}")
    return Mesh(vertices, faces)


def _camera_from_wire(where: str, obj: Any, bodies: set[str]) -> CameraPlacement:
    c = _map(obj, where, ("name", "body", "pos", "quat", "fovy", "resolution"))
    body = _text(c["body"], f"{where}.body")
    if body and body not in bodies:
        raise ValueError(f"scene: {where} rides on body {body!r}, not one of {sorted(bodies)}")
    (fovy,) = _numbers([c["fovy"]], f"{where}.fovy", 1)
    if not 0.0 < fovy < 180.0:
        raise ValueError(f"scene: {where}.fovy must lie in (0, 180) degrees, got {fovy}")
    res = _list(c["resolution"], f"{where}.resolution")
    if res and (len(res) != 2 or not all(type(x) is int and x > 0 for x in res)):
        raise ValueError(f"scene: {where}.resolution must be [] or [width, height], got {res!r}")
    return CameraPlacement(
        name=_text(c["name"], f"{where}.name"),
        body=body,
        pos=_numbers(c["pos"], f"{where}.pos", 3),  # type: ignore[arg-type]
        quat=_numbers(c["quat"], f"{where}.quat", 4),  # type: ignore[arg-type]
        fovy=fovy,
        resolution=tuple(res),
    )
