"""The detectors a campaign compares, as functions of the logged residuals.

A detector is a leaf or an any-of rule over leaves:

* ``"sigma"``: the energy residual, ``|sigma| > eps_sigma``;
* ``"r"``: the link momentum residual, any joint ``|r_j| > eps_j``;
* ``"r_total"``: the total momentum residual, any joint ``|r_total,j| > eps_j``;
* ``"r_scaled"``: the link momentum residual against thresholds that follow
  the measured joint torque, any joint ``|r_j| > eps_j L_j`` with ``L`` the
  torque level of :class:`~elasticjoint.monitors.torque_level.TorqueLevel`
  (the torque sensors' noise, and so ``r``'s, is a fraction of the torque);
* ``"any(sigma,r)"`` (any leaves): fires when one of its leaves fires.

Every detector reads the same component matrix of a run, ``|sigma|``,
``|r_1| .. |r_n|``, ``|r_total,1| .. |r_total,n|``, ``|r_1| / L_1 .. |r_n| / L_n``
(:func:`component_matrix`),
and fires while its statistic ``z = max_c |x_c| / eps_c`` over its
components exceeds 1. Scaling every ``eps_c`` by ``s`` moves it along its ROC
curve: it fires at scale ``s`` where ``z > s``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

__all__ = ["Detector", "parse_detector"]

#: The leaf detectors: the monitors' signal names.
LEAVES = ("sigma", "r", "r_total", "r_scaled")
#: Leaves that carry a momentum residual (isolation and identification read them).
MOMENTUM_LEAVES = ("r", "r_total", "r_scaled")
#: The logged momentum residual each momentum leaf reads (identification: ``F = (J^T)^+ r``).
RESIDUAL_OF = {"r": "r", "r_total": "r_total", "r_scaled": "r"}
#: The signal of the torque level ``L`` (:class:`~elasticjoint.monitors.torque_level.TorqueLevel`).
LEVEL_SIGNAL = "tau_level"


@dataclass(frozen=True)
class Detector:
    """A detector: a leaf or an any-of rule over leaves.

    Attributes:
        name: as given (``"sigma"``, ``"any(sigma,r)"``).
        leaves: its leaves, in order.
    """

    name: str
    leaves: tuple[str, ...]

    def components(self, n: int) -> np.ndarray:
        """Indices of its components in :func:`component_matrix`'s columns, for ``n`` joints."""
        idx: list[int] = []
        for leaf in self.leaves:
            idx.extend(_leaf_columns(leaf, n))
        return np.asarray(idx, dtype=np.int64)

    @property
    def momentum_leaf(self) -> str | None:
        """The first momentum leaf (the residual that isolates and identifies), or None."""
        return next((leaf for leaf in self.leaves if leaf in MOMENTUM_LEAVES), None)

    def thresholds_entry(self, eps: np.ndarray, n: int) -> float | list[float] | dict[str, float | list[float]]:
        """The detector's thresholds as plain data: a number (sigma), a per-joint list, or per leaf."""
        per_leaf: dict[str, float | list[float]] = {}
        k = 0
        for leaf in self.leaves:
            m = len(_leaf_columns(leaf, n))
            vals = [float(x) for x in eps[k : k + m]]
            per_leaf[leaf] = vals[0] if leaf == "sigma" else vals
            k += m
        return per_leaf[self.leaves[0]] if len(self.leaves) == 1 else per_leaf


def _leaf_columns(leaf: str, n: int) -> list[int]:
    if leaf == "sigma":
        return [0]
    if leaf == "r":
        return list(range(1, 1 + n))
    if leaf == "r_total":
        return list(range(1 + n, 1 + 2 * n))
    return list(range(1 + 2 * n, 1 + 3 * n))


def parse_detector(name: str) -> Detector:
    """A detector from its name; ParameterError naming an unknown one."""
    if not isinstance(name, str):
        raise ParameterError("detector", name, "must be a name such as 'sigma', 'r', 'r_total', 'any(sigma,r)'")
    text = name.replace(" ", "")
    if text in LEAVES:
        return Detector(text, (text,))
    m = re.fullmatch(r"any\(([^()]*)\)", text)
    if m:
        leaves = tuple(x for x in m.group(1).split(",") if x)
        if len(leaves) >= 2 and all(x in LEAVES for x in leaves) and len(set(leaves)) == len(leaves):
            return Detector(text, leaves)
    raise ParameterError(
        "detector", name,
        f"unknown detector; known: {', '.join(LEAVES)} and any(...) of two or more of them, e.g. any(sigma,r)",
    )


def component_names(n: int) -> tuple[str, ...]:
    """The columns of :func:`component_matrix`: sigma, r_1..r_n, r_total_1..r_total_n, r_scaled_1..r_scaled_n."""
    return ("sigma", *(f"{leaf}_{j + 1}" for leaf in ("r", "r_total", "r_scaled") for j in range(n)))


def component_matrix(signals: Mapping[str, np.ndarray], n: int) -> np.ndarray:
    """``|sigma|, |r_1..n|, |r_total,1..n|, |r_1..n| / L_1..n`` of one run, (N, 1 + 3n)."""
    try:
        sigma, r, r_total, level = signals["sigma"], signals["r"], signals["r_total"], signals[LEVEL_SIGNAL]
    except KeyError as exc:
        raise ParameterError("signals", sorted(signals),
                             f"a campaign run must log sigma, r, r_total and {LEVEL_SIGNAL}") from exc
    out = np.empty((np.shape(sigma)[0], 1 + 3 * n))
    out[:, 0] = sigma
    out[:, 1 : 1 + n] = r
    out[:, 1 + n : 1 + 2 * n] = r_total
    np.abs(out, out=out)
    np.divide(out[:, 1 : 1 + n], level, out=out[:, 1 + 2 * n :])
    return out
