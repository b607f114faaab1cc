"""JSON of the package's outputs: numpy values and paths written as plain numbers, lists and strings."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

__all__ = []


def json_default(value: Any) -> Any:
    """``json.dumps(..., default=json_default)``: numpy scalars and arrays, paths; TypeError for anything else."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    raise TypeError(f"{type(value).__name__} {value!r} is not JSON-able")
