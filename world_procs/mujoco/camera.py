"""Offscreen rendering of a MuJoCo camera: small RGB frames for the camera worlds, on the CPU.

`MUJOCO_GL` picks the OpenGL backend, as it does for MuJoCo itself: `egl` (headless; Mesa's
software EGL on a CPU-only machine, the driver's on a GPU) or `osmesa` (software). When it is
unset, `egl` is tried first and `osmesa` next, each in a short subprocess: PyOpenGL binds to
one platform when it is first imported, so a backend that fails in this process could not be
swapped for another. The choice is logged once and written back to `MUJOCO_GL`, so processes
started from this one skip the probe. Neither working is a `RenderingUnavailable` error that
says what to install.

`Camera` owns its GL context, scene and render context, and renders one camera of a model (frames are uint8 H x W x 3, row 0 at the top). Models keep `<quality shadowsize="0"
offsamples="0"/>` so a 64 x 64 frame costs well under a millisecond on the CPU.
"""

from __future__ import annotations

import atexit
import importlib
import logging
import os
import subprocess
import sys
import weakref
from typing import Any

import numpy as np

from schemas.errors import BeccaError

from .model import import_mujoco

__all__ = ["BACKENDS", "Camera", "RenderingUnavailable", "gl_backend"]

log = logging.getLogger("camera")

BACKENDS = ("egl", "osmesa")
"""OpenGL backends tried in order when `MUJOCO_GL` is unset: EGL is the faster where a GPU is."""
PROBE_TIMEOUT_S = 30.0
"""Longest a backend probe may take (importing MuJoCo and making a tiny context)."""
PROBE = "import mujoco.{0} as b; c = b.GLContext(8, 8); c.make_current(); c.free()"
"""What a probe runs: a backend works when this exits 0."""
MAX_GEOMS = 1000
"""Geoms the scene has room for: the camera worlds have a few dozen."""
INSTALL_HINT = "apt-get install -y libegl1 (EGL) or apt-get install -y libosmesa6 (OSMesa)"
QUIET_LOGGERS = ("OpenGL.acceleratesupport",)
"""PyOpenGL loggers that announce, at INFO on every import, an optional module it lacks."""

_chosen: str | None = None


class RenderingUnavailable(BeccaError, RuntimeError):
    """No OpenGL backend (EGL or OSMesa) can make an offscreen context on this machine."""


def _probe(backend: str) -> str | None:
    """None when `backend` makes a context in a fresh interpreter, else the reason it failed."""
    env = {**os.environ, "MUJOCO_GL": backend}
    env.pop("PYOPENGL_PLATFORM", None)
    try:
        done = subprocess.run(
            [sys.executable, "-c", PROBE.format(backend)],
            env=env,
            capture_output=True,
            text=True,
            timeout=PROBE_TIMEOUT_S,
        )
    except subprocess.TimeoutExpired:
        return f"no context within {PROBE_TIMEOUT_S:g} s"
    if done.returncode == 0:
        return None
    lines = done.stderr.strip().splitlines()
    return lines[-1] if lines else f"exit code {done.returncode}"


def gl_backend() -> str:
    """The OpenGL backend to render with: `MUJOCO_GL` if set, else the first of `BACKENDS` that works.

    Raises:
        RenderingUnavailable: `MUJOCO_GL` names something else, or no backend works.
    """
    global _chosen
    if _chosen is not None:
        return _chosen
    wanted = os.environ.get("MUJOCO_GL", "").strip().lower()
    if wanted:
        if wanted not in BACKENDS:
            raise RenderingUnavailable(
                f"MUJOCO_GL={wanted!r} cannot render offscreen here; use one of {BACKENDS}"
            )
        _chosen = wanted
        return wanted
    failures = {}
    for backend in BACKENDS:
        reason = _probe(backend)
        if reason is None:
            if failures:
                log.warning(
                    "rendering with MUJOCO_GL=%s: %s",
                    backend,
                    "; ".join(f"{b} failed ({r})" for b, r in failures.items()),
                )
            else:
                log.info("rendering with MUJOCO_GL=%s", backend)
            os.environ["MUJOCO_GL"] = _chosen = backend
            return backend
        failures[backend] = reason
    raise RenderingUnavailable(
        "no OpenGL backend can render offscreen: "
        + "; ".join(f"MUJOCO_GL={b}: {r}" for b, r in failures.items())
        + f". Install one: {INSTALL_HINT}"
    )


class Camera:
    """Renders one camera of a model to uint8 RGB frames of a fixed size.

    Args:
        model: The `mujoco.MjModel` (its `visual.global.offwidth/offheight` must be at least
            the frame's size; MuJoCo's default is 640 x 480).
        camera: Name of the model's fixed camera; None: MuJoCo's default free camera, which
            frames the whole model (for models without a camera of their own).
        width: Frame width, pixels.
        height: Frame height, pixels.
    """

    def __init__(self, model: Any, camera: str | None, width: int, height: int) -> None:
        mujoco = self.mujoco = import_mujoco()
        backend = gl_backend()
        for name in QUIET_LOGGERS:
            logging.getLogger(name).setLevel(logging.WARNING)
        gl = importlib.import_module(f"mujoco.{backend}")
        self.model = model
        self.shape = (height, width, 3)
        self._gl: Any = gl.GLContext(width, height)
        self._gl.make_current()
        self._context: Any = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=MAX_GEOMS)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        if camera is None:
            mujoco.mjv_defaultFreeCamera(model, self._camera)
        else:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._camera.fixedcamid = int(model.camera(camera).id)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty(self.shape, dtype=np.uint8)
        atexit.register(_close_at_exit, weakref.ref(self))

    def render(self, data: Any) -> np.ndarray:
        """The camera's view of `data`'s current state: a new uint8 array of `shape`."""
        if self._gl is None:
            raise RuntimeError("Camera is closed; make a new one")
        mujoco = self.mujoco
        self._gl.make_current()
        mujoco.mjv_updateScene(
            self.model,
            data,
            self._option,
            None,
            self._camera,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return np.flipud(self._pixels).copy()  # OpenGL's row 0 is the bottom

    def close(self) -> None:
        """Frees the render and GL contexts (idempotent)."""
        if self._gl is not None:
            self._gl.make_current()
            self._context.free()
            self._gl.free()
        self._gl = None

    def __enter__(self) -> Camera:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _close_at_exit(ref: weakref.ref[Camera]) -> None:
    """Closes a camera still open at exit: the GL libraries' own finalizers fail at shutdown."""
    camera = ref()
    if camera is not None:
        camera.close()
