"""Elastic-joint parameters of a robot: the TOML "sidecar" beside its URDF.

A URDF has no place for motor-side quantities, so they live in a TOML file,
by joint name::

    [robot]
    urdf = "elbow3r.urdf"            # relative to this file, absolute, or package://
    tip_frame = "tool_tip"           # optional
    base_frame = "base_link"         # optional
    gravity = [0.0, 0.0, -9.81]      # [m/s^2], optional (this is the default)

    [robot.locked]                   # optional: joints removed from the model
    finger_joint = 0.0               # locked position [rad or m]

    [defaults]                       # optional: for every joint not overriding
    viscous = 0.5

    [joints.joint1]
    motor_inertia = 0.45     # B_i, reflected to the link side [kg m^2]   (> 0)
    stiffness = 9000.0       # K_i [Nm/rad]                               (> 0)
    damping = 0.0            # D_J,i, across the spring [Nms/rad]         (>= 0)
    viscous = 0.8            # motor viscous friction [Nms/rad]           (>= 0)
    coulomb = 0.0            # motor Coulomb friction [Nm]                (>= 0)
    coulomb_velocity = 0.01  # smoothing velocity of the Coulomb term [rad/s] (> 0)
    link_viscous = 0.0       # link-side viscous friction [Nms/rad]      (>= 0)
    link_coulomb = 0.0       # link-side Coulomb friction [Nm]           (>= 0)

    [inertia.joint3]                 # optional: replaces the URDF's inertial parameters
    mass = 2.1                       # of the body joint3 moves [kg] (> 0)
    com = [0.0, 0.03, 0.13]          # centre of mass in the joint's frame [m]
    inertia = [0.02, 0.0, 0.0, 0.02, 0.004, 0.008]  # ixx ixy ixz iyy iyz izz about the com [kg m^2]

    [payload]                        # optional: a point mass fixed to a frame
    frame = "tool0"
    mass = 0.8                       # [kg] (>= 0)
    com = [0.0, 0.0, 0.05]           # in the frame's axes [m]

    [calibration]                    # optional, free-form: how the file was identified

``motor_inertia`` and ``stiffness`` are required for every joint (from its
table or from ``[defaults]``); ``damping``, ``viscous`` and ``coulomb``
default to 0 and ``coulomb_velocity`` to :data:`DEFAULT_COULOMB_VELOCITY`.
A model joint with no ``[joints.<name>]`` table takes ``[defaults]`` whole,
which must then give at least ``motor_inertia`` and ``stiffness``.

Using it (joints are matched by name, so the file's order does not matter;
every active joint of the model needs parameters, from its table or from
``[defaults]``, and every table must name a joint of the model)::

    import elasticjoint as ej
    robot = ej.load_robot("my_arm.toml")                          # its [robot] urdf
    robot = ej.ElasticRobot.from_urdf("my_arm.urdf", sidecar="my_arm_params.toml")
    robot = ej.ElasticRobot.from_urdf("my_arm.urdf")              # my_arm.toml beside it
    robot = ej.load_robot("my_arm.toml", joint_damping=0.0)      # an argument wins

The bundled files ``robots/panda.toml``, ``ur5.toml``, ``xarm7.toml`` (and
the report's ``elbow3r.toml``) are examples, each with the reasoning behind
its numbers.

Errors:

* :class:`~elasticjoint.errors.ModelError` (``source`` = the file): the file
  is missing or unreadable, is not valid TOML, lacks ``[robot] urdf``, names a
  joint the model lacks, or lacks a model joint with no complete defaults.
* :class:`~elasticjoint.errors.ParameterError` (``name`` = the dotted key,
  e.g. ``joints.j1.stiffness``; the reason names the file): an unknown key, a
  wrong type, a non-finite value, a non-positive inertia, stiffness or
  smoothing velocity, a negative damping or friction.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import ModelError, ParameterError

__all__ = ["Payload", "Sidecar", "load_sidecar"]

DEFAULT_COULOMB_VELOCITY = 0.01
"""Default smoothing velocity [rad/s] of the Coulomb friction term."""

DEFAULT_GRAVITY = (0.0, 0.0, -9.81)
"""Default gravity vector [m/s^2] in the base frame."""

# name -> (required, strictly positive, default)
_SPEC: dict[str, tuple[bool, bool, float]] = {
    "motor_inertia": (True, True, math.nan),
    "stiffness": (True, True, math.nan),
    "damping": (False, False, 0.0),
    "viscous": (False, False, 0.0),
    "coulomb": (False, False, 0.0),
    "coulomb_velocity": (False, True, DEFAULT_COULOMB_VELOCITY),
    "link_viscous": (False, False, 0.0),
    "link_coulomb": (False, False, 0.0),
    "torque_limit": (False, True, math.inf),
}

PARAMETER_NAMES: tuple[str, ...] = tuple(_SPEC)
"""The per-joint keys, in the order of :meth:`Sidecar.arrays`."""

_TOP_KEYS = ("robot", "defaults", "joints", "inertia", "payload", "calibration")
_INERTIA_KEYS = ("mass", "com", "inertia")
_PAYLOAD_KEYS = ("frame", "mass", "com")
_ROBOT_KEYS = ("urdf", "tip_frame", "base_frame", "gravity", "locked")


def _where(source: Any) -> str:
    return f" (in {source})" if source is not None else ""


def _number(name: str, value: Any, source: Any) -> float:
    """A finite float from a TOML value, or ParameterError."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ParameterError(name, value, f"must be a number{_where(source)}")
    x = float(value)
    if not math.isfinite(x):
        raise ParameterError(name, value, f"must be finite{_where(source)}")
    return x


