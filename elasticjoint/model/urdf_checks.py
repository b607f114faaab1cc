"""Checks of a URDF file at load time, with errors that name the broken element.

Pinocchio loads some broken descriptions without a word, and the run then
fails far from the cause: a moving link of zero mass makes the mass matrix
singular and the simulation stops with "plant step too large"; a mesh that
does not exist shows only when the robot is drawn. Other faults Pinocchio
refuses with a message that names no element (a revolute joint without
``<limit>``: "does not contain a valid URDF model"). :func:`check_urdf` finds
them first and raises a :class:`~elasticjoint.errors.ModelError` naming the
link, joint or file.

The file is parsed with ``yourdfpy`` (``load_meshes=False``, no scene graph):
it keeps the raw URDF elements with their names (the link of each
``<inertial>``, the joint of each ``<limit>``, the URI of each ``<mesh>``),
which Pinocchio's model does not, since it merges links joined by fixed joints
into one body and drops the geometry. It also hands them over already
converted (origins as 4x4 matrices, inertia tensors as 3x3 arrays), which
hand-written XML reading would repeat. The price is its import (it brings
trimesh, about 0.8 s once per process), paid at the first robot loaded.

What is checked, and why:

* **Mass and inertia of the moving bodies.** Every link joined to its parent
  by a revolute or prismatic joint carries, with the links fixed to it (they
  move as one rigid body, which is how Pinocchio merges them), a mass > 0. A
  locked joint (``locked_joints``) counts as fixed. Every ``<inertial>`` of
  such a body has a mass > 0 and an inertia tensor that is symmetric positive
  definite and satisfies the triangle inequality of its principal moments
  (``I1 + I2 >= I3``, which any real mass distribution does). A negative mass
  is refused wherever it is. Links that never move (the base and what is fixed
  to it) are not checked: they do not enter the dynamics.
* **Joint limits.** A revolute or prismatic joint needs a ``<limit>`` element:
  the URDF format requires it and Pinocchio refuses the file without it
  (``continuous`` joints do not need one). Its values are not needed to load
  or to simulate: the dynamics never read them. They are needed only by the
  parts that use them, and those check them where they use them:
  :func:`require_limits` raises for the joints whose position range (a
  trajectory check) or effort limit (torque limits) is missing. Nothing warns
  at load time, since a robot that is only simulated needs no limits.
* **Mesh files.** Every ``<mesh filename>`` of a ``<visual>`` or
  ``<collision>`` names an existing file. Relative and ``file://`` paths are
  always checked; ``package://`` URIs only when ``package_dirs`` are given
  (without them nothing resolves them, and the dynamics need no mesh).
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ModelError, ParameterError

if TYPE_CHECKING:
    from .robot import ElasticRobot

__all__ = ["check_urdf", "joint_limits"]

_MOVING = ("revolute", "prismatic", "continuous")
_NEED_LIMIT = ("revolute", "prismatic")
#: What :func:`require_limits` can ask for: the position range or the effort limit.
LIMIT_KINDS = ("position", "effort")
_RTOL = 1e-9  # relative tolerance of the definiteness check (round-off of the URDF's decimals)
_TRIANGLE_RTOL = 1e-6  # relative tolerance of the triangle inequality
_ATOL = 1e-12  # [kg m^2] moments below it count as zero (1 g at 30 um from its axis)


@dataclass(frozen=True)
class JointLimits:
    """The ``<limit>`` of one URDF joint, as written (None where an attribute is missing).

    Attributes:
        joint: the joint's name.
        type: the joint's URDF type.
        lower: lower position limit [rad or m], or None.
        upper: upper position limit [rad or m], or None.
        effort: effort limit [Nm or N], or None.
        velocity: velocity limit [rad/s or m/s], or None.
    """

    joint: str
    type: str
    lower: float | None
    upper: float | None
    effort: float | None
    velocity: float | None

    @property
    def has_position_range(self) -> bool:
        """True if ``lower < upper`` are both given (a range to check a trajectory against)."""
        return self.lower is not None and self.upper is not None and self.lower < self.upper

    @property
    def has_effort(self) -> bool:
        """True if a positive effort limit is given."""
        return self.effort is not None and self.effort > 0.0


def _parse(path: Path) -> Any:
    try:
        import yourdfpy
    except ImportError as exc:  # pragma: no cover - a runtime dependency
        raise ImportError("elasticjoint needs yourdfpy to check URDF files: pip install yourdfpy") from exc
    try:
        return yourdfpy.URDF.load(str(path), load_meshes=False, build_scene_graph=False,
                                  load_collision_meshes=False, build_collision_scene_graph=False)
    except Exception as exc:  # lxml and yourdfpy raise many kinds on a broken file
        what = f"an element lacks the attribute {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ModelError(f"cannot read URDF {str(path)!r}: {what}", path) from exc


def check_urdf(
    path: str | Path,
    *,
    package_dirs: Iterable[str | Path] = (),
    locked_joints: Collection[str] = (),
    check_meshes: bool = True,
) -> None:
    """Check a URDF file for what would make the elastic-joint model fail later.

    See the module docstring for what is checked.

    Args:
        path: the URDF file.
        package_dirs: directories that resolve ``package://`` mesh URIs (as
            given to Pinocchio); without them those URIs are not checked.
        locked_joints: names of joints that will be locked (treated as fixed).
        check_meshes: check that the mesh files exist.

    Raises:
        ModelError: the file cannot be parsed; a moving link has no mass, a
            negative mass or an inertia that is not positive definite or breaks
            the triangle inequality (the message names the link and its
            joint); a revolute or prismatic joint has no ``<limit>`` (names the
            joint); a mesh file is missing (names the file, the URI and the
            link). ``source`` is the URDF path.
    """
    path = Path(path)
    urdf = _parse(path)
    robot = urdf.robot
    _check_limits_present(robot, path)
    _check_bodies(robot, path, set(locked_joints))
    if check_meshes:
        _check_meshes(robot, path, [str(d) for d in package_dirs])


def _check_limits_present(robot: Any, path: Path) -> None:
    for joint in robot.joints:
        if joint.type in _NEED_LIMIT and joint.limit is None:
            raise ModelError(
                f"URDF {str(path)!r}: {joint.type} joint {joint.name!r} has no <limit> element; the URDF "
                "format requires one (<limit lower=... upper=... effort=... velocity=.../>), or make it "
                "a 'continuous' joint if it is unbounded",
                path,
            )


def _check_bodies(robot: Any, path: Path, locked: set[str]) -> None:
    links = {link.name: link for link in robot.links}
    children: dict[str, list[Any]] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
    for link in robot.links:
        if _mass(link) < 0.0:
            raise ModelError(
                f"URDF {str(path)!r}: link {link.name!r} has a negative mass ({_mass(link):g} kg)", path
            )

    def rigid_group(root: str) -> list[tuple[str, np.ndarray]]:
        """``root`` and the links fixed to it (through fixed or locked joints), with their
        placements in ``root``'s frame (4x4)."""
        group, stack = [], [(root, np.eye(4))]
        while stack:
            name, placement = stack.pop()
            group.append((name, placement))
            for j in children.get(name, ()):
                if j.type not in _MOVING or j.name in locked:
                    origin = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
                    stack.append((j.child, placement @ origin))
        return group

    for joint in robot.joints:
        if joint.type not in _MOVING or joint.name in locked:
            continue
        group = [(links[n], T) for n, T in rigid_group(joint.child) if n in links]
        where = f"URDF {str(path)!r}: link {joint.child!r} (moved by joint {joint.name!r})"
        fixed = [link.name for link, _ in group[1:]]
        if sum(_mass(link) for link, _ in group) <= 0.0:
            also = f" nor the links fixed to it ({', '.join(fixed)})" if fixed else ""
            what = "has no <inertial>" if links[joint.child].inertial is None else "has zero mass"
            raise ModelError(
                f"{where} {what}{also}: a moving body needs a mass > 0 and a positive-definite inertia, "
                "else its mass matrix is singular",
                path,
            )
        for link, _ in group:
            if _mass(link) > 0.0:
                label = where if link.name == joint.child else (
                    f"URDF {str(path)!r}: link {link.name!r} (fixed to {joint.child!r}, moved by joint {joint.name!r})"
                )
                # a link fixed to another may be a point mass; the body they form may not
                _check_tensor(_inertia(link, label), label, path, point_mass_allowed=len(group) > 1)
        if len(group) > 1:
            _check_tensor(_body_inertia(group), f"{where} with the links fixed to it ({', '.join(fixed)})",
                          path, point_mass_allowed=False)


