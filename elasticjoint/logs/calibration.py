"""Calibrating the monitor's model from a collision-free log: link friction, payload, inertial parameters.

On a real robot the URDF's inertial parameters are CAD guesses and it has no
friction at all; a momentum residual built on it reads every model error as an
external torque. From a collision-free stretch of a log (``q``, ``dq``,
``tau_J``) this module identifies, by least squares on the link-side balance
``tau_J = Y(q, q', q'') pi + tau_F(q')``:

* link friction per joint that moves, ``tau_F = F_c tanh(q' / v_s) + F_v q'``
  (Coulomb + viscous, ``F_c, F_v >= 0``: the model of
  :class:`~elasticjoint.model.friction.CoulombViscousFriction`);
* a payload, a point mass ``m >= 0`` at ``c`` in the flange frame (the last
  body's own parameters then stay the URDF's: the payload is what differs);
* the inertial parameters ``pi`` of every body (10 per body, Pinocchio's
  ``computeJointTorqueRegressor`` gives ``Y``), written in log-Cholesky
  coordinates (``pin.LogCholeskyParameters``: every value is a physically
  consistent body, positive mass, positive-definite pseudo-inertia, hence the
  triangle inequalities) and pulled towards the URDF's by a prior of weight
  ``prior_weight`` per sample and coordinate. Directions the motion does not
  excite stay where the URDF put them; the fit moves only what the data
  demand. The result is checked again (:func:`physical_consistency`).

Accelerations come from the velocities: a zero-phase Butterworth low-pass
(``cutoff``, order 4, :func:`scipy.signal.filtfilt`) on ``q``, ``q'`` and
``tau_J`` alike, then a central difference of the filtered ``q'`` on the
actual sample times, inside each log segment, with ``edge`` seconds dropped at
both ends of a segment (filter start-up), and every ``decimate``-th sample
kept. The least-squares problem is reduced to its normal equations (a few
dozen rows whatever the log's length) before the nonlinear solve
(:func:`scipy.optimize.least_squares`, bounds for ``F_c, F_v, m``).

:meth:`ModelCalibration.apply` gives the calibrated robot; :meth:`ModelCalibration.write_sidecar`
writes a sidecar TOML that :func:`~elasticjoint.model.loading.load_robot` reads back
to the same model, with the fit's RMS residual per joint in ``[calibration]``.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares
from scipy.signal import butter, filtfilt

from ..errors import CalibrationError, ParameterError
from ..model.friction import CoulombViscousFriction, NoFriction, ViscousFriction
from ..model.robot import ElasticRobot

__all__ = ["ModelCalibrationSettings", "ModelCalibration", "calibrate_model"]


@dataclass(frozen=True)
class ModelCalibrationSettings:
    """How a calibration is made.

    Attributes:
        friction: identify link friction (Coulomb + viscous) on the joints that move.
        payload: identify a point-mass payload at ``payload_frame``.
        inertial: identify the bodies' inertial parameters (the last body's
            only if ``payload`` is off).
        cutoff: low-pass cutoff for q, q', tau_J before differentiating [Hz].
        edge: dropped at both ends of each segment [s].
        decimate: keep every ``decimate``-th filtered sample.
        moving_velocity: a joint moves if its 99th-percentile ``|q'|`` exceeds this [rad/s].
        coulomb_velocity: ``v_s`` of the Coulomb term's ``tanh`` [rad/s].
        prior_weight: weight of the URDF prior per sample and log-Cholesky coordinate.
        payload_frame: the payload's frame (default: the robot's tip frame).
        stiffness: the log's ``q``, ``q'`` are motor-side (the motor encoders
            through the gear, as on the KUKA iiwa): identify the joint stiffness
            ``K_j`` of the joints that move, the link being at ``q - tau_J / K``
            (see :func:`calibrate_model`).
    """

    friction: bool = True
    payload: bool = True
    inertial: bool = True
    cutoff: float = 15.0
    edge: float = 0.1
    decimate: int = 5
    moving_velocity: float = 0.05
    coulomb_velocity: float = 0.01
    prior_weight: float = 1.0
    payload_frame: str | None = None
    stiffness: bool = False

    def __post_init__(self) -> None:
        for name in ("cutoff", "edge", "moving_velocity", "coulomb_velocity", "prior_weight"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0.0 or (v == 0.0 and name != "edge"):
                raise ParameterError(name, getattr(self, name), "must be finite and > 0 (edge >= 0)")
        if int(self.decimate) < 1:
            raise ParameterError("decimate", self.decimate, "must be >= 1")


@dataclass(frozen=True)
class CalibrationData:
    """Filtered samples for the fit: each (S, n), from one or more log segments."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau_J: np.ndarray
    raw_dq: np.ndarray  # unfiltered velocities of the window, to tell which joints move


