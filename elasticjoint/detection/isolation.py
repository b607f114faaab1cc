"""Isolation: which link was hit, from the momentum residual (the report's Figure 1, after detection).

A force on link ``k`` produces torque only on joints ``1..k``: the last joint
whose residual component is above its threshold is the struck link's own.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["isolate", "isolate_series"]


def isolate(r: ArrayLike, thresholds: ArrayLike) -> int:
    """The struck link: the last joint index ``j`` (1-based) with ``|r_j| > eps_j``; 0 if none.

    A force on link ``k`` produces torque only on joints ``1..k`` (the
    Jacobian's columns ``k+1..n`` vanish for a point on link ``k``), so the
    last joint that sees a torque is the struck link's own joint. Limits:
    a force whose line of action meets joint ``k``'s axis (or is parallel to
    it) gives zero torque there and the rule answers a lower link; so does a
    torque on joint ``k`` below its threshold. Two simultaneous contacts give
    the outermost one.
    """
    r = np.asarray(r, dtype=float)
    above = np.flatnonzero(np.abs(r) > np.asarray(thresholds, dtype=float))
    return int(above[-1] + 1) if above.size else 0


def isolate_series(r: ArrayLike, thresholds: ArrayLike) -> np.ndarray:
    """:func:`isolate` for every row of an (N, n) array of residuals: (N,) int, 0 where none."""
    r = np.asarray(r, dtype=float)
    above = np.abs(r) > np.asarray(thresholds, dtype=float)
    n = r.shape[1]
    # last True per row: n - (index of the first True in the reversed row)
    last = n - np.argmax(above[:, ::-1], axis=1)
    return np.where(above.any(axis=1), last, 0).astype(np.int16)