def _check_parameter(name: str, key: str, value: Any, source: Any) -> float:
    x = _number(name, value, source)
    positive = _SPEC[key][1]
    if positive and not x > 0.0:
        raise ParameterError(name, value, f"must be > 0{_where(source)}")
    if not positive and x < 0.0:
        raise ParameterError(name, value, f"must be >= 0{_where(source)}")
    return x


@dataclass(frozen=True)
class JointElasticParameters:
    """The elastic-joint parameters of one joint (Spong's reduced model).

    Attributes:
        motor_inertia: B_i, rotor inertia reflected through the gear to the
            link side (rotor inertia times gear ratio squared) [kg m^2], > 0.
        stiffness: K_i, joint (gear + torque sensor) stiffness [Nm/rad], > 0.
        damping: D_J,i, damping across the spring [Nms/rad], >= 0.
        viscous: motor-side viscous friction [Nms/rad], >= 0.
        coulomb: motor-side Coulomb friction [Nm], >= 0.
        coulomb_velocity: smoothing velocity of the Coulomb term (e.g.
            ``coulomb * tanh(dtheta / coulomb_velocity)``) [rad/s], > 0.
        link_viscous: link-side viscous friction [Nms/rad], >= 0.
        link_coulomb: link-side Coulomb friction [Nm], >= 0 (smoothed with
            ``coulomb_velocity``).
        torque_limit: the motor torque saturates at ``+-torque_limit`` [Nm], > 0
            (default: none, infinite).
    """

    motor_inertia: float
    stiffness: float
    damping: float = 0.0
    viscous: float = 0.0
    coulomb: float = 0.0
    coulomb_velocity: float = DEFAULT_COULOMB_VELOCITY
    link_viscous: float = 0.0
    link_coulomb: float = 0.0
    torque_limit: float = math.inf

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "torque_limit" and value == math.inf:
                continue  # the default: no limit (a file gives a finite number)
            object.__setattr__(self, f.name, _check_parameter(f.name, f.name, value, None))


@dataclass(frozen=True)
class BodyInertia:
    """Inertial parameters of the rigid body one joint moves (every link fixed to it).

    Attributes:
        mass: [kg], > 0.
        com: centre of mass in the joint's frame [m].
        inertia: ``(ixx, ixy, ixz, iyy, iyz, izz)`` about the centre of mass,
            in the joint frame's axes [kg m^2].
    """

    mass: float
    com: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Payload:
    """A point mass fixed to a frame (a tool or a grasped object).

    Attributes:
        frame: the frame it is fixed to.
        mass: [kg], >= 0.
        com: its position in the frame's axes [m].
    """

    frame: str
    mass: float
    com: tuple[float, float, float]


