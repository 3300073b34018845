"""Keeps a Python thread state alive on each Zenoh thread that calls into Python.

Zenoh calls a subscriber's Python callback from its own (Rust) threads. Each call takes the
GIL with `PyGILState_Ensure`; on a thread Python did not start, that makes a fresh thread
state, and the matching release destroys it again. Every message therefore paid for a new
thread state and its frame stack, which CPython 3.11 maps and unmaps with mmap/munmap: one of
each per message on the lockstep path (counted with `perf stat -e syscalls:sys_enter_mmap`).
One extra `PyGILState_Ensure`, never released, keeps the thread's state for the thread's life,
so later calls reuse it. Zenoh's threads are shared by every session of the process and live
as long as it does; so does each kept state.
"""

from __future__ import annotations

import ctypes
import sys
import threading

__all__ = ["keep_thread_state"]

_kept = threading.local()
_ensure = (
    getattr(ctypes.pythonapi, "PyGILState_Ensure", None)
    if sys.implementation.name == "cpython"
    else None
)


def keep_thread_state() -> None:
    """Call first thing in a callback Zenoh runs: the thread's Python state outlives the call."""
    if _ensure is not None and not getattr(_kept, "yes", False):
        _ensure()  # holding the GIL already: this only raises the thread's hold count
        _kept.yes = True
