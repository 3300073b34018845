"""Offscreen rendering of a MuJoCo camera: small RGB frames for the camera worlds, on the CPU.

`MUJOCO_GL` picks the OpenGL backend, as it does for MuJoCo itself: `egl` (headless; Mesa's
software EGL on a CPU-only machine, the driver's on a GPU) or `osmesa` (software). When it is
unset, `egl` is tried first and `osmesa` next, each in a short subprocess: PyOpenGL binds to
one platform when it is first imported, so a backend that fails in this process could not be
swapped for another. The choice is logged once and written back to `MUJOCO_GL`, so processes
started from this one skip the probe. Neither working is a `RenderingUnavailable` error that
says what to install.

`Camera` owns its GL context, scene and render context, and renders one camera of a model
(frames are uint8 H x W x 3, row 0 at the top). Models keep `<quality shadowsize="0"
offsamples="0"/>` so a 64 x 64 frame costs well under a millisecond on the CPU.

Every GL call of a camera runs in one thread of its own (`GLThread`), from making the context
to freeing it. A GL context is current in one thread at a time, and a world is made in a
process's main thread, stepped from the bus's callback thread and closed in the main thread
again: EGL refuses to make the context current in a second thread while the first still holds
it (`EGL_BAD_ACCESS`). Releasing it after every frame instead costs about 0.3 ms a frame
(64 x 64, Mesa's software EGL), handing the frame to the GL thread about 0.02 ms.
"""

from __future__ import annotations

import atexit
import importlib
import logging
import os
import queue
import subprocess
import sys
import threading
import weakref
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

import numpy as np

from schemas.errors import BeccaError

from .model import import_mujoco

__all__ = ["BACKENDS", "Camera", "GLThread", "RenderingUnavailable", "gl_backend"]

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
T = TypeVar("T")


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


class GLThread:
    """One thread that runs every call given to it, in order: the only thread a GL context sees.

    A daemon, so a camera left open does not hold the interpreter at exit; `stop()` ends it.
    """

    def __init__(self, name: str) -> None:
        self._calls: queue.SimpleQueue[tuple[Callable[[], Any], Future] | None] = (
            queue.SimpleQueue()
        )
        self._thread = threading.Thread(target=self._serve, name=name, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        while (item := self._calls.get()) is not None:
            fn, done = item
            try:
                done.set_result(fn())
            except BaseException as e:  # handed to the caller, who raises it
                done.set_exception(e)

    def call(self, fn: Callable[[], T]) -> T:
        """Runs `fn` in this thread and returns its result (or raises its exception)."""
        if threading.current_thread() is self._thread:
            return fn()
        done: Future[T] = Future()
        self._calls.put((fn, done))
        return done.result()

    def stop(self) -> None:
        """Ends the thread once the calls already given have run."""
        self._calls.put(None)
        if threading.current_thread() is not self._thread:
            self._thread.join()


class Camera:
    """Renders one camera of a model to uint8 RGB frames of a fixed size.

    Args:
        model: The `mujoco.MjModel` (its `visual.global.offwidth/offheight` must be at least
            the frame's size; MuJoCo's default is 640 x 480).
        camera: Name of the model's fixed camera; None: MuJoCo's default free camera, which
            frames the whole model (for models without a camera of their own).
        width: Frame width, pixels.
        height: Frame height, pixels.

    Any thread may render and close it: the GL work runs in the camera's own `GLThread`.
    """

    def __init__(self, model: Any, camera: str | None, width: int, height: int) -> None:
        mujoco = self.mujoco = import_mujoco()
        backend = gl_backend()
        for name in QUIET_LOGGERS:
            logging.getLogger(name).setLevel(logging.WARNING)
        self.model = model
        self.shape = (height, width, 3)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        if camera is None:
            mujoco.mjv_defaultFreeCamera(model, self._camera)
        else:
            self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
            self._camera.fixedcamid = int(model.camera(camera).id)
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty(self.shape, dtype=np.uint8)
        self._lock = threading.Lock()
        """Held while a frame renders or the camera closes: no frame meets a freed context."""
        self._thread: GLThread | None = GLThread(f"gl-{camera or 'free'}")
        try:
            self._thread.call(lambda: self._open(backend, width, height))
        except BaseException:
            self._thread.stop()
            self._thread = None
            raise
        atexit.register(_close_at_exit, weakref.ref(self))

    def _open(self, backend: str, width: int, height: int) -> None:
        """Makes the GL context, current in the GL thread for good, and the scene (GL thread)."""
        mujoco = self.mujoco
        gl = importlib.import_module(f"mujoco.{backend}")
        self._gl: Any = gl.GLContext(width, height)
        self._gl.make_current()
        self._context: Any = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._scene = mujoco.MjvScene(self.model, maxgeom=MAX_GEOMS)

    def render(self, data: Any) -> np.ndarray:
        """The camera's view of `data`'s current state: a new uint8 array of `shape`."""
        with self._lock:
            if self._thread is None:
                raise RuntimeError("Camera is closed; make a new one")
            return self._thread.call(lambda: self._render(data))

    def _render(self, data: Any) -> np.ndarray:
        mujoco = self.mujoco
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
        """Frees the render and GL contexts in the GL thread, and ends it (idempotent)."""
        with self._lock:
            thread, self._thread = self._thread, None
            if thread is None:
                return
            try:
                thread.call(self._free)
            finally:
                thread.stop()

    def _free(self) -> None:
        self._context.free()
        self._gl.free()

    def __enter__(self) -> Camera:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _close_at_exit(ref: weakref.ref[Camera]) -> None:
    """Closes a camera still open at exit: the GL libraries' own finalizers fail at shutdown."""
    camera = ref()
    if camera is not None:
        camera.close()