def filtered_samples(
    t: np.ndarray, q: np.ndarray, dq: np.ndarray, tau_J: np.ndarray, segment: np.ndarray, settings: ModelCalibrationSettings
) -> CalibrationData:
    """Low-pass, differentiate and decimate each segment (see the module docstring).

    Raises:
        CalibrationError: no segment is long enough for the filter and its edges.
    """
    parts: list[tuple[np.ndarray, ...]] = []
    period = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    nyquist = 0.5 / period
    if settings.cutoff >= nyquist:
        raise CalibrationError(f"cutoff {settings.cutoff} Hz must be below the Nyquist frequency {nyquist:g} Hz", settings.cutoff)
    b, a = butter(4, settings.cutoff / nyquist)
    drop = int(round(settings.edge / period))
    for s in np.unique(segment):
        idx = np.flatnonzero(segment == s)
        if idx.size < max(2 * drop + 10, 3 * 15 + 1):
            continue
        ts = t[idx]
        qf = filtfilt(b, a, q[idx], axis=0)
        dqf = filtfilt(b, a, dq[idx], axis=0)
        tf = filtfilt(b, a, tau_J[idx], axis=0)
        ddq = np.gradient(dqf, ts, axis=0)
        keep = np.arange(drop, idx.size - drop, int(settings.decimate))
        parts.append((ts[keep], qf[keep], dqf[keep], ddq[keep], tf[keep]))
    if not parts:
        raise CalibrationError(
            f"no log segment in the window is long enough to filter (needs > {2 * settings.edge:g} s)", settings.edge
        )
    cols = [np.concatenate([p[i] for p in parts]) for i in range(5)]
    return CalibrationData(*cols, raw_dq=dq)


def physical_consistency(params: np.ndarray) -> dict[str, Any]:
    """Check a body's 10 dynamic parameters ``[m, m c, I_o (xx, xy, yy, xz, yz, zz)]`` (Pinocchio's order).

    Returns:
        ``{"mass_positive", "inertia_positive_definite", "triangle_inequalities", "consistent",
        "principal_moments"}`` (principal moments about the centre of mass [kg m^2]).
    """
    p = np.asarray(params, dtype=float)
    mass_ok = bool(p[0] > 0.0)
    if not mass_ok:
        return {"mass_positive": False, "inertia_positive_definite": False, "triangle_inequalities": False,
                "consistent": False, "principal_moments": None}
    inertia = pin.Inertia.FromDynamicParameters(p)
    moments = np.linalg.eigvalsh(inertia.inertia)
    pd = bool(moments[0] > 0.0)
    tri = bool(all(moments.sum() - 2.0 * x >= -1e-12 * moments.sum() for x in moments))
    return {"mass_positive": mass_ok, "inertia_positive_definite": pd, "triangle_inequalities": tri,
            "consistent": mass_ok and pd and tri, "principal_moments": moments.tolist()}


