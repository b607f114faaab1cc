"""The plant integrators: fixed-step semi-implicit Euler, its momentum (symplectic) form, Störmer-Verlet.

One semi-implicit Euler step of length ``h`` on the state ``(q, dq, theta, dtheta)``::

    tau_J        = K_J (theta - q)                                    (eq. 1)
    q_ddot       = ABA(q, dq, tau_J + tau_ext [+ D_J (dtheta - dq) - tau_Fq(dq)])   (eq. 4)
    theta_ddot   = B^-1 (tau_m - tau_J - tau_F(dtheta) [- D_J (dtheta - dq)])        (eq. 5)
    dq     <- dq     + h q_ddot          velocities first ...
    dtheta <- dtheta + h theta_ddot
    q      <- q      + h dq              ... then positions with the new velocities
    theta  <- theta  + h dtheta

This is the map MuJoCo's ``Euler`` integrator applies (benchmarks/bench_mujoco.py
agrees with it to 4e-13 rad). It is symplectic only when the mass matrix is
constant. With a configuration-dependent ``M(q)`` the velocity update is not
symplectic, with or without gravity, and in fast free motion the energy
``E_J`` (eq. 8) drifts at a rate O(h): 0.03 J/s at h = 1e-4 s on the 3R
tumbling under gravity at about 1 rad/s, 0.007 J/s without gravity from
dq = (3, 2, -3) rad/s (tests/simulation/test_integrator.py); well under 0.01 W in the
report's controlled runs. :class:`SymplecticEuler`
(``integrator="symplectic"``) is the momentum-form symplectic Euler, with no
drift, at about three times the cost; :class:`StormerVerlet` is second order.

How a step is computed (the speed of every simulation rests on it): apart
from Pinocchio's ABA, everything in a step is linear in the state, the link
torque, ``q_ddot``, the held motor torque and a nonlinear motor friction
torque. So each integrator keeps a work vector ::

    z = [q, theta, dq, dtheta | tau | q_ddot | tau_m | f]        (f only with nonlinear friction)

where ``tau`` is the linear part of the link torque, ``K_J (theta - q) +
D_J (dtheta - dq) - D_q dq``, and one matrix ``P``, built once, that maps it to
the next state *and* its link torque::

    [x', tau'] = P z,        x = [q, theta, dq, dtheta]

A plant step is one ABA call written into the ``q_ddot`` slot and one
matrix-vector product into a second work vector (the two alternate). The
motor side reads the link torque from the ``tau`` slot (``-B^-1 tau``), never
``K_J theta`` and ``K_J q`` apart, so no large terms cancel. The result equals
the step written out operation by operation up to round-off (sums taken in
another order: about 1e-16 relative per step).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from ..model.friction import FrictionModel, NoFriction, ViscousFriction
from ..model.robot import ElasticRobot, State
from .protocols import PlantExternalTorque

__all__ = ["SemiImplicitEuler", "StormerVerlet", "SymplecticEuler", "INTEGRATORS"]



def _split_friction(model: FrictionModel, n: int) -> tuple[np.ndarray, FrictionModel | None]:
    """(viscous coefficient for the linear map, the model itself if it is not viscous, else None)."""
    if isinstance(model, NoFriction) or model.is_zero:
        return np.zeros(n), None
    if type(model) is ViscousFriction:
        return np.broadcast_to(model.coefficient, (n,)).astype(float), None
    return np.zeros(n), model


def _first(models: Sequence[FrictionModel | None]) -> FrictionModel | None:
    """The first variant's nonlinear model, or None when no variant has one."""
    return next((m for m in models if m is not None), None) if any(m is not None for m in models) else None


