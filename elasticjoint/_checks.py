"""Checking parameter vectors: one place for the shape, finiteness and sign rules."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ParameterError

__all__ = ["parameter_vector"]


def parameter_vector(name: str, value: Any, n: int | None = None, *, strict: bool = False) -> np.ndarray:
    """``value`` as a read-only float vector: finite, > 0 (``strict``) or >= 0.

    A scalar is broadcast to ``n`` entries; with ``n`` None the length is free.

    Raises:
        ParameterError: naming ``name`` and the value, for a non-numeric value, a
            wrong shape or length, a non-finite or out-of-sign entry.
    """
    try:
        arr = np.atleast_1d(np.asarray(value, dtype=float)).copy()
    except (TypeError, ValueError) as exc:
        raise ParameterError(name, value, "must be a number or a sequence of numbers") from exc
    if arr.ndim != 1:
        raise ParameterError(name, value, "must be a scalar or a 1-D sequence")
    if n is not None:
        if arr.size == 1:
            arr = np.full(n, arr[0])
        elif arr.size != n:
            raise ParameterError(name, value, f"must have 1 or {n} entries (one per joint), has {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "must be finite")
    if strict and np.any(arr <= 0.0):
        raise ParameterError(name, value, "must be > 0")
    if not strict and np.any(arr < 0.0):
        raise ParameterError(name, value, "must be >= 0")
    arr.setflags(write=False)
    return arr