def _to_log_cholesky(p: np.ndarray) -> np.ndarray:
    """The log-Cholesky coordinates of a consistent body (solved against Pinocchio's map)."""
    sol = least_squares(
        lambda th: pin.LogCholeskyParameters(th).toDynamicParameters() - p,
        np.zeros(10),
        jac=lambda th: pin.LogCholeskyParameters(th).calculateJacobian(),
        xtol=1e-15, ftol=1e-15, gtol=1e-15,
    )
    return sol.x


@dataclass
class ModelCalibration:
    """An identified model (see the module docstring) and its fit.

    Attributes:
        robot_name, joint_names: the robot.
        window: the log's time window used [s].
        samples: filtered samples in the fit.
        moving: per joint, whether it moved (friction identified only there).
        coulomb, viscous: link friction per joint [Nm], [Nms/rad].
        coulomb_velocity: ``v_s`` [rad/s].
        payload: ``{"frame", "mass", "com"}`` or None.
        bodies: joint name -> identified 10 dynamic parameters (Pinocchio's order).
        consistency: joint name -> :func:`physical_consistency` of each identified body.
        rms_before, rms_after: RMS of ``tau_J - model`` per joint on the fit's samples [Nm].
        settings: the settings.
        stiffness: identified ``K_j`` per joint [Nm/rad] (``inf``: not identified), or
            None when the log's positions are the link's.
    """

    robot_name: str
    joint_names: tuple[str, ...]
    window: tuple[float, float]
    samples: int
    moving: np.ndarray
    coulomb: np.ndarray
    viscous: np.ndarray
    coulomb_velocity: float
    payload: dict[str, Any] | None
    bodies: dict[str, np.ndarray]
    consistency: dict[str, dict[str, Any]]
    rms_before: np.ndarray
    rms_after: np.ndarray
    settings: ModelCalibrationSettings = field(default_factory=ModelCalibrationSettings)
    stiffness: np.ndarray | None = None

    @property
    def compliance(self) -> np.ndarray:
        """``1 / K_j`` per joint [rad/Nm]: 0 where no stiffness was identified (the log's q is the link's)."""
        if self.stiffness is None:
            return np.zeros(len(self.joint_names))
        return np.where(np.isfinite(self.stiffness), 1.0 / self.stiffness, 0.0)

    def link_friction(self) -> CoulombViscousFriction | ViscousFriction | NoFriction:
        if np.any(self.coulomb > 0.0):
            return CoulombViscousFriction(self.coulomb, self.viscous, self.coulomb_velocity)
        if np.any(self.viscous > 0.0):
            return ViscousFriction(self.viscous)
        return NoFriction()

    def apply(self, robot: ElasticRobot) -> ElasticRobot:
        """``robot`` with the identified bodies, payload and link friction (a new model)."""
        model = robot.model.copy()
        for jname, p in self.bodies.items():
            model.inertias[model.getJointId(jname)] = pin.Inertia.FromDynamicParameters(np.asarray(p))
        if self.payload is not None and self.payload["mass"] > 0.0:
            frame = model.frames[model.getFrameId(self.payload["frame"])]
            point = pin.Inertia(self.payload["mass"], np.array(self.payload["com"]), np.zeros((3, 3)))
            model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(point)
        stiffness = robot.joint_stiffness
        if self.stiffness is not None:
            stiffness = np.where(np.isfinite(self.stiffness), self.stiffness, robot.joint_stiffness)
        return ElasticRobot(
            model,
            motor_inertia=robot.motor_inertia,
            joint_stiffness=stiffness,
            joint_damping=robot.joint_damping,
            motor_friction=robot.motor_friction,
            link_friction=self.link_friction(),
            name=robot.name,
            tip_frame=robot.tip_frame,
            locked_joints=robot.locked_joints,
            urdf_path=robot.urdf_path,
            package_dirs=robot.package_dirs,
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: what was identified and the fit per joint."""
        return {
            "window": list(self.window),
            "samples": self.samples,
            "identified": [k for k, on in (("friction", self.settings.friction), ("payload", self.settings.payload),
                                           ("inertial", self.settings.inertial)) if on],
            "moving_joints": [j for j, m in zip(self.joint_names, self.moving, strict=True) if m],
            "link_friction": {
                j: {"coulomb": float(c), "viscous": float(v)}
                for j, c, v, m in zip(self.joint_names, self.coulomb, self.viscous, self.moving, strict=True) if m
            },
            "coulomb_velocity": self.coulomb_velocity,
            "payload": self.payload,
            "bodies": {
                j: {"mass": float(p[0]), "com": (np.asarray(p[1:4]) / p[0]).tolist(), **{
                    "consistent": self.consistency[j]["consistent"]}}
                for j, p in self.bodies.items()
            },
            "stiffness": None if self.stiffness is None else {
                j: float(k) for j, k in zip(self.joint_names, self.stiffness, strict=True) if math.isfinite(k)},
            "rms_before": dict(zip(self.joint_names, map(float, self.rms_before), strict=True)),
            "rms_after": dict(zip(self.joint_names, map(float, self.rms_after), strict=True)),
            "settings": asdict(self.settings),
        }

    def write_sidecar(self, path: str | Path, robot: ElasticRobot) -> Path:
        """Write the calibrated model as a sidecar TOML beside nothing: ``load_robot(path)`` reads it.

        The motor-side parameters are the robot's (a link-side log identifies
        none of them); the URDF is referenced relative to the file.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        if robot.urdf_path is None:
            raise CalibrationError("the robot has no URDF file to reference", robot.name)
        urdf = os.path.relpath(Path(robot.urdf_path).resolve(), path.parent.resolve())
        g = robot.gravity_vector
        lines = [
            f"# Calibrated model of {robot.name!r}: link friction, payload and inertial parameters identified",
            f"# from a collision-free log window {self.window[0]:g}-{self.window[1]:g} s ({self.samples} samples).",
            "# Motor-side parameters (motor_inertia, stiffness, damping, viscous, coulomb) are the input model's:",
            "# a link-side log does not identify them.",
            "",
            "[robot]",
            f"urdf = {json.dumps(urdf)}",
            f"tip_frame = {json.dumps(robot.tip_frame)}",
            f"gravity = [{float(g[0])!r}, {float(g[1])!r}, {float(g[2])!r}]",
        ]
        if robot.locked_joints:
            lines += ["", "[robot.locked]"] + [f"{json.dumps(k)} = {float(v)!r}" for k, v in robot.locked_joints.items()]
        motor = robot.motor_friction
        m_visc = getattr(motor, "coefficient", getattr(motor, "viscous", np.zeros(robot.n)))
        m_coul = getattr(motor, "coulomb", np.zeros(robot.n))
        vs = self.coulomb_velocity
        if isinstance(motor, CoulombViscousFriction) and np.any(m_coul > 0.0):
            vs = motor.smoothing_velocity  # one smoothing velocity per joint table, shared by both sides
        for i, j in enumerate(robot.joint_names):
            lines += [
                "",
                f"[joints.{j}]",
                f"motor_inertia = {float(robot.motor_inertia[i])!r}",
                f"stiffness = {float(robot.joint_stiffness[i])!r}",
                f"damping = {float(robot.joint_damping[i])!r}",
                f"viscous = {float(np.broadcast_to(m_visc, robot.n)[i])!r}",
                f"coulomb = {float(np.broadcast_to(m_coul, robot.n)[i])!r}",
                f"coulomb_velocity = {float(vs)!r}",
                f"link_viscous = {float(self.viscous[i])!r}",
                f"link_coulomb = {float(self.coulomb[i])!r}",
            ]
        for j, p in self.bodies.items():
            inertia = pin.Inertia.FromDynamicParameters(np.asarray(p))
            rot = inertia.inertia
            lines += [
                "",
                f"[inertia.{j}]",
                f"mass = {float(inertia.mass)!r}",
                f"com = [{', '.join(repr(float(x)) for x in inertia.lever)}]",
                f"inertia = [{', '.join(repr(float(x)) for x in (rot[0, 0], rot[0, 1], rot[0, 2], rot[1, 1], rot[1, 2], rot[2, 2]))}]",
            ]
        if self.payload is not None:
            lines += [
                "",
                "[payload]",
                f"frame = {json.dumps(self.payload['frame'])}",
                f"mass = {float(self.payload['mass'])!r}",
                f"com = [{', '.join(repr(float(x)) for x in self.payload['com'])}]",
            ]
        lines += [
            "",
            "[calibration]",
            f"window = [{float(self.window[0])!r}, {float(self.window[1])!r}]",
            f"samples = {self.samples}",
            f"identified = {json.dumps(self.to_dict()['identified'])}",
            f"cutoff_hz = {self.settings.cutoff!r}",
            f"motor_side_positions = {'true' if self.stiffness is not None else 'false'}",
            "",
            "[calibration.rms_residual_before]  # tau_J - model on the fit's samples, URDF without friction [Nm]",
        ] + [f"{j} = {float(x)!r}" for j, x in zip(robot.joint_names, self.rms_before, strict=True)] + [
            "",
            "[calibration.rms_residual_after]   # the same with the calibrated model [Nm]",
        ] + [f"{j} = {float(x)!r}" for j, x in zip(robot.joint_names, self.rms_after, strict=True)]
        path.write_text("\n".join(lines) + "\n")
        return path


