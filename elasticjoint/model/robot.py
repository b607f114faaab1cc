"""The elastic-joint robot: a Pinocchio model plus the motor layer of Spong's reduced model.

Link side (eq. 4) and motor side (eq. 5)::

    M(q) q_ddot + C(q, q_dot) q_dot + g(q) = tau_J + tau_ext - D_J (q_dot - theta_dot) - tau_Fq
    B theta_ddot + tau_J = tau_m - D_J (theta_dot - q_dot) - tau_F(theta_dot)
    tau_J = K_J (theta - q)                                   (eq. 1)

Every rigid-body quantity (M, C, g, frame placements and Jacobians, kinetic and
potential energy) comes from Pinocchio; this module adds only the diagonal
motor inertia ``B``, stiffness ``K_J``, damping ``D_J`` and friction.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .._checks import parameter_vector
from ..errors import ModelError, ParameterError
from .friction import FrictionModel, NoFriction, ViscousFriction, as_friction_model
from .urdf_checks import check_urdf

__all__ = ["ElasticRobot", "State", "PowerTerms"]



class _Unset:
    """Marks a :meth:`ElasticRobot.from_urdf` argument that was not given."""

    def __repr__(self) -> str:
        return "<from the sidecar, else the default>"


_UNSET: Any = _Unset()

#: What :meth:`ElasticRobot.from_urdf` does with URDF ``continuous`` joints.
CONTINUOUS_JOINT_MODES = ("error", "revolute")

#: Pinocchio joint types the elastic model supports: one position, one velocity.
_SUPPORTED_JOINT_PREFIXES = ("JointModelR", "JointModelP")
_UNSUPPORTED_JOINT_PREFIXES = ("JointModelRUB",)  # continuous joints: nq = 2 (cos, sin)


def _readonly(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


def _positive_vector(name: str, value: ArrayLike, n: int, *, strict: bool) -> np.ndarray:
    """Broadcast ``value`` to ``n`` finite entries, > 0 (strict) or >= 0; read-only copy."""
    return parameter_vector(name, value, n, strict=strict)


@dataclass(frozen=True)
class State:
    """The state of an elastic-joint robot.

    Attributes:
        q: link positions [rad].
        dq: link velocities [rad/s].
        theta: motor positions, reflected through the gear [rad].
        dtheta: motor velocities [rad/s].
    """

    q: np.ndarray
    dq: np.ndarray
    theta: np.ndarray
    dtheta: np.ndarray

    def as_vector(self) -> np.ndarray:
        """``[q, dq, theta, dtheta]`` as one new array of size 4n."""
        return np.concatenate([self.q, self.dq, self.theta, self.dtheta])

    @classmethod
    def from_vector(cls, x: ArrayLike) -> State:
        """The state from ``[q, dq, theta, dtheta]`` (4n,); ParameterError for any other length."""
        x = np.asarray(x, dtype=float)
        if x.ndim != 1 or x.size == 0 or x.size % 4:
            raise ParameterError("x", x.shape, "must be one vector [q, dq, theta, dtheta] of 4 n values")
        n = x.size // 4
        return cls(*(x[i * n : (i + 1) * n].copy() for i in range(4)))


@dataclass(frozen=True)
class PowerTerms:
    """The power exchanged with the environment (eq. 9) and dissipated inside [W].

    ``dE_J/dt = external + motor - internal``.

    Attributes:
        external: ``q_dot^T tau_ext``, power of the external forces.
        motor: ``theta_dot^T (tau_m - tau_F)``, power of the motors net of motor friction.
        internal: power lost to joint damping and link-side friction (zero in the report).
    """

    external: float
    motor: float
    internal: float

    @property
    def total(self) -> float:
        return self.external + self.motor - self.internal


class ElasticRobot:
    """A serial robot with elastic joints: Pinocchio's rigid links plus a motor layer.

    Build it with :meth:`from_urdf` or :func:`load_robot`. The arrays it hands
    out (parameters, matrices) are fresh copies or read-only.

    Attributes:
        model: the Pinocchio model (links only, locked joints removed).
        data: a Pinocchio data for ``model``, used by the methods below.
        name: the robot's name.
        joint_names: the names of the ``n`` elastic joints, in model order.
        motor_inertia: ``B``, diagonal [kg m^2], read-only (n,).
        joint_stiffness: ``K_J``, diagonal [Nm/rad], read-only (n,).
        joint_damping: ``D_J``, diagonal [Nms/rad], read-only (n,).
        motor_friction: friction model on the motor side, ``tau_F(theta_dot)``.
        link_friction: friction model on the link side, ``tau_Fq(dq)``.
        torque_limit: the motor torques saturate at ``+-torque_limit`` [Nm] before
            they reach the plant (read-only (n,), ``inf`` on a joint without
            limit), or None for no saturation.
        tip_frame: the name of the default tool-tip frame.
        locked_joints: joints of the URDF fixed at a position (name -> position).
        urdf_path: the file the model was read from, if any.
        package_dirs: directories used to resolve ``package://`` meshes.
        sidecar_path: the TOML file the elastic parameters were read from, if any.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        motor_inertia: ArrayLike,
        joint_stiffness: ArrayLike,
        joint_damping: ArrayLike = 0.0,
        motor_friction: FrictionModel | float | None = None,
        link_friction: FrictionModel | float | None = None,
        name: str | None = None,
        tip_frame: str | None = None,
        locked_joints: Mapping[str, float] | None = None,
        urdf_path: Path | None = None,
        package_dirs: Sequence[str] = (),
        sidecar_path: Path | None = None,
        torque_limit: ArrayLike | str | None = None,
    ) -> None:
        _check_joint_types(model, urdf_path)
        n = model.nv
        if n == 0:
            raise ModelError(
                f"the model {model.name!r} has no moving joint: an elastic-joint robot needs at least one"
                + (f" (URDF {str(urdf_path)!r})" if urdf_path is not None else ""),
                urdf_path,
            )
        self.model = model
        self.data = model.createData()
        self.name = name or model.name
        self.n = n
        self.joint_names: tuple[str, ...] = tuple(model.names[1:])
        self.motor_inertia = _positive_vector("motor_inertia", motor_inertia, n, strict=True)
        self.joint_stiffness = _positive_vector("joint_stiffness", joint_stiffness, n, strict=True)
        self.joint_damping = _positive_vector("joint_damping", joint_damping, n, strict=False)
        self.motor_friction = as_friction_model(motor_friction, n, "motor_friction")
        self.link_friction = as_friction_model(link_friction, n, "link_friction")
        if tip_frame is None:
            tip_frame = model.frames[len(model.frames) - 1].name
        self.tip_frame = tip_frame
        self.frame_id(tip_frame)  # validates
        self.locked_joints = dict(locked_joints or {})
        self.urdf_path = urdf_path
        self.package_dirs = tuple(str(p) for p in package_dirs)
        self.sidecar_path = None if sidecar_path is None else Path(sidecar_path)
        self._inv_stiffness = _readonly(1.0 / self.joint_stiffness)
        self.torque_limit = _torque_limit(torque_limit, model, self.joint_names)

    # ------------------------------------------------------------------ build
    @classmethod
    def from_urdf(
        cls,
        path: str | Path,
        *,
        motor_inertia: ArrayLike = _UNSET,
        joint_stiffness: ArrayLike = _UNSET,
        joint_damping: ArrayLike = _UNSET,
        motor_friction: FrictionModel | float | None = _UNSET,
        link_friction: FrictionModel | float | None = _UNSET,
        gravity: ArrayLike = _UNSET,
        locked_joints: Mapping[str, float] | None = None,
        tip_frame: str | None = None,
        package_dirs: Sequence[str | Path] = (),
        name: str | None = None,
        sidecar: str | Path | Any = None,
        continuous_joints: str = "error",
        torque_limit: ArrayLike | str | None = _UNSET,
    ) -> ElasticRobot:
        """Build an elastic-joint robot from a URDF file.

        The motor-side parameters come from the arguments, or from a sidecar
        TOML file read by joint name (:mod:`elasticjoint.model.sidecar`); an argument
        given explicitly wins over the sidecar. Without a ``sidecar`` argument
        and without ``motor_inertia`` or ``joint_stiffness``, the file
        ``<urdf stem>.toml`` beside the URDF is used if it exists::

            ElasticRobot.from_urdf("arm.urdf", motor_inertia=0.3, joint_stiffness=1e4)
            ElasticRobot.from_urdf("arm.urdf", sidecar="arm_params.toml")
            ElasticRobot.from_urdf("arm.urdf")                # reads arm.toml beside it

        Args:
            path: the URDF file.
            motor_inertia: ``B`` [kg m^2], scalar (every joint) or one per joint
                in model order (:attr:`joint_names`), > 0. Default: the sidecar's.
            joint_stiffness: ``K_J`` [Nm/rad], scalar or per joint, > 0. Default:
                the sidecar's.
            joint_damping: ``D_J`` [Nms/rad], scalar or per joint, >= 0.
                Default: the sidecar's, else 0.
            motor_friction: a :class:`~elasticjoint.model.friction.FrictionModel`, or a
                number ``D_v`` [Nms/rad] for viscous friction, or None (no
                friction). Default: the sidecar's ``viscous``/``coulomb``, else none.
            link_friction: the same, on the link side. Default: the sidecar's
                ``link_viscous``/``link_coulomb``, else none.
            gravity: gravity acceleration in the world frame [m/s^2]. Default:
                the sidecar's, else (0, 0, -9.81).
            locked_joints: URDF joints to fix (name -> position [rad or m]), e.g. a
                gripper's fingers; they are removed with Pinocchio's reduced model.
                Added to the sidecar's ``[robot.locked]`` (and overriding it).
            tip_frame: the default tool-tip frame (default: the sidecar's, else
                the last frame of the model).
            package_dirs: directories that hold the ``package://`` meshes (for
                the visualisation; the dynamics need no mesh).
            name: the robot's name (default: the URDF's).
            sidecar: a sidecar TOML file (or a loaded
                :class:`~elasticjoint.model.sidecar.Sidecar`); its ``[robot] urdf``
                key is not used here, ``path`` is the URDF. ``False``: never look
                for one.
            continuous_joints: ``"error"`` (default): a URDF ``continuous`` joint
                (Pinocchio's unbounded revolute joint, with two position
                coordinates cos/sin) is refused with a ModelError; ``"revolute"``:
                it is read as a revolute joint with unbounded angle (one
                coordinate, the angle itself), which is what the elastic model
                needs (e.g. the Kinova Jaco of example-robot-data).
            torque_limit: motor torque saturation [Nm]: None (none), ``"urdf"``
                (the URDF's ``<limit effort>``), a number or one per joint.
                Default: the sidecar's per-joint ``torque_limit``, else none.

        Raises:
            ModelError: the file does not exist, is not a valid URDF, fails a
                check of :func:`~elasticjoint.model.urdf_checks.check_urdf` (a moving
                link without mass or with an impossible inertia, a revolute or
                prismatic joint without ``<limit>``, a missing mesh file: the
                message names it), has a joint type the elastic model does not
                support, or the sidecar
                does not match the URDF (a joint it names is not in the model,
                or a model joint has no parameters).
            ParameterError: a parameter has a wrong shape or sign, or neither
                the arguments nor a sidecar give ``motor_inertia`` and
                ``joint_stiffness``.
        """
        from .sidecar import Sidecar, load_sidecar

        path = Path(path)
        if not path.is_file():
            raise ModelError(f"URDF file not found: {str(path)!r}", path)
        if continuous_joints not in CONTINUOUS_JOINT_MODES:
            raise ParameterError(
                "continuous_joints", continuous_joints, f"must be one of {CONTINUOUS_JOINT_MODES}"
            )

        # ---- the sidecar: given, or <stem>.toml beside the URDF if parameters are missing
        side: Sidecar | None = None
        if isinstance(sidecar, Sidecar):
            side = sidecar
        elif sidecar is not None and sidecar is not False:
            side = load_sidecar(sidecar)
        elif sidecar is None and (motor_inertia is _UNSET or joint_stiffness is _UNSET):
            beside = path.with_suffix(".toml")
            if beside.is_file():
                side = load_sidecar(beside)
        if side is None and (motor_inertia is _UNSET or joint_stiffness is _UNSET):
            missing = [k for k, v in (("motor_inertia", motor_inertia), ("joint_stiffness", joint_stiffness)) if v is _UNSET]
            raise ParameterError(
                missing[0],
                None,
                f"not given: pass {' and '.join(missing)} (scalars or one per joint), or a sidecar TOML "
                f"(sidecar='params.toml'; none found at {str(path.with_suffix('.toml'))!r})",
            )

        # ---- the URDF's elements checked first, so that errors name them (elasticjoint.model.urdf_checks)
        locked = {**(dict(side.locked) if side is not None else {}), **dict(locked_joints or {})}
        check_urdf(path, package_dirs=package_dirs, locked_joints=locked)

        # ---- the rigid-body model
        try:
            if continuous_joints == "revolute":
                full = pin.buildModelFromXML(_continuous_as_revolute(path))
            else:
                full = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError, ET.ParseError) as exc:
            raise ModelError(f"cannot read URDF {str(path)!r}: {exc}", path) from exc
        if gravity is _UNSET:
            gravity = side.gravity if side is not None else (0.0, 0.0, -9.81)
        g = np.asarray(gravity, dtype=float)
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ParameterError("gravity", gravity, "must be 3 finite numbers [m/s^2]")
        model = _reduce(full, locked, path) if locked else full
        model.gravity = pin.Motion(g, np.zeros(3))

        # ---- the motor layer: arguments first, then the sidecar by joint name
        if side is not None:
            _check_joint_types(model, path)  # before the sidecar's joint-name check
            try:
                arrays = side.arrays(tuple(model.names[1:]))
            except ModelError as exc:
                raise ModelError(f"{exc}; URDF {str(path)!r}", side.path) from exc
            if motor_inertia is _UNSET:
                motor_inertia = arrays["motor_inertia"]
            if joint_stiffness is _UNSET:
                joint_stiffness = arrays["stiffness"]
            if joint_damping is _UNSET:
                joint_damping = arrays["damping"]
            if motor_friction is _UNSET:
                motor_friction = _sidecar_friction(arrays)
            if link_friction is _UNSET:
                link_friction = _sidecar_friction(arrays, prefix="link_")
            _apply_inertial(model, side)
            if tip_frame is None:
                tip_frame = side.tip_frame
            if torque_limit is _UNSET:
                torque_limit = arrays["torque_limit"]
        if torque_limit is _UNSET:
            torque_limit = None
        if joint_damping is _UNSET:
            joint_damping = 0.0
        if motor_friction is _UNSET:
            motor_friction = None
        if link_friction is _UNSET:
            link_friction = None
        return cls(
            model,
            motor_inertia=motor_inertia,
            joint_stiffness=joint_stiffness,
            joint_damping=joint_damping,
            motor_friction=motor_friction,
            link_friction=link_friction,
            name=name,
            tip_frame=tip_frame,
            locked_joints=locked,
            urdf_path=path,
            package_dirs=tuple(str(p) for p in package_dirs),
            sidecar_path=side.path if side is not None else None,
            torque_limit=torque_limit,
        )

    def with_parameters(self, **changes: Any) -> ElasticRobot:
        """A copy with some motor-layer parameters changed, sharing this robot's Pinocchio model
        (so that variants of one robot step together in a batch).

        Keys: ``motor_inertia``, ``joint_stiffness``, ``joint_damping``,
        ``motor_friction``, ``link_friction``, ``torque_limit``, ``tip_frame``, ``name``.
        """
        allowed = {
            "motor_inertia",
            "joint_stiffness",
            "joint_damping",
            "motor_friction",
            "link_friction",
            "torque_limit",
            "tip_frame",
            "name",
        }
        unknown = set(changes) - allowed
        if unknown:
            raise ParameterError("with_parameters", sorted(unknown), f"unknown; allowed: {sorted(allowed)}")
        kwargs: dict[str, Any] = {
            "motor_inertia": self.motor_inertia,
            "joint_stiffness": self.joint_stiffness,
            "joint_damping": self.joint_damping,
            "motor_friction": self.motor_friction,
            "link_friction": self.link_friction,
            "torque_limit": self.torque_limit,
            "tip_frame": self.tip_frame,
            "name": self.name,
        }
        kwargs.update(changes)
        return ElasticRobot(
            self.model,
            locked_joints=self.locked_joints,
            urdf_path=self.urdf_path,
            package_dirs=self.package_dirs,
            sidecar_path=self.sidecar_path,
            **kwargs,
        )

    # ------------------------------------------------------------ checking
    def _vector(self, name: str, value: ArrayLike) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != (self.n,):
            raise ParameterError(name, value, f"must have shape ({self.n},), has {arr.shape}")
        return arr

    def frame_id(self, frame: str) -> int:
        """Pinocchio's index of a frame or link name; ModelError naming it if absent."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            names = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
            raise ModelError(f"robot {self.name!r} has no link or frame {frame!r}; links: {names}", frame)
        return self.model.getFrameId(frame)

    @property
    def gravity_vector(self) -> np.ndarray:
        """Gravity acceleration in the world frame [m/s^2]."""
        return np.array(self.model.gravity.linear)

    # --------------------------------------------------------- rigid bodies
    def mass_matrix(self, q: ArrayLike) -> np.ndarray:
        """Link inertia matrix ``M(q)`` [kg m^2] (Pinocchio's CRBA), symmetric."""
        M = np.triu(pin.crba(self.model, self.data, self._vector("q", q)))
        return M + np.triu(M, 1).T

    def coriolis_matrix(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """Coriolis matrix ``C(q, dq)`` with ``dM/dt - 2C`` skew-symmetric (Christoffel)."""
        return pin.computeCoriolisMatrix(
            self.model, self.data, self._vector("q", q), self._vector("dq", dq)
        ).copy()

    def gravity(self, q: ArrayLike) -> np.ndarray:
        """Gravity torque ``g(q) = (dU_g/dq)^T`` [Nm]."""
        return pin.computeGeneralizedGravity(self.model, self.data, self._vector("q", q)).copy()

    def nonlinear_effects(self, q: ArrayLike, dq: ArrayLike) -> np.ndarray:
        """``C(q, dq) dq + g(q)`` [Nm]."""
        return pin.nonLinearEffects(
            self.model, self.data, self._vector("q", q), self._vector("dq", dq)
        ).copy()

    def link_acceleration(self, q: ArrayLike, dq: ArrayLike, tau: ArrayLike) -> np.ndarray:
        """Forward dynamics of the links for generalized force ``tau`` (Pinocchio's ABA)."""
        return pin.aba(
            self.model, self.data, self._vector("q", q), self._vector("dq", dq), self._vector("tau", tau)
        ).copy()

    def point_position(
        self, q: ArrayLike, frame: str | None = None, offset: ArrayLike = (0.0, 0.0, 0.0)
    ) -> np.ndarray:
        """World position [m] of the point at ``offset`` (in the frame's axes) on a link or frame."""
        fid = self.frame_id(frame or self.tip_frame)
        pin.framesForwardKinematics(self.model, self.data, self._vector("q", q))
        oMf = self.data.oMf[fid]
        return oMf.translation + oMf.rotation @ _offset(offset)

    def point_jacobian(
        self, q: ArrayLike, frame: str | None = None, offset: ArrayLike = (0.0, 0.0, 0.0)
    ) -> np.ndarray:
        """Positional Jacobian (3, n) of a point on a link, world axes: ``v_p = J dq``.

        The point is at ``offset`` [m] from the frame's origin, in the frame's
        axes (for the elbow3r links, ``(d, 0, 0)`` is ``d`` metres along the link
        from its joint). Used for eq. 19, ``tau_ext = J^T F_ext``.
        """
        fid = self.frame_id(frame or self.tip_frame)
        q = self._vector("q", q)
        J6 = pin.computeFrameJacobian(self.model, self.data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        r = self.data.oMf[fid].rotation @ _offset(offset)
        # v_p = v_frame + omega x r = J_v dq - r x (J_w dq)
        return J6[:3] - np.cross(r, J6[3:].T).T

    # ------------------------------------------------------------- energies
    def joint_torque(self, q: ArrayLike, theta: ArrayLike) -> np.ndarray:
        """Elastic joint torque ``tau_J = K_J (theta - q)`` [Nm] (eq. 1)."""
        return self.joint_stiffness * (self._vector("theta", theta) - self._vector("q", q))

    def link_kinetic_energy(self, q: ArrayLike, dq: ArrayLike) -> float:
        """``0.5 dq^T M(q) dq`` [J], from Pinocchio."""
        return float(
            pin.computeKineticEnergy(self.model, self.data, self._vector("q", q), self._vector("dq", dq))
        )

    def motor_kinetic_energy(self, dtheta: ArrayLike) -> float:
        """``0.5 dtheta^T B dtheta`` [J]."""
        dtheta = self._vector("dtheta", dtheta)
        return 0.5 * float(np.dot(self.motor_inertia * dtheta, dtheta))

    def gravity_potential(self, q: ArrayLike) -> float:
        """Gravity potential ``U_g(q)`` [J] (zero at the world origin's height), from Pinocchio."""
        return float(pin.computePotentialEnergy(self.model, self.data, self._vector("q", q)))

    def elastic_potential(self, q: ArrayLike, theta: ArrayLike) -> float:
        """``0.5 (theta - q)^T K_J (theta - q)`` [J] (eq. 7)."""
        d = self._vector("theta", theta) - self._vector("q", q)
        return 0.5 * float(np.dot(self.joint_stiffness * d, d))

    def total_energy(self, q: ArrayLike, dq: ArrayLike, theta: ArrayLike, dtheta: ArrayLike) -> float:
        """Total mechanical energy ``E_J`` [J] (eq. 8), by :func:`elasticjoint.model.energy.total_energy`."""
        from .energy import total_energy

        rows = [self._vector(name, x)[None, :] for name, x in (("q", q), ("dq", dq), ("theta", theta), ("dtheta", dtheta))]
        return float(total_energy(self.model, self.data, self.motor_inertia, self.joint_stiffness, *rows)[0])

    def motor_friction_torque(self, dtheta: ArrayLike) -> np.ndarray:
        """``tau_F(dtheta)`` [Nm], the torque motor friction takes away."""
        return self.motor_friction.torque(self._vector("dtheta", dtheta))

    def power_terms(
        self,
        dq: ArrayLike,
        dtheta: ArrayLike,
        tau_m: ArrayLike,
        tau_ext: ArrayLike | None = None,
    ) -> PowerTerms:
        """The two power terms of eq. 9 and the internal dissipation [W].

        ``dE_J/dt = dq^T tau_ext + dtheta^T (tau_m - tau_F) - P_internal`` where
        ``P_internal = (dtheta - dq)^T D_J (dtheta - dq) + dq^T tau_Fq(dq)``.
        """
        dq = self._vector("dq", dq)
        dth = self._vector("dtheta", dtheta)
        tau_m = self._vector("tau_m", tau_m)
        ext = 0.0 if tau_ext is None else float(np.dot(dq, self._vector("tau_ext", tau_ext)))
        motor = float(np.dot(dth, tau_m - self.motor_friction.torque(dth)))
        rel = dth - dq
        internal = float(np.dot(rel, self.joint_damping * rel)) + self.link_friction.power(dq)
        return PowerTerms(external=ext, motor=motor, internal=internal)

    # ---------------------------------------------------------------- states
    def equilibrium_state(self, q: ArrayLike) -> State:
        """The static equilibrium at link position ``q``: ``theta = q + K_J^-1 g(q)``, at rest."""
        q = self._vector("q", q).copy()
        theta = q + self._inv_stiffness * self.gravity(q)
        z = np.zeros(self.n)
        return State(q=q, dq=z, theta=theta, dtheta=z.copy())

    def state(self, q: ArrayLike, dq: ArrayLike, theta: ArrayLike, dtheta: ArrayLike) -> State:
        """A checked :class:`State` (shapes (n,), finite)."""
        parts = {}
        for key, value in (("q", q), ("dq", dq), ("theta", theta), ("dtheta", dtheta)):
            arr = self._vector(key, value).copy()
            if not np.all(np.isfinite(arr)):
                raise ParameterError(key, value, "must be finite")
            parts[key] = arr
        return State(**parts)

    def neutral_state(self) -> State:
        """All positions and velocities zero."""
        z = np.zeros(self.n)
        return State(z.copy(), z.copy(), z.copy(), z.copy())

    def __repr__(self) -> str:
        return f"ElasticRobot({self.name!r}, n={self.n})"

    def __str__(self) -> str:
        g = self.gravity_vector
        w = max([12, *(len(j) for j in self.joint_names)])
        lines = [
            f"ElasticRobot {self.name!r}: {self.n} elastic joints, tip frame {self.tip_frame!r}",
            f"  gravity [m/s^2]: ({g[0]:g}, {g[1]:g}, {g[2]:g})",
            f"  motor friction: {self.motor_friction!r}",
            f"  link friction:  {self.link_friction!r}",
            f"  {'joint':<{w}} B [kg m^2]   K_J [Nm/rad]   D_J [Nms/rad]",
        ]
        for i, jn in enumerate(self.joint_names):
            lines.append(
                f"  {jn:<{w}} {self.motor_inertia[i]:<12.6g} {self.joint_stiffness[i]:<14.6g} "
                f"{self.joint_damping[i]:<.6g}"
            )
        if self.locked_joints:
            locked = ", ".join(f"{k} = {v:g}" for k, v in self.locked_joints.items())
            lines.append(f"  locked joints (fixed, not in the model): {locked}")
        if self.urdf_path is not None:
            lines.append(f"  urdf: {self.urdf_path}")
        if self.sidecar_path is not None:
            lines.append(f"  elastic parameters: {self.sidecar_path}")
        return "\n".join(lines)


def _offset(offset: ArrayLike) -> np.ndarray:
    o = np.asarray(offset, dtype=float)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise ParameterError("offset", offset, "must be 3 finite numbers [m] in the frame's axes")
    return o


def _torque_limit(value: ArrayLike | str | None, model: pin.Model, joints: Sequence[str]) -> np.ndarray | None:
    """The motor torque limits [Nm] (n,), read-only, or None: from a number, one per joint, or ``"urdf"``."""
    if value is None:
        return None
    n = model.nv
    if isinstance(value, str):
        if value != "urdf":
            raise ParameterError("torque_limit", value, "must be None, 'urdf', a number or one per joint [Nm]")
        limits = np.array(model.effortLimit, dtype=float)
        bad = [j for j, x in zip(joints, limits, strict=True) if not (np.isfinite(x) and x > 0.0)]
        if bad:
            raise ParameterError(
                "torque_limit", "urdf", f"the URDF gives no positive effort limit for joint(s) {', '.join(map(repr, bad))}"
            )
    else:
        try:
            limits = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
        except (TypeError, ValueError) as exc:
            raise ParameterError("torque_limit", value, f"must be a number or {n} numbers > 0 [Nm]") from exc
        if np.any(np.isnan(limits)) or np.any(limits <= 0.0):
            raise ParameterError("torque_limit", value, "must be > 0 [Nm] on every joint (inf: no limit)")
    if np.all(np.isinf(limits)):
        return None
    return _readonly(limits)


def _check_joint_types(model: pin.Model, source: Any) -> None:
    for jid in range(1, model.njoints):
        short = model.joints[jid].shortname()
        name = model.names[jid]
        if short.startswith(_UNSUPPORTED_JOINT_PREFIXES):
            raise ModelError(
                f"joint {name!r} has type {short} (a URDF 'continuous' joint: Pinocchio gives it two "
                "position coordinates, cos and sin), which the elastic-joint model does not support: it "
                "needs one position and one velocity per joint. Pass continuous_joints='revolute' to "
                "ElasticRobot.from_urdf to read it as a revolute joint with unbounded angle, or lock it "
                "(locked_joints={...}), or change the URDF",
                source,
            )
        if not short.startswith(_SUPPORTED_JOINT_PREFIXES):
            raise ModelError(
                f"joint {name!r} has type {short}, which the elastic-joint model does not support "
                "(only revolute and prismatic joints with one position and one velocity; "
                "continuous, floating and planar joints are not supported: lock them or change "
                "the URDF)",
                source,
            )


def _continuous_as_revolute(path: Path) -> str:
    """The URDF text with every ``continuous`` joint turned into a revolute joint
    whose limits are wide open (+-1e4 rad; Pinocchio does not enforce them)."""
    tree = ET.parse(path)
    for joint in tree.getroot().iter("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit")
        limit.set("lower", "-1e4")
        limit.set("upper", "1e4")
        limit.set("effort", limit.get("effort", "0"))
        limit.set("velocity", limit.get("velocity", "0"))
    return ET.tostring(tree.getroot(), encoding="unicode")


def _reduce(model: pin.Model, locked: Mapping[str, float], source: Any) -> pin.Model:
    q_ref = pin.neutral(model)
    ids = []
    for jname, pos in locked.items():
        if not model.existJointName(jname):
            raise ModelError(
                f"cannot lock joint {jname!r}: the URDF has no such joint; joints: {list(model.names[1:])}",
                source,
            )
        jid = model.getJointId(jname)
        if model.nqs[jid] != 1:
            raise ModelError(f"cannot lock joint {jname!r}: it has {model.nqs[jid]} coordinates", source)
        q_ref[model.idx_qs[jid]] = float(pos)
        ids.append(jid)
    return pin.buildReducedModel(model, ids, q_ref)


def _sidecar_friction(arrays: Mapping[str, np.ndarray], prefix: str = "") -> FrictionModel:
    """The sidecar's motor friction (``viscous``, ``coulomb``) or link friction (``link_...``)."""
    from .friction import CoulombViscousFriction

    coulomb, viscous = arrays[f"{prefix}coulomb"], arrays[f"{prefix}viscous"]
    if np.any(coulomb > 0.0):
        return CoulombViscousFriction(coulomb, viscous, float(np.max(arrays["coulomb_velocity"])))
    if prefix and not np.any(viscous > 0.0):
        return NoFriction()
    return ViscousFriction(viscous)


def _apply_inertial(model: pin.Model, side: Any) -> None:
    """Write the sidecar's ``[inertia.<joint>]`` bodies and its ``[payload]`` into ``model``."""
    for jname, body in side.inertia.items():
        if not model.existJointName(jname):
            raise ModelError(
                f"{side.path}: [inertia.{jname}] names no joint of the model; joints: {list(model.names[1:])}",
                side.path,
            )
        ixx, ixy, ixz, iyy, iyz, izz = body.inertia
        rot = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
        model.inertias[model.getJointId(jname)] = pin.Inertia(body.mass, np.array(body.com), rot)
    payload = side.payload
    if payload is not None and payload.mass > 0.0:
        if not model.existFrame(payload.frame):
            raise ModelError(f"{side.path}: [payload] frame {payload.frame!r} is not in the model", side.path)
        frame = model.frames[model.getFrameId(payload.frame)]
        point = pin.Inertia(payload.mass, np.array(payload.com), np.zeros((3, 3)))
        jid = frame.parentJoint
        model.inertias[jid] = model.inertias[jid] + frame.placement.act(point)
