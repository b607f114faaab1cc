"""Obstacles in the world: a coal shape, a placement or a motion, and the body region it stands for.

An :class:`Obstacle` is a sphere, capsule or box (a hand, a forearm, a head,
a chest, a table) with the contact law of a body region
(:mod:`~elasticjoint.bodies.regions`): its effective stiffness, its effective
mass and its permissible forces. Its ``kind`` says how it moves:

* ``"transient"``: a free body of the region's effective mass, pushed by the
  contact force (and nothing else), starting at ``velocity``;
* ``"clamped"``: pinned; it stays at its placement or moves with the
  prescribed constant ``velocity`` whatever the contact force (a hand held
  against a table, a table itself).

An obstacle without a region (a table) needs its own ``stiffness``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from ..errors import ParameterError
from .regions import CONTACT_KINDS, BodyRegion, body_region

__all__ = ["Sphere", "Capsule", "Box", "Obstacle"]


def _positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
        raise ParameterError(name, value, "must be a finite length > 0 [m]")
    return float(value)


@dataclass(frozen=True)
class Sphere:
    """A sphere of ``radius`` [m] about the obstacle's origin."""

    radius: float

    def __post_init__(self) -> None:
        _positive("radius", self.radius)

    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape."""
        return coal.Sphere(self.radius)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the origin that holds the shape."""
        return self.radius


@dataclass(frozen=True)
class Capsule:
    """A capsule of ``radius`` [m] whose axis, ``length`` [m] between the cap centres, is the local z."""

    radius: float
    length: float

    def __post_init__(self) -> None:
        _positive("radius", self.radius)
        _positive("length", self.length)

    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape (coal's ``Capsule(radius, lz)``: axis along z)."""
        return coal.Capsule(self.radius, self.length)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the origin that holds the shape."""
        return self.radius + 0.5 * self.length


@dataclass(frozen=True)
class Box:
    """A box of edge lengths ``size`` [m] (x, y, z) centred on the origin."""

    size: tuple[float, float, float]

    def __post_init__(self) -> None:
        s = tuple(float(x) for x in self.size)
        if len(s) != 3:
            raise ParameterError("size", self.size, "must be 3 edge lengths [m]")
        for x in s:
            _positive("size", x)
        object.__setattr__(self, "size", s)

    def geometry(self) -> coal.CollisionGeometry:
        """The coal shape."""
        return coal.Box(*self.size)

    @property
    def bounding_radius(self) -> float:
        """Radius [m] of a sphere about the origin that holds the shape."""
        return 0.5 * math.sqrt(sum(x * x for x in self.size))


Shape = Sphere | Capsule | Box


def _vector(name: str, value: Any) -> tuple[float, float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParameterError(name, value, "must be 3 finite numbers")
    return tuple(float(x) for x in arr)  # type: ignore[return-value]


@dataclass(frozen=True)
class Obstacle:
    """A body (or a rigid object) in the world that the robot can strike.

    Args:
        name: a label (plots, summaries, the replay).
        shape: :class:`Sphere`, :class:`Capsule` or :class:`Box`.
        position: the origin of the shape in the world at t = 0 [m].
        rpy: its orientation, roll-pitch-yaw [rad].
        region: the body region (a name of :data:`~elasticjoint.bodies.regions.BODY_REGIONS`
            or a :class:`~elasticjoint.bodies.regions.BodyRegion`), or None for an object.
        kind: ``"transient"`` (a free body of the region's effective mass) or
            ``"clamped"`` (pinned, or moving at the prescribed ``velocity``).
        stiffness: the contact stiffness [N/m] (default: the region's).
        mass: the free body's mass [kg] (default: the region's effective mass).
        damping_ratio: the contact damping ``d = 2 zeta sqrt(k m)`` with ``m``
            the body's mass (the region's effective mass for a clamped body);
            the damper never pulls (the normal force is ``max(0, k delta + d delta')``).
        velocity: the free body's initial velocity, or the clamped body's
            constant velocity [m/s].
        color: display colour (0xRRGGBB).
    """

    name: str
    shape: Shape
    position: tuple[float, float, float]
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    region: BodyRegion | str | None = None
    kind: str = "clamped"
    stiffness: float | None = None
    mass: float | None = None
    damping_ratio: float = 0.1
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    color: int = 0xE8B89A
    _rotation: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.shape, (Sphere, Capsule, Box)):
            raise ParameterError("shape", self.shape, "must be a Sphere, Capsule or Box")
        object.__setattr__(self, "position", _vector("position", self.position))
        object.__setattr__(self, "rpy", _vector("rpy", self.rpy))
        object.__setattr__(self, "velocity", _vector("velocity", self.velocity))
        if self.region is not None:
            object.__setattr__(self, "region", body_region(self.region))
        if self.kind not in CONTACT_KINDS:
            raise ParameterError("kind", self.kind, f"must be one of {CONTACT_KINDS}")
        if self.region is None and self.stiffness is None:
            raise ParameterError("stiffness", None, f"obstacle {self.name!r} has no body region: give its stiffness [N/m]")
        if self.stiffness is not None and not (math.isfinite(self.stiffness) and self.stiffness > 0.0):
            raise ParameterError("stiffness", self.stiffness, "must be a finite stiffness > 0 [N/m]")
        if self.kind == "transient" and self.region is None and self.mass is None:
            raise ParameterError("mass", None, f"free obstacle {self.name!r} has no body region: give its mass [kg]")
        if self.mass is not None and not (math.isfinite(self.mass) and self.mass > 0.0):
            raise ParameterError("mass", self.mass, "must be a finite mass > 0 [kg]")
        if not (math.isfinite(self.damping_ratio) and self.damping_ratio >= 0.0):
            raise ParameterError("damping_ratio", self.damping_ratio, "must be finite and >= 0")
        rot = pin.rpy.rpyToMatrix(*self.rpy)
        rot.setflags(write=False)
        object.__setattr__(self, "_rotation", rot)

    @property
    def rotation(self) -> np.ndarray:
        """World orientation of the shape (3, 3), read-only."""
        return self._rotation

    @property
    def contact_stiffness(self) -> float:
        """``k`` [N/m]."""
        return float(self.stiffness if self.stiffness is not None else self.region.stiffness)  # type: ignore[union-attr]

    @property
    def free(self) -> bool:
        """True for a free (transient) body."""
        return self.kind == "transient"

    @property
    def body_mass(self) -> float | None:
        """The body's mass [kg]: the given one, else the region's effective mass (None: an object without region)."""
        if self.mass is not None:
            return float(self.mass)
        return None if self.region is None else float(self.region.effective_mass)

    @property
    def contact_damping(self) -> float:
        """``d = 2 zeta sqrt(k m)`` [Ns/m] (zero without a mass)."""
        m = self.body_mass
        return 0.0 if m is None else 2.0 * self.damping_ratio * math.sqrt(self.contact_stiffness * m)

    @property
    def permissible_force(self) -> float | None:
        """The region's permissible force [N] for this obstacle's kind (None without region)."""
        return None if self.region is None else self.region.permissible_force(self.kind)

    def position_at(self, t: float) -> np.ndarray:
        """Where a clamped obstacle's origin is at ``t`` [m] (its prescribed motion)."""
        return np.asarray(self.position) + t * np.asarray(self.velocity)