def calibrate_model(
    robot: ElasticRobot,
    t: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    tau_J: np.ndarray,
    segment: np.ndarray | None = None,
    settings: ModelCalibrationSettings | None = None,
    _extra: Any = None,
) -> ModelCalibration:
    """Identify friction, payload and inertial parameters from collision-free samples (N,) and (N, n).

    Args:
        robot: the model to correct (its URDF's bodies are the prior).
        t, q, dq, tau_J: the log's samples in the window, torques with the model's sign.
        segment: the log segment of each sample (default: one segment).
        settings: what to identify and how.

    Raises:
        CalibrationError: too little data, or a result that is not physically consistent.
    """
    settings = settings or ModelCalibrationSettings()
    t = np.asarray(t, dtype=float)
    n = robot.n
    segment = np.zeros(t.size, np.int64) if segment is None else np.asarray(segment)
    if settings.stiffness:
        return _calibrate_motor_side(robot, t, np.asarray(q, float), np.asarray(dq, float),
                                     np.asarray(tau_J, float), segment, settings)
    data = filtered_samples(t, np.asarray(q), np.asarray(dq), np.asarray(tau_J), segment, settings)
    S = data.t.size
    if S * n < 20 * n:
        raise CalibrationError(f"only {S} filtered samples in the window: too few to identify a model", S)
    model, pdata = robot.model, robot.model.createData()
    Y = np.empty((S * n, 10 * n))
    for k in range(S):
        Y[k * n : (k + 1) * n] = pin.computeJointTorqueRegressor(model, pdata, data.q[k], data.dq[k], data.ddq[k])
    tau = data.tau_J.reshape(-1)
    pi0 = np.concatenate([model.inertias[j].toDynamicParameters() for j in range(1, n + 1)])
    moving = np.percentile(np.abs(data.raw_dq), 99.0, axis=0) > settings.moving_velocity

    # ---- the unknowns: friction (linear, >= 0), payload (m >= 0, h = m c), bodies (log-Cholesky)
    blocks: list[np.ndarray] = []
    lower: list[float] = []
    fric_idx: list[tuple[int, int]] = []
    if settings.friction:
        for j in np.flatnonzero(moving):
            for kind, values in ((0, np.tanh(data.dq[:, j] / settings.coulomb_velocity)), (1, data.dq[:, j])):
                col = np.zeros((S, n))
                col[:, j] = values
                blocks.append(col.reshape(-1))
                lower.append(0.0)
                fric_idx.append((int(j), kind))
    if _extra is not None:  # further linear unknowns and their lower bounds (the compliances of _calibrate_motor_side)
        extra, extra_lower = _extra(data)
        for i in range(extra.shape[1]):
            blocks.append(extra[:, i])
            lower.append(float(extra_lower[i]))
            fric_idx.append((-1, i))
    nf = len(blocks)
    frame_name = settings.payload_frame or robot.tip_frame
    fid = robot.frame_id(frame_name)
    frame = model.frames[fid]
    last = frame.parentJoint
    if settings.payload:
        # a point mass: first moments m p, p = R c + t in the joint's frame (its rotational term is added exactly below)
        Rf, tf = frame.placement.rotation, frame.placement.translation
        Yl = Y[:, 10 * (last - 1) : 10 * (last - 1) + 4]
        blocks.append(Yl[:, 0] + Yl[:, 1:4] @ tf)  # m
        for i in range(3):
            blocks.append(Yl[:, 1:4] @ Rf[:, i])  # h_i = m c_i
        lower += [0.0, -np.inf, -np.inf, -np.inf]
    npay = 4 if settings.payload else 0
    bodies = [j for j in range(1, n + 1) if settings.inertial and not (settings.payload and j == last)]
    lin = np.column_stack(blocks) if blocks else np.zeros((S * n, 0))
    th0 = np.concatenate([_to_log_cholesky(pi0[10 * (j - 1) : 10 * j]) for j in bodies]) if bodies else np.zeros(0)
    body_cols = np.concatenate([np.arange(10 * (j - 1), 10 * j) for j in bodies]).astype(int) if bodies else np.zeros(0, int)
    fixed = np.ones(10 * n, bool)
    fixed[body_cols] = False
    # normal equations of [lin, Y_bodies] z = tau - Y_fixed pi0_fixed: a square-root factor R with R^T R = A^T A
    A = np.hstack([lin, Y[:, body_cols]])
    b = tau - Y[:, fixed] @ pi0[fixed]
    G, g = A.T @ A, A.T @ b
    ev, evec = np.linalg.eigh(G)
    ev = np.clip(ev, 0.0, None)
    good = ev > 1e-14 * max(ev.max(), 1e-300)
    R = (evec[:, good] * np.sqrt(ev[good])).T
    rhs = (evec[:, good].T @ g) / np.sqrt(ev[good])
    w = math.sqrt(settings.prior_weight * S)
    nl = nf + npay
    nb = len(bodies)

    def payload_rot(x: np.ndarray) -> np.ndarray:
        """The torque rows of the payload's rotational term m(|p|^2 I - p p^T) (not in ``lin``)."""
        if not settings.payload or x[nf] <= 0.0:
            return np.zeros(S * n)
        m = x[nf]
        c = x[nf + 1 : nf + 4] / m
        dyn = frame.placement.act(pin.Inertia(m, c, np.zeros((3, 3)))).toDynamicParameters()
        return Y[:, 10 * (last - 1) + 4 : 10 * (last - 1) + 10] @ dyn[4:]

    def body_params(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        P = np.empty(10 * nb)
        J = np.zeros((10 * nb, 10 * nb))
        for i in range(nb):
            lc = pin.LogCholeskyParameters(th[10 * i : 10 * i + 10])
            P[10 * i : 10 * i + 10] = lc.toDynamicParameters()
            J[10 * i : 10 * i + 10, 10 * i : 10 * i + 10] = lc.calculateJacobian()
        return P, J

    def fun(x: np.ndarray) -> np.ndarray:
        P, _ = body_params(x[nl:])
        z = np.r_[x[:nl], P]
        return np.r_[R @ z - rhs, w * (x[nl:] - th0)]

    def jac(x: np.ndarray) -> np.ndarray:
        _, J = body_params(x[nl:])
        top = np.hstack([R[:, :nl], R[:, nl:] @ J]) if nb else R[:, :nl]
        bottom = np.hstack([np.zeros((10 * nb, nl)), w * np.eye(10 * nb)])
        return np.vstack([top, bottom])

    x0 = np.r_[np.zeros(nf), np.zeros(npay), th0]
    if settings.payload:
        x0[nf] = 0.1
    lb = np.r_[np.array(lower, dtype=float), np.full(10 * nb, -np.inf)]
    x = x0
    if x0.size:
        # the payload's rotational term is small: fold it into the data over a few outer passes
        for _ in range(3):
            sol = least_squares(fun, np.maximum(x, lb), jac=jac, bounds=(lb, np.inf), method="trf", max_nfev=300)
            x = sol.x
            if not settings.payload:
                break
            rot = payload_rot(x)
            rhs = (evec[:, good].T @ (A.T @ (b - rot))) / np.sqrt(ev[good])
    P, _ = body_params(x[nl:]) if nb else (np.zeros(0), None)

    # ---- results
    coulomb = np.zeros(n)
    viscous = np.zeros(n)
    extra_values = np.zeros(sum(1 for j, _ in fric_idx if j < 0))
    for (j, kind), value in zip(fric_idx, x[:nf], strict=True):
        if j < 0:
            extra_values[kind] = value
            continue
        (coulomb if kind == 0 else viscous)[j] = value
    payload = None
    if settings.payload:
        m = float(x[nf])
        if m < 1e-3 or np.linalg.norm(x[nf + 1 : nf + 4]) > m * 1.0:
            # no payload the data can support (mass ~0, or a centre of mass beyond 1 m): fit without it
            return calibrate_model(robot, t, q, dq, tau_J, segment, replace(settings, payload=False), _extra)
        com = (x[nf + 1 : nf + 4] / m).tolist() if m > 0.0 else [0.0, 0.0, 0.0]
        payload = {"frame": frame_name, "mass": m, "com": com}
    names = robot.joint_names
    identified = {names[j - 1]: P[10 * i : 10 * i + 10].copy() for i, j in enumerate(bodies)}
    consistency = {name: physical_consistency(p) for name, p in identified.items()}
    bad = [name for name, c in consistency.items() if not c["consistent"]]
    if bad:
        raise CalibrationError(f"identified bodies are not physically consistent: {bad}", bad)
    pi = pi0.copy()
    pi[body_cols] = P
    model_tau = Y @ pi + (lin[:, :nf] @ x[:nf] if nf else 0.0)
    if settings.payload:
        model_tau = model_tau + lin[:, nf : nf + 4] @ x[nf : nf + 4] + payload_rot(x)
    rms_before = np.sqrt(np.mean((tau - Y @ pi0).reshape(S, n) ** 2, axis=0))
    rms_after = np.sqrt(np.mean((tau - model_tau).reshape(S, n) ** 2, axis=0))
    return ModelCalibration(
        robot_name=robot.name,
        joint_names=names,
        window=(float(t[0]), float(t[-1])),
        samples=S,
        moving=moving,
        coulomb=coulomb,
        viscous=viscous,
        coulomb_velocity=settings.coulomb_velocity,
        payload=payload,
        bodies=identified,
        consistency=consistency,
        rms_before=rms_before,
        rms_after=rms_after,
        settings=settings,
        stiffness=None if _extra is None else extra_values,  # the extra unknowns, read by _calibrate_motor_side
    )


def _calibrate_motor_side(
    robot: ElasticRobot, t: np.ndarray, theta: np.ndarray, dtheta: np.ndarray, tau_J: np.ndarray,
    segment: np.ndarray, settings: ModelCalibrationSettings,
) -> ModelCalibration:
    """Joint stiffness, then the rest on the link's signals ``q = theta - tau_J / K``, ``q' = theta' - tau_J' / K``.

    To first order in the deflection ``tau_J / K``, the inverse dynamics at the
    link's state is the one at the motor's minus its derivatives (of the URDF,
    :func:`_compliance_columns`) times ``(tau_J, tau_J', tau_J'') / K``: linear in
    ``c_j = 1 / K_j >= 0``, identified with friction, payload and bodies. The
    compliances of that fit give the link's signals; :func:`calibrate_model` on them
    then identifies friction, payload and bodies again, as for a link-side log.
    """
    base = replace(settings, stiffness=False)
    n = robot.n
    moving = np.percentile(np.abs(dtheta), 99.0, axis=0) > settings.moving_velocity
    if not moving.any():
        raise CalibrationError("no joint moves in the window: the stiffness cannot be identified", None)
    js = np.flatnonzero(moving)
    tau_d = np.empty_like(tau_J)
    for s in np.unique(segment):
        sel = segment == s
        tau_d[sel] = np.gradient(tau_J[sel], t[sel], axis=0) if sel.sum() > 1 else 0.0
    compliance = np.zeros(n)
    for _ in range(_STIFFNESS_PASSES):  # first order about the current link signals, then again about the new ones
        q, dq = theta - tau_J * compliance, dtheta - tau_d * compliance
        step = calibrate_model(robot, t, q, dq, tau_J, segment, base, _extra=lambda data: (
            _compliance_columns(robot, data, segment, t, js), -compliance[js])).stiffness
        compliance[js] += step
        if np.all(np.abs(step) <= 0.01 * np.abs(compliance[js]) + 1e-9):
            break
    cal = calibrate_model(robot, t, theta - tau_J * compliance, dtheta - tau_d * compliance, tau_J, segment, base)
    cal.settings = settings
    cal.stiffness = np.where(compliance > 0.0, 1.0 / np.where(compliance > 0.0, compliance, 1.0), np.inf)
    return cal


_STIFFNESS_PASSES = 5


def _compliance_columns(robot: ElasticRobot, data: CalibrationData, segment: np.ndarray, t: np.ndarray,
                        js: np.ndarray) -> np.ndarray:
    """Per joint ``j`` in ``js``, the change of the inverse dynamics per unit ``1 / K_j``, to first order.

    ``-(dtau/dq[:, j] tau_J,j + dtau/dq'[:, j] tau_J,j' + M[:, j] tau_J,j'')`` at the motor's
    filtered state (Pinocchio's ``computeRNEADerivatives`` of the URDF).
    """
    n, S = robot.n, data.t.size
    model, pdata = robot.model, robot.model.createData()
    seg_kept = _segments_of(data.t, segment, t)
    tau_d = np.empty_like(data.tau_J)
    tau_dd = np.empty_like(data.tau_J)
    for s in np.unique(seg_kept):
        sel = seg_kept == s
        tau_d[sel] = np.gradient(data.tau_J[sel], data.t[sel], axis=0)
        tau_dd[sel] = np.gradient(tau_d[sel], data.t[sel], axis=0)
    cols = np.zeros((S * n, js.size))
    for k in range(S):
        dq_, dv_, M = pin.computeRNEADerivatives(model, pdata, data.q[k], data.dq[k], data.ddq[k])
        M = np.triu(M) + np.triu(M, 1).T
        cols[k * n : (k + 1) * n] = -(dq_[:, js] * data.tau_J[k, js] + dv_[:, js] * tau_d[k, js]
                                      + M[:, js] * tau_dd[k, js])
    return cols


def _segments_of(t_kept: np.ndarray, segment: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The segment of each of the filtered samples ``t_kept`` (a subset of ``t``)."""
    return segment[np.searchsorted(t, t_kept)]
