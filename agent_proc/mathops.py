"""Small numeric helpers shared by every part of the agent: angle similarity, growth.

Vector angles are the paper's distance between inputs and features and between states, so
`angle_similarity` is shared; `grow` sizes the preallocated arrays the agent's state lives in.
"""

from __future__ import annotations

import numpy as np

__all__ = ["angle_similarity", "grow", "widen"]

HALF_PI = np.pi / 2.0
"""A right angle: the angle at which two non-negative vectors share nothing (similarity 0)."""

TINY = 1e-300
"""Added to norms so that an empty vector gives similarity 0 instead of a division by zero."""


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