@dataclass(frozen=True)
class Sidecar:
    """A loaded sidecar file.

    Attributes:
        path: the file it was read from (absolute), or None.
        urdf: the ``[robot] urdf`` value as written (see :meth:`urdf_path`).
        tip_frame: the default tool-tip frame, or None.
        base_frame: the base frame, or None.
        gravity: gravity vector [m/s^2].
        locked: joint name -> locked position [rad or m].
        joints: joint name -> parameters, for the joints the file lists (with
            ``[defaults]`` merged in), in file order.
        defaults: the ``[defaults]`` values (possibly partial).
        inertia: joint name -> :class:`BodyInertia` replacing the URDF's
            inertial parameters of the body that joint moves.
        payload: a point mass at a frame, or None.
        calibration: the free-form ``[calibration]`` table (how it was identified).
    """

    path: Path | None
    urdf: str
    tip_frame: str | None
    base_frame: str | None
    gravity: tuple[float, float, float]
    locked: Mapping[str, float] = field(hash=False)
    joints: Mapping[str, JointElasticParameters] = field(hash=False)
    defaults: Mapping[str, float] = field(hash=False, default_factory=dict)
    inertia: Mapping[str, BodyInertia] = field(hash=False, default_factory=dict)
    payload: Payload | None = None
    calibration: Mapping[str, Any] = field(hash=False, default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "inertia", MappingProxyType(dict(self.inertia)))
        object.__setattr__(self, "calibration", MappingProxyType(dict(self.calibration)))
        object.__setattr__(self, "locked", MappingProxyType(dict(self.locked)))
        object.__setattr__(self, "joints", MappingProxyType(dict(self.joints)))
        object.__setattr__(self, "defaults", MappingProxyType(dict(self.defaults)))

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The joints the file lists, in file order."""
        return tuple(self.joints)

    def urdf_path(self, package_dirs: Iterable[str] = ()) -> Path:
        """The URDF file: ``urdf`` resolved relative to the sidecar's directory,
        or through ``package_dirs`` for a ``package://`` URI.

        Raises:
            ModelError: a ``package://`` URI no directory resolves.
        """
        from .catalog import resolve_resource

        base = self.path.parent if self.path is not None else Path(".")
        return resolve_resource(self.urdf, package_dirs, base)

    def parameters(self, joint: str) -> JointElasticParameters:
        """The parameters of ``joint``: its own, or the defaults if the file has
        no table for it.

        Raises:
            ModelError: no table for the joint and the defaults lack a required
                key.
        """
        found = self.joints.get(joint)
        if found is not None:
            return found
        missing = [k for k, (req, _, _) in _SPEC.items() if req and k not in self.defaults]
        if missing:
            raise ModelError(
                f"joint {joint!r} of the model has no [joints.{joint}] table in "
                f"{self.path} and [defaults] does not give {', '.join(missing)}",
                source=self.path,
            )
        return JointElasticParameters(**self.defaults)

    def arrays(self, joint_names: Sequence[str]) -> dict[str, np.ndarray]:
        """The parameters as float arrays ordered like ``joint_names`` (the
        model's active joints).

        Returns:
            keys motor_inertia, stiffness, damping, viscous, coulomb,
            coulomb_velocity, torque_limit (inf: none); each an array of shape
            (len(joint_names),).

        Raises:
            ParameterError: ``joint_names`` has a duplicate.
            ModelError: the file lists a joint not in ``joint_names`` (or
                locks one that is), or a model joint is missing and the
                defaults are incomplete.
        """
        names = [str(n) for n in joint_names]
        seen: set[str] = set()
        for n in names:
            if n in seen:
                raise ParameterError("joint_names", list(joint_names), f"{n!r} appears twice")
            seen.add(n)
        extra = [j for j in self.joints if j not in seen]
        if extra:
            raise ModelError(
                f"{self.path}: joint(s) {', '.join(map(repr, extra))} not in the model "
                f"(model joints: {', '.join(names) or 'none'})",
                source=self.path,
            )
        locked_active = [j for j in self.locked if j in seen]
        if locked_active:
            raise ModelError(
                f"{self.path}: joint(s) {', '.join(map(repr, locked_active))} are locked in "
                f"[robot.locked] but active in the model",
                source=self.path,
            )
        params = [self.parameters(n) for n in names]
        return {
            key: np.array([getattr(p, key) for p in params], dtype=float) for key in PARAMETER_NAMES
        }


def _table(name: str, value: Any, source: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ParameterError(name, value, f"must be a TOML table{_where(source)}")
    return value


def _reject_unknown(prefix: str, table: Mapping[str, Any], allowed: Iterable[str], src: Any):
    allowed = tuple(allowed)
    for key, value in table.items():
        if key not in allowed:
            raise ParameterError(
                f"{prefix}{key}", value, f"unknown key; allowed: {', '.join(allowed)}{_where(src)}"
            )


def _joint_values(prefix: str, table: Mapping[str, Any], source: Any) -> dict[str, float]:
    _reject_unknown(prefix, table, PARAMETER_NAMES, source)
    return {k: _check_parameter(f"{prefix}{k}", k, v, source) for k, v in table.items()}


def _numbers(name: str, value: Any, count: int, source: Any) -> tuple[float, ...]:
    if not isinstance(value, list) or len(value) != count:
        raise ParameterError(name, value, f"must be a list of {count} numbers{_where(source)}")
    return tuple(_number(f"{name}[{i}]", v, source) for i, v in enumerate(value))


def _string(name: str, value: Any, source: Any) -> str:
    if not isinstance(value, str) or not value:
        raise ParameterError(name, value, f"must be a non-empty string{_where(source)}")
    return value


def load_sidecar(path: str | Path) -> Sidecar:
    """Read and check a sidecar TOML file.

    Raises:
        ModelError: the file is missing, unreadable or not TOML, or lacks
            ``[robot] urdf``, or locks a joint it also lists in ``[joints]``.
        ParameterError: an unknown key or a bad value (see the module doc).
    """
    p = Path(path).expanduser()
    if not p.is_file():
        raise ModelError(f"sidecar file not found: {p}", source=str(p))
    p = p.resolve()
    try:
        with p.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{p}: not valid TOML: {exc}", source=str(p)) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{p}: cannot read: {exc}", source=str(p)) from exc
    src = str(p)

    _reject_unknown("", data, _TOP_KEYS, src)
    if "robot" not in data:
        raise ModelError(f"{p}: no [robot] table (it must give at least urdf)", source=src)
    robot = _table("robot", data["robot"], src)
    _reject_unknown("robot.", robot, _ROBOT_KEYS, src)
    if "urdf" not in robot:
        raise ModelError(f"{p}: [robot] has no urdf key", source=src)
    urdf = _string("robot.urdf", robot["urdf"], src)
    tip = _string("robot.tip_frame", robot["tip_frame"], src) if "tip_frame" in robot else None
    base = _string("robot.base_frame", robot["base_frame"], src) if "base_frame" in robot else None

    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    if "gravity" in robot:
        g = robot["gravity"]
        if not isinstance(g, list) or len(g) != 3:
            raise ParameterError("robot.gravity", g, f"must be a list of 3 numbers{_where(src)}")
        gx, gy, gz = (_number(f"robot.gravity[{i}]", v, src) for i, v in enumerate(g))
        gravity = (gx, gy, gz)

    locked: dict[str, float] = {}
    if "locked" in robot:
        for jname, v in _table("robot.locked", robot["locked"], src).items():
            locked[jname] = _number(f"robot.locked.{jname}", v, src)

    defaults = _joint_values("defaults.", _table("defaults", data.get("defaults", {}), src), src)

    joints: dict[str, JointElasticParameters] = {}
    for jname, jt in _table("joints", data.get("joints", {}), src).items():
        prefix = f"joints.{jname}."
        values = {**defaults, **_joint_values(prefix, _table(f"joints.{jname}", jt, src), src)}
        for key, (required, _, _) in _SPEC.items():
            if required and key not in values:
                raise ParameterError(
                    f"{prefix}{key}", None, f"missing, and not in [defaults]{_where(src)}"
                )
        if jname in locked:
            raise ModelError(
                f"{p}: joint {jname!r} is both locked in [robot.locked] and listed in [joints]",
                source=src,
            )
        joints[jname] = JointElasticParameters(**values)

    inertia: dict[str, BodyInertia] = {}
    for jname, it in _table("inertia", data.get("inertia", {}), src).items():
        prefix = f"inertia.{jname}."
        it = _table(f"inertia.{jname}", it, src)
        _reject_unknown(prefix, it, _INERTIA_KEYS, src)
        for key in _INERTIA_KEYS:
            if key not in it:
                raise ParameterError(f"{prefix}{key}", None, f"missing{_where(src)}")
        mass = _number(f"{prefix}mass", it["mass"], src)
        if not mass > 0.0:
            raise ParameterError(f"{prefix}mass", it["mass"], f"must be > 0{_where(src)}")
        com = _numbers(f"{prefix}com", it["com"], 3, src)
        inertia_values = _numbers(f"{prefix}inertia", it["inertia"], 6, src)
        inertia[jname] = BodyInertia(mass, com, inertia_values)  # type: ignore[arg-type]

    payload: Payload | None = None
    if "payload" in data:
        pt = _table("payload", data["payload"], src)
        _reject_unknown("payload.", pt, _PAYLOAD_KEYS, src)
        for key in _PAYLOAD_KEYS:
            if key not in pt:
                raise ParameterError(f"payload.{key}", None, f"missing{_where(src)}")
        pmass = _number("payload.mass", pt["mass"], src)
        if pmass < 0.0:
            raise ParameterError("payload.mass", pt["mass"], f"must be >= 0{_where(src)}")
        payload = Payload(_string("payload.frame", pt["frame"], src), pmass, _numbers("payload.com", pt["com"], 3, src))  # type: ignore[arg-type]
    calibration = _table("calibration", data.get("calibration", {}), src)

    if not joints and not defaults:
        raise ModelError(f"{p}: no [joints.<name>] tables and no [defaults]", source=src)

    return Sidecar(
        path=p,
        urdf=urdf,
        tip_frame=tip,
        base_frame=base,
        gravity=gravity,
        locked=locked,
        joints=joints,
        defaults=defaults,
        inertia=inertia,
        payload=payload,
        calibration=calibration,
    )