class _WorkVector:
    """The work vectors ``z`` of ``V`` variants, rows of one array, and named views of their slots.

    Layout of a row ``[q, theta, dq, dtheta | tau | (x_start) | q_ddot | tau_m | (f)]``:
    ``x_start`` (a copy of the state at the start of the step) only for
    :class:`StormerVerlet`, ``f`` only with a nonlinear motor friction model.
    A step matrix writes the leading slots ``[x, tau(, x_start)]`` (``target``).
    Upper-case names are the (V, .) views of every variant; lower-case names the
    1-D views of the first row (the kernels of a single run use them); the
    ``...T`` views are the (n, V) blocks Pinocchio's parallel algorithms read
    and write in place.
    """

    def __init__(self, V: int, n: int, nonlinear_motor_friction: bool, start_copy: bool = False) -> None:
        self.n = n
        self.i_tau = 4 * n
        self.i_start = 5 * n if start_copy else None
        self.i_ddq = (9 if start_copy else 5) * n
        self.i_tau_m = self.i_ddq + n
        self.i_f = self.i_tau_m + n if nonlinear_motor_friction else None
        width = self.i_tau_m + (2 if nonlinear_motor_friction else 1) * n
        self.Z = Z = np.zeros((V, width))
        self.X = Z[:, : 4 * n]
        self.Q, self.TH, self.DQ, self.DTH = Z[:, :n], Z[:, n : 2 * n], Z[:, 2 * n : 3 * n], Z[:, 3 * n : 4 * n]
        self.TAU = Z[:, self.i_tau : self.i_tau + n]
        self.DDQ = Z[:, self.i_ddq : self.i_ddq + n]
        self.TAU_M = Z[:, self.i_tau_m : self.i_tau_m + n]
        self.F = None if self.i_f is None else Z[:, self.i_f : self.i_f + n]
        self.STATE_AND_TORQUE = Z[:, : 5 * n]
        self.TARGET = Z[:, : self.i_ddq]
        self.QT, self.DQT, self.TAUT, self.DDQT = self.Q.T, self.DQ.T, self.TAU.T, self.DDQ.T
        z = Z[0]
        self.z, self.x = z, z[: 4 * n]
        self.q, self.theta, self.dq, self.dtheta = z[:n], z[n : 2 * n], z[2 * n : 3 * n], z[3 * n : 4 * n]
        self.tau = z[self.i_tau : self.i_tau + n]
        self.ddq = z[self.i_ddq : self.i_ddq + n]
        self.tau_m = z[self.i_tau_m : self.i_tau_m + n]
        self.f = None if self.i_f is None else z[self.i_f : self.i_f + n]
        self.state_and_torque = z[: 5 * n]
        self.target = z[: self.i_ddq]