def _mass(link: Any) -> float:
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return 0.0
    return float(inertial.mass)


def _inertia(link: Any, where: str) -> np.ndarray:
    """The link's inertia tensor about its centre of mass, in its ``<inertial>`` frame [kg m^2]."""
    inertia = link.inertial.inertia
    if inertia is None:
        raise ModelError(f"{where}: a mass but no <inertia>", where)
    return np.asarray(inertia, dtype=float)


def _body_inertia(group: list[tuple[Any, np.ndarray]]) -> np.ndarray:
    """The inertia about the common centre of mass of links moving as one body, in the first's frame."""
    parts = []
    for link, placement in group:
        m = _mass(link)
        if m <= 0.0:
            continue
        origin = link.inertial.origin
        T = placement @ (np.eye(4) if origin is None else np.asarray(origin, dtype=float))
        R = T[:3, :3]
        parts.append((m, T[:3, 3], R @ np.asarray(link.inertial.inertia, dtype=float) @ R.T))
    total = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / total
    out = np.zeros((3, 3))
    for m, c, inertia in parts:
        d = c - com
        out += inertia + m * (float(d @ d) * np.eye(3) - np.outer(d, d))
    return out


def _check_tensor(tensor: np.ndarray, where: str, source: Path, *, point_mass_allowed: bool) -> None:
    """Symmetric, positive definite (or zero: a point mass, where allowed), triangle inequality."""
    finite = bool(np.all(np.isfinite(tensor)))
    scale = float(np.abs(tensor).max(initial=0.0)) if finite else 0.0
    if not finite or not np.allclose(tensor, tensor.T, rtol=0.0, atol=_RTOL * scale):
        raise ModelError(f"{where}: inertia {tensor.tolist()} is not a finite symmetric matrix", source)
    if scale <= _ATOL and point_mass_allowed:
        return
    moments = np.linalg.eigvalsh(0.5 * (tensor + tensor.T))
    if point_mass_allowed:
        bad, kind = moments[0] < -_RTOL * scale - _ATOL, "positive semi-definite"
    else:
        bad, kind = moments[0] <= _RTOL * scale + _ATOL, "positive definite"
    if bad:
        raise ModelError(f"{where}: inertia is not {kind} (principal moments {_list(moments)} kg m^2)", source)
    if moments[0] + moments[1] < moments[2] * (1.0 - _TRIANGLE_RTOL) - _ATOL:
        raise ModelError(
            f"{where}: inertia breaks the triangle inequality I1 + I2 >= I3 (principal moments "
            f"{_list(moments)} kg m^2): no mass distribution has it",
            source,
        )


