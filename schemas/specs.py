"""Small typed array specs: the shapes, dtypes and bounds every process agrees on.

Modelled on dm_env's specs: a spec names the thing it checks, so a rejection says which stream
and which field was wrong, and it can make a valid value for tests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ArraySpec", "BoundedArraySpec", "SpecViolation"]


class SpecViolation(ValueError):
    """A value does not fit its spec; `reason` says how, as the wire contract counts it."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason
        """One of wrong_length (shape), bad_field (dtype, whole numbers), nonfinite, out_of_range."""


@dataclass(frozen=True)
class ArraySpec:
    """An array of fixed shape and dtype, finite unless `allow_nonfinite`."""

    name: str
    shape: tuple[int, ...]
    dtype: str = "float64"
    allow_nonfinite: bool = False
    labels: tuple[str, ...] = ()
    """Names of the rows along the first axis (e.g. the bodies of `body_xyz`), or none."""

    def __post_init__(self) -> None:
        if self.labels and (not self.shape or len(self.labels) != self.shape[0]):
            raise ValueError(
                f"{self.name}: {len(self.labels)} labels for shape {tuple(self.shape)}, "
                "expected one per row of the first axis"
            )

    def validate(self, value: object) -> np.ndarray:
        """Returns `value` as an array of this spec's dtype, or raises `ValueError` naming the spec."""
        arr = np.asarray(value)
        if arr.shape != tuple(self.shape):
            raise SpecViolation(
                "wrong_length",
                f"{self.name}: expected shape {tuple(self.shape)}, got shape {arr.shape}",
            )
        if arr.dtype.kind not in "biuf":
            raise SpecViolation(
                "bad_field", f"{self.name}: expected a numeric array, got dtype {arr.dtype}"
            )
        if not self.allow_nonfinite and arr.dtype.kind == "f" and not np.isfinite(arr).all():
            bad = np.flatnonzero(~np.isfinite(arr.ravel()))[:5].tolist()
            raise SpecViolation(
                "nonfinite", f"{self.name}: non-finite values (NaN or inf) at flat index {bad}"
            )
        out = arr.astype(self.dtype, copy=False)
        if out.dtype.kind in "iu" and arr.dtype.kind == "f" and not np.array_equal(out, arr):
            raise SpecViolation(
                "bad_field", f"{self.name}: expected whole numbers for dtype {self.dtype}"
            )
        return out

    def nbytes(self) -> int:
        """Bytes of one value on the wire (its data, without the envelope)."""
        return int(np.prod(self.shape, dtype=np.int64)) * np.dtype(self.dtype).itemsize

    def generate_value(self) -> np.ndarray:
        """Returns a valid value (zeros), for tests."""
        return np.zeros(self.shape, dtype=self.dtype)


@dataclass(frozen=True)
class BoundedArraySpec(ArraySpec):
    """An array whose every element lies in [minimum, maximum]."""

    minimum: float = 0.0
    maximum: float = 1.0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.minimum <= self.maximum:
            raise ValueError(
                f"{self.name}: minimum {self.minimum} is greater than maximum {self.maximum}"
            )

    def validate(self, value: object) -> np.ndarray:
        """As `ArraySpec.validate`, and every element must lie within the bounds."""
        out = super().validate(value)
        if out.size:
            lo, hi = out.min(), out.max()
            if lo < self.minimum or hi > self.maximum:
                idx = np.flatnonzero((out < self.minimum) | (out > self.maximum))[:5].tolist()
                raise SpecViolation(
                    "out_of_range",
                    f"{self.name}: values must lie in [{self.minimum}, {self.maximum}], "
                    f"got min {lo:g} and max {hi:g} (bad flat index {idx})",
                )
        return out

    def generate_value(self) -> np.ndarray:
        """Returns a valid value (every element at the minimum), for tests."""
        return np.full(self.shape, self.minimum, dtype=self.dtype)
