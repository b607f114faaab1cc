"""The simulation loop's monitor stage: every variant's monitors updated once per control sample.

Monitors whose class can ``stack`` several of its objects into one batch
update (the energy and momentum residuals, the torque level) are updated
together over the variants of a batch; any other monitor is updated variant
by variant with its own row. After the run every monitor is left in the
state a run of its own leaves it in.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..measurement import Measurement

__all__ = ["MonitorStage"]


class MonitorStage:
    """The monitors of ``V`` variants: stacked into batch updates where their class allows it.

    One variant: each monitor's ``update`` is called with the (n,) measurement.
    A batch: the monitors (of any variant, at any position of its list) that
    share a ``batch_group()`` and a Pinocchio model are replaced, for the run,
    by their class's ``stack(monitors)``, one update on the rows of their
    variants; afterwards every original monitor gets the state it would have
    after a run of its own (``restore``). Any other monitor is updated
    variant by variant with its own row.
    """

    def __init__(self, monitor_lists: Sequence[Sequence[Any]], N: int) -> None:
        self.lists = [list(ms) for ms in monitor_lists]
        self.V = len(self.lists)
        self.N = N
        self.rows: dict[tuple[int, int], list[Any]] = {}
        #: per stack: [stacked monitor, variants of its rows (array), its members (v, j), log (N, rows[, k])]
        self.stacks: list[list[Any]] = []
        self.where: dict[tuple[int, int], tuple[int, int]] = {}  # (v, j) -> (stack, row)
        self.generic: list[tuple[int, int, Any]] = []
        for ms in self.lists:
            for m in ms:
                reset = getattr(m, "reset", None)
                if callable(reset):
                    reset()
        if self.V == 1:
            self.single = [(m.update, self.rows.setdefault((0, j), []).append) for j, m in enumerate(self.lists[0])]
            return
        groups: list[tuple[Any, Any, list[tuple[int, int]]]] = []  # (group key, model, members)
        for v, ms in enumerate(self.lists):
            for j, m in enumerate(ms):
                if not (callable(getattr(type(m), "stack", None)) and callable(getattr(m, "batch_group", None))):
                    self.generic.append((v, j, m))
                    self.rows[v, j] = []
                    continue
                key, model = m.batch_group(), getattr(getattr(m, "robot", None), "model", None)
                for gkey, gmodel, members in groups:
                    if gkey == key and (gmodel is model or gmodel == model):
                        members.append((v, j))
                        break
                else:
                    groups.append((key, model, [(v, j)]))
        for _, _, members in groups:
            monitors = [self.lists[v][j] for v, j in members]
            variants = np.array([v for v, _ in members])
            every = variants.size == self.V and bool(np.all(variants == np.arange(self.V)))
            self.stacks.append([type(monitors[0]).stack(monitors), None if every else variants, members, None])
            for row, vj in enumerate(members):
                self.where[vj] = (len(self.stacks) - 1, row)

    def update(self, k: int, t: float, meas: Measurement, tau_prev: np.ndarray) -> None:
        if self.V == 1:
            for update, append in self.single:
                append(update(t, meas, tau_prev))
            return
        for stack in self.stacks:
            stacked, r, _, log = stack
            if r is None:
                out = stacked.update(t, meas, tau_prev)
            else:
                sub = Measurement(t, meas.q[r], meas.dq[r], meas.theta[r], meas.dtheta[r], meas.tau_J[r])
                out = stacked.update(t, sub, tau_prev[r])
            if log is None:
                log = stack[3] = np.empty((self.N, *np.shape(out)))
            log[k] = out
        rows: dict[int, tuple[Measurement, np.ndarray]] = {}
        for v, j, m in self.generic:
            if v not in rows:
                rows[v] = (meas.row(v), tau_prev[v].copy())
            self.rows[v, j].append(m.update(t, *rows[v]))

    def take(self, v: int, rows: int) -> dict[str, np.ndarray]:
        """Variant ``v``'s signals over the first ``rows`` rows logged since the last take, by name;
        the rows of the monitors updated one by one are handed over (and forgotten here)."""
        out = {}
        for j, m in enumerate(self.lists[v]):
            if (v, j) in self.rows:
                arr = np.asarray(self.rows[v, j], dtype=float)
                # a single run appends through a bound method: the fresh list gets it rebound
                self.rows[v, j] = self._fresh(j) if self.V == 1 else []
            else:
                i, row = self.where[v, j]
                arr = np.array(self.stacks[i][3][:rows, row])
            arr.setflags(write=False)
            out[m.name] = arr
        return out

    def _fresh(self, j: int) -> list[Any]:
        """A new row list for monitor ``j`` of a single run, rebinding its update's append."""
        rows: list[Any] = []
        update, _ = self.single[j]
        self.single[j] = (update, rows.append)
        return rows

    def finish(self) -> None:
        """Leave every original monitor in the state a run of its own leaves it in."""
        for stacked, _, members, _ in self.stacks:
            for row, (v, j) in enumerate(members):
                self.lists[v][j].restore(stacked.snapshot(row=row))