class SemiImplicitEuler:
    """Fixed-step semi-implicit Euler for an :class:`ElasticRobot`.

    Args:
        robot: the robot.
        step: the plant step ``h`` [s], > 0.

    Attributes:
        buffer: ``[q, theta, dq, dtheta]`` (4n,), updated in place by :meth:`step`
            and :meth:`advance`.
        q, theta, dq, dtheta: views into ``buffer``.
    """

    #: Name for :func:`make_integrator` and ``simulate(integrator=...)``.
    name = "euler"
    #: Order of the global error.
    order = 1

    def __init__(
        self, robot: ElasticRobot | Sequence[ElasticRobot], step: float = 1e-4, *, threads: int | None = None
    ) -> None:
        h = float(step)
        if not np.isfinite(h) or h <= 0.0:
            raise ParameterError("plant_step", step, "must be a positive number of seconds")
        single = isinstance(robot, ElasticRobot)
        robots = [robot] if single else list(robot)
        if not robots or not all(isinstance(r, ElasticRobot) for r in robots):
            raise ParameterError("robot", robot, "must be an ElasticRobot or a non-empty sequence of them")
        model = robots[0].model
        for i, r in enumerate(robots):
            if r.model is not model and r.model != model:
                raise ParameterError(
                    "robot", i, "every variant must share one Pinocchio model (kinematics, inertias, gravity)"
                )
        self.robot = robots[0]
        self.robots = tuple(robots)
        self.V = V = len(robots)
        self.h = h
        n = self.robot.n
        self.n = n
        self._model = model
        self._data = model.createData()
        self.threads = 1 if threads is None else int(threads)
        self._pool = pin.ModelPool(model, max(self.threads, 1)) if V > 1 else None
        # per variant: the motor layer's linear maps and the nonlinear friction models
        split_motor = [_split_friction(r.motor_friction, n) for r in robots]
        split_link = [_split_friction(r.link_friction, n) for r in robots]
        self._motor_nonlinear_v = [m for _, m in split_motor]
        self._link_nonlinear_v = [m for _, m in split_link]
        self._motor_nonlinear = _first(self._motor_nonlinear_v)
        self._link_nonlinear = _first(self._link_nonlinear_v)
        self._motor_viscous_v = np.stack([c for c, _ in split_motor])
        self._link_viscous_v = np.stack([c for c, _ in split_link])
        self._motor_viscous, self._link_viscous = self._motor_viscous_v[0], self._link_viscous_v[0]
        nonlinear_motor = self._motor_nonlinear is not None
        self._work = [_WorkVector(V, n, nonlinear_motor, start_copy=self.order == 2) for _ in range(2)]
        w = self._work[0]
        self._width = w.Z.shape[1]
        self._inv_b_v = np.stack([1.0 / r.motor_inertia for r in robots])
        self._inv_b = self._inv_b_v[0]
        self._elastic_scale = np.ones(V)
        maps = [self._linear_maps(r, mv, lv) for r, mv, lv in zip(robots, self._motor_viscous_v, self._link_viscous_v, strict=True)]
        self._stiffness_maps = np.stack([m[0] for m in maps])  # (V, n, 2n)
        self._L_v = np.stack([m[1] for m in maps])  # (V, n, 4n)
        self._A_v = [m[2] for m in maps]
        self._stiffness_map, self._L, self._motor_acceleration = maps[0]
        matrices = [self._step_matrices(self._L_v[v], self._A_v[v]) for v in range(V)]
        self._P_v = [m[0] for m in matrices]
        self._P = self._P_v[0]
        self._P_drift_v = [m[1] for m in matrices]
        self._P_drift = self._P_drift_v[0]
        self._shared = all(np.array_equal(P, self._P) for P in self._P_v) and all(
            np.array_equal(P, self._P_drift) for P in self._P_drift_v if P is not None
        )
        self._PT = np.ascontiguousarray(self._P.T)
        self._Pb = None if self._shared else np.stack(self._P_v)
        if self._P_drift is not None:
            self._P_driftT = np.ascontiguousarray(self._P_drift.T)
            self._P_drift_b = None if self._shared else np.stack(self._P_drift_v)
        #: ``[q, theta, dq, dtheta]`` per variant (V, 4n), updated in place by :meth:`advance`.
        self.states = w.X
        self.Q, self.TH, self.DQ, self.DTH = w.Q, w.TH, w.DQ, w.DTH
        self._single = single
        if single:  # one robot: (4n,) and (n,) views, as a single run uses them
            self.buffer = w.X[0]
            self.q, self.theta, self.dq, self.dtheta = w.Q[0], w.TH[0], w.DQ[0], w.DTH[0]
        else:
            self.buffer = w.X
            self.q, self.theta, self.dq, self.dtheta = w.Q, w.TH, w.DQ, w.DTH
        self._pos = w.X[0, : 2 * n]
        self._tau_in = np.zeros(n)
        self._tau_in_v = np.zeros((V, n))

    def set_elastic_scale(self, scale: float | np.ndarray) -> None:
        """Scale each variant's elastic torque, ``K_J (theta - q) s``, from now on (1: the plant as it is).

        A disturbance inside the plant, as the report's own model injected its
        torque-sensor noise (:class:`~elasticjoint.simulation.sensors.OriginalModelNoise`):
        the scaled torque drives both the link and the motor. The step matrices
        are rebuilt; a scale held over many steps costs nothing per step.
        """
        s = np.broadcast_to(np.asarray(scale, dtype=float), (self.V,))
        if not np.all(np.isfinite(s)):
            raise ParameterError("scale", scale, "must be finite")
        if np.array_equal(s, self._elastic_scale):
            return
        self._elastic_scale = s.copy()
        maps = [
            self._linear_maps(r, mv, lv, float(sv))
            for r, mv, lv, sv in zip(self.robots, self._motor_viscous_v, self._link_viscous_v, s, strict=True)
        ]
        self._stiffness_maps[...] = np.stack([m[0] for m in maps])
        self._L_v[...] = np.stack([m[1] for m in maps])
        self._stiffness_map[...] = maps[0][0]
        self._L[...] = maps[0][1]
        matrices = [self._step_matrices(self._L_v[v], self._A_v[v]) for v in range(self.V)]
        for v, (P, drift) in enumerate(matrices):
            self._P_v[v][...] = P
            if drift is not None:
                self._P_drift_v[v][...] = drift
        self._shared = self._shared and bool(np.all(s == s[0]))
        self._PT[...] = self._P.T
        if not self._shared:
            self._Pb = np.stack(self._P_v)
        if self._P_drift is not None:
            self._P_driftT[...] = self._P_drift.T
            if not self._shared:
                self._P_drift_b = np.stack(self._P_drift_v)

    def _linear_maps(
        self, robot: ElasticRobot, motor_viscous: np.ndarray, link_viscous: np.ndarray, scale: float = 1.0
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(``tau_J`` map (n, 2n), link torque map ``L`` (n, 4n), motor acceleration ``A`` (n, width))."""
        n, w = self.n, self._work[0]
        K = robot.joint_stiffness * scale
        # tau_J = K (theta - q) as one product with the position half of the buffer
        stiffness_map = np.hstack([-np.diag(K), np.diag(K)])
        damping = robot.joint_damping
        # link torque, linear part: tau = L x
        L = np.hstack([np.diag(-K), np.diag(K), np.diag(-(damping + link_viscous)), np.diag(damping)])
        # motor acceleration: B theta_ddot = tau_m - K (theta - q) - D_J (dtheta - dq) - D_v dtheta - f
        #                                  = tau_m - tau - D_q dq - D_v dtheta - f,   theta_ddot = A z
        A = np.zeros((n, self._width))
        Bi = np.diag(1.0 / robot.motor_inertia)
        A[:, w.i_tau : w.i_tau + n] = -Bi
        A[:, 2 * n : 3 * n] = -Bi * link_viscous
        A[:, 3 * n : 4 * n] = -Bi * motor_viscous
        A[:, w.i_tau_m : w.i_tau_m + n] = Bi
        if w.i_f is not None:
            A[:, w.i_f : w.i_f + n] = -Bi
        return stiffness_map, L, A

    def _select(self, offset: int) -> np.ndarray:
        """The (n, width) matrix that picks the n entries of ``z`` from ``offset`` on."""
        n = self.n
        m = np.zeros((n, self._width))
        m[:, offset : offset + n] = np.eye(n)
        return m

    @staticmethod
    def _with_torque_rows(X: np.ndarray, L: np.ndarray) -> np.ndarray:
        """``[X; L X]``: a map to the next state, extended with the next state's link torque."""
        return np.ascontiguousarray(np.vstack([X, L @ X]))

    def _step_matrices(self, L: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(the step matrix ``P``, None): one variant's map ``[x', tau'] = P z``."""
        n, h = self.n, self.h
        Q, T, V, W = (self._select(b * n) for b in range(4))
        D = self._select(self._work[0].i_ddq)
        X = np.vstack(
            [
                Q + h * V + h * h * D,  # q' = q + h dq'
                T + h * W + h * h * A,  # theta' = theta + h dtheta'
                V + h * D,  # dq' = dq + h q_ddot
                W + h * A,  # dtheta' = dtheta + h theta_ddot
            ]
        )
        return self._with_torque_rows(X, L), None

    # ---------------------------------------------------------------- state
    def set_state(self, state: State | Sequence[State]) -> None:
        """Copy ``state`` (one per variant for a batch) into the buffer."""
        states = [state] if isinstance(state, State) else list(state)
        if len(states) != self.V:
            raise ParameterError("state", f"{len(states)} states", f"must give one state per variant ({self.V})")
        for v, s in enumerate(states):
            self.Q[v], self.DQ[v], self.TH[v], self.DTH[v] = s.q, s.dq, s.theta, s.dtheta

    def get_state(self) -> State:
        """A copy of the current state (of the first variant)."""
        w = self._work[0]
        return State(w.q.copy(), w.dq.copy(), w.theta.copy(), w.dtheta.copy())

    def joint_torque(self) -> np.ndarray:
        """``tau_J = K_J (theta - q)`` at the current state (new array) [Nm]: (n,) for one robot, else (V, n)."""
        if self.V == 1:
            tau = self._stiffness_map.dot(self._pos)
            return tau if self._single else tau[None, :]
        return np.matmul(self._stiffness_maps, self._work[0].X[:, : 2 * self.n, None])[:, :, 0]

    # ----------------------------------------------------------------- step
    def step(self, tau_m: np.ndarray, tau_ext: np.ndarray | None = None) -> None:
        """Advance the buffer by one plant step with motor torque ``tau_m`` [Nm].

        Args:
            tau_m: motor torque over the step, (n,) (or (V, n) for a batch).
            tau_ext: external joint torque over the step, the shape of ``tau_m``, or None for zero.
        """
        if tau_ext is None:
            self.advance(tau_m, 1)
        else:
            self.advance(tau_m, 1, lambda t, q, dq: tau_ext)

    def _start(self, tau_m: np.ndarray) -> None:
        """Hold ``tau_m`` in both work vectors; the link torque of the current state."""
        w0, w1 = self._work
        if self.V == 1:
            w0.tau_m[:] = tau_m
            w1.tau_m[:] = tau_m
            self._L.dot(w0.x, out=w0.tau)
        else:
            w0.TAU_M[...] = tau_m
            w1.TAU_M[...] = tau_m
            np.matmul(self._L_v, w0.X[:, :, None], out=w0.TAU[:, :, None])

    def advance(
        self,
        tau_m: np.ndarray,
        substeps: int,
        external: PlantExternalTorque | None = None,
        t0: float = 0.0,
    ) -> None:
        """Advance by ``substeps`` plant steps with ``tau_m`` [Nm] held constant (zero-order hold).

        Args:
            tau_m: motor torque over the steps, (n,) (a batch: (V, n), or (n,) for every variant).
            substeps: number of plant steps.
            external: None, or ``external(t, q, dq) -> tau_ext`` [Nm], evaluated before
                step ``i`` at ``t = t0 + i * h`` with the link position and velocity of that step
                (a batch passes and expects (V, n) arrays).
            t0: time of the current state [s].
        """
        self._start(tau_m)
        if self.V > 1:
            self._advance_batch(substeps, external, t0)
        elif self._motor_nonlinear is not None or self._link_nonlinear is not None:
            self._advance_general(substeps, self._row_external(external), t0)
        elif external is None:
            self._advance_plain(substeps)
        else:
            self._advance_external(substeps, self._row_external(external), t0)

    def _row_external(self, external: PlantExternalTorque | None) -> PlantExternalTorque | None:
        """A batch's ``(t, Q) -> (1, n)`` torque as the single run's ``(t, q) -> (n,)``."""
        if external is None or self._single:
            return external
        return lambda t, q, dq: external(t, q[None, :], dq[None, :])[0]

    def _advance_plain(self, substeps: int) -> None:
        """The common case: ABA into the work vector, one product into the other one."""
        aba, model, data, P = pin.aba, self._model, self._data, self._P
        w0, w1 = self._work
        z0, q0, dq0, tau0, ddq0, out0 = w0.z, w0.q, w0.dq, w0.tau, w0.ddq, w0.target
        z1, q1, dq1, tau1, ddq1, out1 = w1.z, w1.q, w1.dq, w1.tau, w1.ddq, w1.target
        for _ in range(substeps >> 1):
            ddq0[:] = aba(model, data, q0, dq0, tau0)
            P.dot(z0, out=out1)
            ddq1[:] = aba(model, data, q1, dq1, tau1)
            P.dot(z1, out=out0)
        if substeps & 1:
            ddq0[:] = aba(model, data, q0, dq0, tau0)
            P.dot(z0, out=out1)
            out0[:] = out1

    def _advance_external(self, substeps: int, external: PlantExternalTorque, t0: float) -> None:
        """:meth:`_advance_plain` with an external torque added to the link torque of every step."""
        aba, model, data, P, h, add = pin.aba, self._model, self._data, self._P, self.h, np.add
        tau_in = self._tau_in
        w0, w1 = self._work
        z0, q0, dq0, tau0, ddq0, out0 = w0.z, w0.q, w0.dq, w0.tau, w0.ddq, w0.target
        z1, q1, dq1, tau1, ddq1, out1 = w1.z, w1.q, w1.dq, w1.tau, w1.ddq, w1.target
        for i in range(0, substeps - 1, 2):
            add(tau0, external(t0 + i * h, q0, dq0), out=tau_in)
            ddq0[:] = aba(model, data, q0, dq0, tau_in)
            P.dot(z0, out=out1)
            add(tau1, external(t0 + (i + 1) * h, q1, dq1), out=tau_in)
            ddq1[:] = aba(model, data, q1, dq1, tau_in)
            P.dot(z1, out=out0)
        if substeps & 1:
            add(tau0, external(t0 + (substeps - 1) * h, q0, dq0), out=tau_in)
            ddq0[:] = aba(model, data, q0, dq0, tau_in)
            P.dot(z0, out=out1)
            out0[:] = out1

    # ------------------------------------------------------------ batches
    def _product(self, P: np.ndarray, PT: np.ndarray, Pb: np.ndarray | None, src: np.ndarray, dst: np.ndarray) -> None:
        """``dst[v] = P_v src[v]`` for every variant: one product when the variants share ``P``."""
        if Pb is None:
            np.matmul(src, PT, out=dst)
        else:
            np.matmul(Pb, src[:, :, None], out=dst[:, :, None])

    def _batch_link_torque(self, w: _WorkVector, external: PlantExternalTorque | None, t: float) -> np.ndarray:
        """The (V, n) link torques ABA receives: linear part, plus external, minus nonlinear link friction;
        nonlinear motor friction written into the ``f`` slots."""
        link = w.TAU
        if external is not None or self._link_nonlinear is not None:
            link = self._tau_in_v
            if external is not None:
                np.add(w.TAU, external(t, w.Q, w.DQ), out=link)
            else:
                link[...] = w.TAU
            for v, f in enumerate(self._link_nonlinear_v):
                if f is not None:
                    link[v] -= f.torque(w.DQ[v])
        if self._motor_nonlinear is not None:
            for v, f in enumerate(self._motor_nonlinear_v):
                w.F[v] = 0.0 if f is None else f.torque(w.DTH[v])
        return link

    def _batch_aba(self, w: _WorkVector, link_torque: np.ndarray) -> None:
        """``q_ddot`` of every variant by Pinocchio's parallel ABA, written into the work vectors."""
        pin.abaInParallel(self.threads, self._pool, w.QT, w.DQT, link_torque.T, w.DDQT)

    def _advance_batch(self, substeps: int, external: PlantExternalTorque | None, t0: float) -> None:
        """Every variant at once: the parallel ABA, then one product for all work vectors."""
        h, P, PT, Pb = self.h, self._P, self._PT, self._Pb
        w0, w1 = self._work
        for i in range(substeps):
            w, other = (w0, w1) if i & 1 == 0 else (w1, w0)
            self._batch_aba(w, self._batch_link_torque(w, external, t0 + i * h))
            self._product(P, PT, Pb, w.Z, other.TARGET)
        if substeps & 1:
            w0.TARGET[...] = w1.TARGET

    def _link_torque(self, w: _WorkVector, external: PlantExternalTorque | None, t: float) -> np.ndarray:
        """The link torque ABA receives: the linear part, plus external, minus nonlinear link friction."""
        if external is None and self._link_nonlinear is None:
            return w.tau
        tau_in = self._tau_in
        if external is not None:
            np.add(w.tau, external(t, w.q, w.dq), out=tau_in)
        else:
            tau_in[:] = w.tau
        if self._link_nonlinear is not None:
            tau_in -= self._link_nonlinear.torque(w.dq)
        return tau_in

    def _advance_general(self, substeps: int, external: PlantExternalTorque | None, t0: float) -> None:
        """Any friction model: the same step, with the nonlinear terms evaluated in Python."""
        aba, model, data, P, h = pin.aba, self._model, self._data, self._P, self.h
        motor_f = self._motor_nonlinear
        work = self._work
        for i in range(substeps):
            w, other = work[i & 1], work[(i + 1) & 1]
            link_torque = self._link_torque(w, external, t0 + i * h)
            if motor_f is not None:
                w.f[:] = motor_f.torque(w.dtheta)
            w.ddq[:] = aba(model, data, w.q, w.dq, link_torque)
            P.dot(w.z, out=other.target)
        if substeps & 1:
            work[0].target[:] = work[1].target


class StormerVerlet(SemiImplicitEuler):
    """Störmer-Verlet in position form (drift-kick-drift, leapfrog): second order, one ABA per step.

    One step of length ``h`` from ``(x, v)`` at ``t``, with ``a(x, v, t)`` the
    accelerations of eqs. 4-5::

        x_mid = x + h/2 v                          drift to the midpoint
        v_mid = v + h/2 a_prev                     predicted midpoint velocity
        a_mid = a(x_mid, v_mid, t + h/2)           one ABA
        v'    = v + h a_mid                        kick
        x'    = x_mid + h/2 v' = x + h v + h^2/2 a_mid

    With forces that depend on positions and time only this is the symplectic
    leapfrog, error O(h^2). The forcing is evaluated at the middle of the
    step, so a contact force that starts or stops at a step boundary (the
    report's contacts switch at whole control periods) contributes its exact
    impulse and a force ramp is integrated to second order. The
    velocity-dependent terms (Coriolis, friction, damping) see the predicted
    ``v_mid``: ``a_prev`` is the previous step's ``a_mid``, so its error is
    O(h^2) and the method stays second order (the motor side, linear, uses
    its exact acceleration at ``t``). The drift and the kick are one matrix
    product each; the midpoint vector also carries a copy of ``x``.
    """

    name = "verlet"
    order = 2

    def _step_matrices(self, L: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(the kick matrix, the drift matrix) of one variant."""
        n, h = self.n, self.h
        w = self._work[0]
        Q, T, V, W = (self._select(b * n) for b in range(4))
        D = self._select(w.i_ddq)
        S = [self._select(w.i_start + b * n) for b in range(4)]  # the copy of x
        # drift: x_mid, predicted v_mid, their link torque, and a copy of x
        x_mid = np.vstack([Q + 0.5 * h * V, T + 0.5 * h * W, V + 0.5 * h * D, W + 0.5 * h * A])
        drift = np.ascontiguousarray(np.vstack([x_mid, L @ x_mid, Q, T, V, W]))
        # kick and drift from the midpoint vector: x' = x + h v + h^2/2 a_mid, v' = v + h a_mid
        x_new = np.vstack(
            [
                S[0] + h * S[2] + 0.5 * h * h * D,
                S[1] + h * S[3] + 0.5 * h * h * A,
                S[2] + h * D,
                S[3] + h * A,
            ]
        )
        return self._with_torque_rows(x_new, L), drift

    @property
    def _P_kick(self) -> np.ndarray:
        return self._P

    def advance(
        self,
        tau_m: np.ndarray,
        substeps: int,
        external: PlantExternalTorque | None = None,
        t0: float = 0.0,
    ) -> None:
        """Advance by ``substeps`` Verlet steps with ``tau_m`` held (arguments of
        :meth:`SemiImplicitEuler.advance`; ``external`` is evaluated at the step midpoints
        ``t0 + (i + 1/2) h``)."""
        self._start(tau_m)
        if self.V > 1:
            self._advance_verlet_batch(substeps, external, t0)
            return
        external = self._row_external(external)
        aba, model, data, h = pin.aba, self._model, self._data, self.h
        drift, kick = self._P_drift, self._P
        motor_f = self._motor_nonlinear
        w, mid = self._work
        for i in range(substeps):
            drift.dot(w.z, out=mid.target)  # x_mid, v_mid, tau_mid, copy of x
            link_torque = self._link_torque(mid, external, t0 + (i + 0.5) * h)
            if motor_f is not None:
                mid.f[:] = motor_f.torque(mid.dtheta)
            mid.ddq[:] = aba(model, data, mid.q, mid.dq, link_torque)
            kick.dot(mid.z, out=w.state_and_torque)  # x', v', tau(x')
            w.ddq[:] = mid.ddq  # a_prev of the next step
            if motor_f is not None:  # and the motor friction the next drift predicts with
                w.f[:] = mid.f

    def _advance_verlet_batch(self, substeps: int, external: PlantExternalTorque | None, t0: float) -> None:
        h = self.h
        w, mid = self._work
        for i in range(substeps):
            self._product(self._P_drift, self._P_driftT, self._P_drift_b, w.Z, mid.TARGET)
            self._batch_aba(mid, self._batch_link_torque(mid, external, t0 + (i + 0.5) * h))
            self._product(self._P, self._PT, self._Pb, mid.Z, w.STATE_AND_TORQUE)
            w.DDQ[...] = mid.DDQ
            if w.F is not None:
                w.F[...] = mid.F


class SymplecticEuler(SemiImplicitEuler):
    """Symplectic Euler in momentum form: no secular energy drift when ``M`` depends on ``q``.

    :class:`SemiImplicitEuler` updates the link *velocity* with the acceleration
    of the old state. That map is symplectic only for a constant mass matrix:
    with ``M(q)`` (and gravity to drive the configuration) its energy error
    drifts at a rate O(h) (MuJoCo's ``Euler`` is the same map). This integrator
    is the symplectic Euler of the Hamiltonian system instead, on the link
    momentum ``p = M(q) dq`` (``dp/dt = tau - g + C^T dq``)::

        v*      = 2 dq_k - dq_(k-1)                           predicted new velocity
        f       = tau_link + tau_ext + C(q_k, v*)^T v*        (Pinocchio's Coriolis matrix)
        dq_k+1  = M(q_k)^-1 (p_k + h (f - g(q_k)))  = h ABA(q_k, 0, p_k / h + f)
        p_k+1   = p_k + h (f - g(q_k))
        theta_dot, q, theta as in :class:`SemiImplicitEuler` (velocities first)

    The exact symplectic Euler solves ``f`` at the new velocity; the linear
    predictor ``v*`` is O(h^2) from it, which leaves an O(h^3) defect per step:
    in free motion the energy stays in an O(h) band with no drift measurable
    over 20 s (tests/simulation/test_integrator.py). It costs about three times a
    :class:`SemiImplicitEuler` step (Coriolis matrix and gravity besides ABA,
    and its update is not fused into one matrix product).
    """

    name = "symplectic"
    order = 1

    def __init__(
        self, robot: ElasticRobot | Sequence[ElasticRobot], step: float = 1e-4, *, threads: int | None = None
    ) -> None:
        super().__init__(robot, step, threads=threads)
        V, n = self.V, self.n
        self._P_mom = np.zeros((V, n))
        self._V_prev = np.zeros((V, n))
        self._p, self._v_prev = self._P_mom[0], self._V_prev[0]
        self._zero = np.zeros(n)
        self._h_inv_b_v = self.h * self._inv_b_v
        self._h_inv_b = self._h_inv_b_v[0]

    def set_state(self, state: State | Sequence[State]) -> None:
        """Copy ``state`` into the buffer; the momentum ``p = M(q) dq`` from Pinocchio's CRBA."""
        super().set_state(state)
        states = [state] if isinstance(state, State) else list(state)
        for v, s in enumerate(states):
            self._P_mom[v] = self.robot.mass_matrix(s.q) @ s.dq
            self._V_prev[v] = s.dq

    def advance(
        self,
        tau_m: np.ndarray,
        substeps: int,
        external: PlantExternalTorque | None = None,
        t0: float = 0.0,
    ) -> None:
        """Advance by ``substeps`` steps with ``tau_m`` held (arguments of :meth:`SemiImplicitEuler.advance`)."""
        if self.V > 1:
            self._advance_symplectic_batch(tau_m, substeps, external, t0)
            return
        external = self._row_external(external)
        tau_m = np.asarray(tau_m).reshape(self.n)
        aba, coriolis, gravity = pin.aba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        model, data, h = self._model, self._data, self.h
        w = self._work[0]
        q, dq, dtheta, x = w.q, w.dq, w.dtheta, w.x
        p, v_prev, zero, inv_h = self._p, self._v_prev, self._zero, 1.0 / h
        motor_f = self._motor_nonlinear
        h_inv_b, link_visc, motor_visc = self._h_inv_b, self._link_viscous, self._motor_viscous
        v_star, f, aba_in, motor = (np.empty(self.n) for _ in range(4))
        for i in range(substeps):
            self._L.dot(x, out=w.tau)
            link = self._link_torque(w, external, t0 + i * h)
            np.subtract(dq + dq, v_prev, out=v_star)
            np.add(link, v_star.dot(coriolis(model, data, q, v_star)), out=f)  # + C(q, v*)^T v*
            np.multiply(p, inv_h, out=aba_in)
            aba_in += f
            v_prev[:] = dq
            np.multiply(aba(model, data, q, zero, aba_in), h, out=dq)
            f -= gravity(model, data, q)
            f *= h
            p += f
            np.subtract(tau_m, w.tau, out=motor)
            motor -= link_visc * v_prev
            motor -= motor_visc * dtheta
            if motor_f is not None:
                motor -= motor_f.torque(dtheta)
            motor *= h_inv_b
            dtheta += motor
            x[: 2 * self.n] += h * x[2 * self.n :]

    def _advance_symplectic_batch(
        self, tau_m: np.ndarray, substeps: int, external: PlantExternalTorque | None, t0: float
    ) -> None:
        """The same step for every variant: Pinocchio's calls variant by variant, the rest on (V, n)."""
        aba, coriolis, gravity = pin.aba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        model, data, h, V, n = self._model, self._data, self.h, self.V, self.n
        w = self._work[0]
        Q, DQ, DTH, X = w.Q, w.DQ, w.DTH, w.X
        P, V_prev, zero, inv_h = self._P_mom, self._V_prev, self._zero, 1.0 / h
        tau_m = np.broadcast_to(np.asarray(tau_m, dtype=float), (V, n))
        link_visc, motor_visc, h_inv_b = self._link_viscous_v, self._motor_viscous_v, self._h_inv_b_v
        v_star, f, aba_in, motor = (np.empty((V, n)) for _ in range(4))
        for i in range(substeps):
            np.matmul(self._L_v, X[:, :, None], out=w.TAU[:, :, None])
            link = self._batch_link_torque(w, external, t0 + i * h)
            np.subtract(DQ + DQ, V_prev, out=v_star)
            for v in range(V):
                np.add(link[v], v_star[v].dot(coriolis(model, data, Q[v], v_star[v])), out=f[v])
            np.multiply(P, inv_h, out=aba_in)
            aba_in += f
            V_prev[...] = DQ
            for v in range(V):
                np.multiply(aba(model, data, Q[v], zero, aba_in[v]), h, out=DQ[v])
                f[v] -= gravity(model, data, Q[v])
            f *= h
            P += f
            np.subtract(tau_m, w.TAU, out=motor)
            motor -= link_visc * V_prev
            motor -= motor_visc * DTH
            if w.F is not None:
                motor -= w.F
            motor *= h_inv_b
            DTH += motor
            X[:, : 2 * n] += h * X[:, 2 * n :]


#: The integrators by name (``simulate(..., integrator=NAME)``).
INTEGRATORS: dict[str, type[SemiImplicitEuler]] = {
    SemiImplicitEuler.name: SemiImplicitEuler,
    StormerVerlet.name: StormerVerlet,
    SymplecticEuler.name: SymplecticEuler,
}


def make_integrator(
    name: str, robot: ElasticRobot | Sequence[ElasticRobot], step: float, *, threads: int | None = None
) -> SemiImplicitEuler:
    """The integrator called ``name`` (see :data:`INTEGRATORS`) for ``robot`` (or one robot per
    variant of a batch) and plant step ``step``."""
    cls = INTEGRATORS.get(name) if isinstance(name, str) else None
    if cls is None:
        raise ParameterError("integrator", name, f"must be one of {sorted(INTEGRATORS)}")
    return cls(robot, step, threads=threads)
