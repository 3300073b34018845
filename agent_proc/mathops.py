"""Small numeric helpers shared by every part of the agent: bounded sum, angle similarity, growth.

The paper adds values in (-1, 1) "nonlinearly such that no actions are executed with a magnitude
greater than one"; `bounded_sum` is that operation. Vector angles are the paper's distance between
inputs and features and between states, so `angle_similarity` is shared too.
"""

from __future__ import annotations

import numpy as np

__all__ = ["bounded_sum", "bounded_sum_scalar", "angle_similarity", "grow", "widen"]

HALF_PI = np.pi / 2.0
"""A right angle: the angle at which two non-negative vectors share nothing (similarity 0)."""


SATURATION = 1.0 - 1e-12
"""Largest magnitude mapped through x / (1 - |x|); keeps a full-strength 1 finite (about 1e12)."""
TINY = 1e-300
"""Added to norms so that an empty vector gives similarity 0 instead of a division by zero."""


def bounded_sum(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """Adds values in [-1, 1] without leaving [-1, 1].

    Each value x is mapped to t = x / (1 - |x|), the t's are added and mapped back with
    t / (1 + |t|). Two values in [0, 1) give a value in [0, 1) larger than either; a value of 1
    (a full-strength deliberate action) stays 1 to within 1e-12, and opposite values cancel.

    Args:
        a: Values in [-1, 1].
        b: Values in [-1, 1], broadcastable against `a`.

    Returns:
        The bounded sum, elementwise, as a float64 array.
    """
    # np.minimum/np.maximum rather than np.clip: the same values, without np.clip's overhead,
    # which dominates on the few-element arrays of one step.
    a = np.maximum(np.minimum(a, SATURATION), -SATURATION)
    b = np.maximum(np.minimum(b, SATURATION), -SATURATION)
    t = a / (1.0 - np.abs(a)) + b / (1.0 - np.abs(b))
    return t / (1.0 + np.abs(t))


def bounded_sum_scalar(a: float, b: float) -> float:
    """`bounded_sum` of two Python floats, in plain float arithmetic (the same IEEE result)."""
    a = max(min(a, SATURATION), -SATURATION)
    b = max(min(b, SATURATION), -SATURATION)
    t = a / (1.0 - abs(a)) + b / (1.0 - abs(b))
    return t / (1.0 + abs(t))


def angle_similarity(dots: np.ndarray, norms: np.ndarray) -> np.ndarray:
    """Turns dot products into the paper's angle similarity, 1 - angle / (pi / 2).

    Args:
        dots: Dot products p . q.
        norms: The products |p| |q|, same shape; a zero norm gives similarity 0.

    Returns:
        1 for the same direction, 0 for orthogonal (or empty) vectors, negative beyond.
    """
    cos = dots / (norms + TINY)
    np.minimum(cos, 1.0, out=cos)  # rounding can pass 1; np.clip is slower on small arrays
    np.maximum(cos, -1.0, out=cos)
    angle = np.arccos(cos, out=cos)
    angle *= -1.0 / HALF_PI
    angle += 1.0
    return angle


def grow(array: np.ndarray, needed: int, axis: int = 0, limit: int | None = None) -> np.ndarray:
    """Returns `array` with at least `needed` slots along `axis`, doubling its capacity.

    State lives in preallocated arrays used through `[:n]` views; doubling keeps the number of
    reallocations logarithmic in the final size. New slots are zero.

    Args:
        array: The current storage.
        needed: The number of slots required along `axis`.
        axis: The axis to grow.
        limit: Largest capacity to allocate (a bounded table never grows past its bound).

    Returns:
        `array` itself when it is large enough, else a larger zero-padded copy.
    """
    capacity = array.shape[axis]
    if needed <= capacity:
        return array
    new_capacity = max(needed, 2 * capacity, 8)
    if limit is not None:
        new_capacity = max(needed, min(new_capacity, limit))
    shape = list(array.shape)
    shape[axis] = new_capacity
    out = np.zeros(shape, dtype=array.dtype)
    index = [slice(None)] * array.ndim
    index[axis] = slice(0, capacity)
    out[tuple(index)] = array
    return out


def widen(array: np.ndarray, size: int, axis: int = 0) -> np.ndarray:
    """Returns `array` zero-padded to exactly `size` slots along `axis` (a layout that grew)."""
    shape = list(array.shape)
    shape[axis] = size
    out = np.zeros(shape, dtype=array.dtype)
    index = [slice(None)] * array.ndim
    index[axis] = slice(0, array.shape[axis])
    out[tuple(index)] = array
    return out