def _list(x: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in x) + ")"


def _check_meshes(robot: Any, path: Path, package_dirs: list[str]) -> None:
    from .catalog import resolve_resource

    for link in robot.links:
        for kind, elements in (("visual", link.visuals), ("collision", link.collisions)):
            for element in elements:
                geometry = element.geometry
                mesh = None if geometry is None else geometry.mesh
                if mesh is None or not mesh.filename:
                    continue
                uri = mesh.filename
                if uri.startswith("package:///"):  # read by Pinocchio as package://
                    uri = "package://" + uri[len("package:///"):]
                if uri.startswith("package://") and not package_dirs:
                    continue
                try:
                    file = resolve_resource(uri, package_dirs, path.parent)
                except ModelError:
                    file = None
                if file is None or not file.is_file():
                    tried = f" (package_dirs: {', '.join(package_dirs)})" if uri.startswith("package://") else ""
                    shown = uri if file is None else f"{uri} -> {file}"
                    raise ModelError(
                        f"URDF {str(path)!r}: mesh file of a {kind} of link {link.name!r} not found: "
                        f"{shown}{tried}",
                        path,
                    )


def joint_limits(path: str | Path) -> dict[str, JointLimits]:
    """The ``<limit>`` of every revolute, prismatic and continuous joint of a URDF, by joint name.

    A joint without ``<limit>`` has every value None.

    Raises:
        ModelError: the file cannot be parsed.
    """
    path = Path(path)
    out: dict[str, JointLimits] = {}
    for joint in _parse(path).robot.joints:
        if joint.type not in _MOVING:
            continue
        lim = joint.limit
        values = {k: (None if lim is None else getattr(lim, k)) for k in ("lower", "upper", "effort", "velocity")}
        out[joint.name] = JointLimits(
            joint.name, joint.type, **{k: (None if v is None else float(v)) for k, v in values.items()}
        )
    return out


def require_limits(robot: ElasticRobot, kind: str, purpose: str, joints: Iterable[str] | None = None) -> None:
    """Raise if some joints of ``robot`` lack the URDF limits ``purpose`` needs.

    For the parts that use limits: a trajectory check needs the position range
    (``kind="position"``: ``lower < upper``), torque limits need the effort
    limit (``kind="effort"``: ``effort > 0``). A robot built without a URDF
    file, or a joint read from a ``continuous`` joint, has none.

    Args:
        robot: the robot (its :attr:`~elasticjoint.model.robot.ElasticRobot.urdf_path` is read).
        kind: ``"position"`` or ``"effort"``.
        purpose: what needs them, for the message (e.g. ``"the torque limits"``).
        joints: the joints to check (default: all of the robot's).

    Raises:
        ModelError: a joint lacks the limit (the message names the joints and
            the purpose), or the robot has no URDF file.
        ParameterError: an unknown ``kind``.
    """
    if kind not in LIMIT_KINDS:
        raise ParameterError("kind", kind, f"must be one of {LIMIT_KINDS}")
    names = tuple(robot.joint_names if joints is None else joints)
    if robot.urdf_path is None:
        raise ModelError(f"{purpose} need the URDF {kind} limits, and robot {robot.name!r} has no URDF file",
                         robot.name)
    limits: Mapping[str, JointLimits] = joint_limits(robot.urdf_path)
    attr = "has_position_range" if kind == "position" else "has_effort"
    missing = [j for j in names if j not in limits or not getattr(limits[j], attr)]
    if missing:
        what = "a range lower < upper" if kind == "position" else "an effort > 0"
        raise ModelError(
            f"{purpose} need the {kind} limits of the URDF, and joints {missing} of {str(robot.urdf_path)!r} "
            f"have none ({what} in <limit>)",
            robot.urdf_path,
        )
