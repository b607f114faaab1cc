"""Points on a robot's collision geometry (from its URDF), drawn uniformly by area.

A campaign strikes the robot where it can be struck: on the surface of the
collision geometry Pinocchio reads from the URDF
(:func:`pinocchio.buildGeomFromUrdf`). Every geometry object fixed to a moving
joint is split into surface patches with their areas: the faces of a box, the
side and caps of a cylinder, the triangles of a mesh, a sphere. A draw picks
a link, then a patch by area, then a point uniformly on it, and returns the
point and its outward normal in the axes of the link's frame (the frame a
:class:`~elasticjoint.simulation.point_forces.PointForce` is given in).
"""

from __future__ import annotations

from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from ..model.geometry import geometry_model
from ..model.robot import ElasticRobot

__all__ = ["SurfacePoint", "LinkSurfaces"]


@dataclass(frozen=True)
class SurfacePoint:
    """A point on a link's collision surface.

    Attributes:
        link: the frame the point is fixed to (the geometry's parent frame).
        joint: the 1-based index of the joint that moves the link (the link a
            momentum residual's isolation should name).
        offset: the point in the frame's axes [m].
        normal: the outward unit normal in the frame's axes.
    """

    link: str
    joint: int
    offset: tuple[float, float, float]
    normal: tuple[float, float, float]


class _Patches:
    """The surface of one geometry object as weighted patches, in the link frame's axes."""

    def __init__(self, geometry: object, to_frame: pin.SE3) -> None:
        self.R = to_frame.rotation
        self.p = to_frame.translation
        self.kind, self.data, self.areas = _patches(geometry)

    @property
    def area(self) -> float:
        return float(self.areas.sum())

    def draw(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        i = int(rng.choice(self.areas.size, p=self.areas / self.areas.sum()))
        point, normal = _draw_patch(self.kind, self.data, i, rng)
        return self.R @ point + self.p, self.R @ normal


def _patches(g: object) -> tuple[str, object, np.ndarray]:
    if isinstance(g, coal.Box):
        h = np.asarray(g.halfSide, dtype=float)
        faces = [(axis, sign) for axis in range(3) for sign in (-1.0, 1.0)]
        areas = np.array([4.0 * np.prod(np.delete(h, axis)) for axis, _ in faces])
        return "box", (h, faces), areas
    if isinstance(g, coal.Cylinder):
        r, hl = float(g.radius), float(g.halfLength)
        return "cylinder", (r, hl), np.array([2.0 * np.pi * r * 2.0 * hl, np.pi * r**2, np.pi * r**2])
    if isinstance(g, coal.Capsule):
        r, hl = float(g.radius), float(g.halfLength)
        return "capsule", (r, hl), np.array([2.0 * np.pi * r * 2.0 * hl, 2.0 * np.pi * r**2, 2.0 * np.pi * r**2])
    if isinstance(g, coal.Sphere):
        return "sphere", float(g.radius), np.array([4.0 * np.pi * float(g.radius) ** 2])
    if isinstance(g, coal.BVHModelBase):
        v = np.asarray(g.vertices(), dtype=float)
        tris = np.array([[g.tri_indices(i)[k] for k in range(3)] for i in range(g.num_tris)], dtype=np.int64)
        a, b, c = v[tris[:, 0]], v[tris[:, 1]], v[tris[:, 2]]
        cross = np.cross(b - a, c - a)
        areas = 0.5 * np.linalg.norm(cross, axis=1)
        keep = areas > 0.0
        # outward normals: the mesh's winding may be either way; orient away from the centroid
        centre = v.mean(axis=0)
        n = cross[keep] / np.linalg.norm(cross[keep], axis=1)[:, None]
        flip = np.einsum("ij,ij->i", n, (a[keep] + b[keep] + c[keep]) / 3.0 - centre) < 0.0
        n[flip] *= -1.0
        return "mesh", (a[keep], b[keep], c[keep], n), areas[keep]
    raise ModelError(f"collision geometry of type {type(g).__name__} is not supported for contact points", type(g).__name__)


def _draw_patch(kind: str, data: object, i: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    if kind == "box":
        h, faces = data  # type: ignore[misc]
        axis, sign = faces[i]
        point = rng.uniform(-h, h)
        point[axis] = sign * h[axis]
        normal = np.zeros(3)
        normal[axis] = sign
        return point, normal
    if kind in ("cylinder", "capsule"):
        r, hl = data  # type: ignore[misc]
        if i == 0:
            phi, z = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(-hl, hl)
            normal = np.array([np.cos(phi), np.sin(phi), 0.0])
            return np.array([r * normal[0], r * normal[1], z]), normal
        sign = -1.0 if i == 1 else 1.0
        if kind == "cylinder":  # a disc, uniform by area
            rho, phi = r * np.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * np.pi)
            return np.array([rho * np.cos(phi), rho * np.sin(phi), sign * hl]), np.array([0.0, 0.0, sign])
        u = _unit(rng)
        u[2] = sign * abs(u[2])
        return np.array([r * u[0], r * u[1], sign * hl + r * u[2]]), u
    if kind == "sphere":
        u = _unit(rng)
        return float(data) * u, u  # type: ignore[arg-type]
    a, b, c, n = data  # type: ignore[misc]
    s, t = rng.uniform(), rng.uniform()
    if s + t > 1.0:
        s, t = 1.0 - s, 1.0 - t
    return a[i] + s * (b[i] - a[i]) + t * (c[i] - a[i]), n[i].copy()


def _unit(rng: np.random.Generator) -> np.ndarray:
    u = rng.standard_normal(3)
    return u / np.linalg.norm(u)


class LinkSurfaces:
    """The collision surfaces of a robot's moving links, by link frame.

    Args:
        robot: a robot loaded from a URDF (:func:`~elasticjoint.model.loading.load_robot`).

    Raises:
        ModelError: the robot has no URDF, its collision geometry cannot be
            loaded, or no geometry is fixed to a moving joint.
    """

    def __init__(self, robot: ElasticRobot) -> None:
        gm = geometry_model(robot, "collision")
        model = robot.model
        by_link: dict[str, list[_Patches]] = {}
        joints: dict[str, int] = {}
        for g in gm.geometryObjects:
            if g.parentJoint == 0:  # fixed to the base: a force there moves nothing
                continue
            frame = model.frames[g.parentFrame]
            to_frame = frame.placement.inverse() * g.placement  # geometry -> link frame
            by_link.setdefault(frame.name, []).append(_Patches(g.geometry, to_frame))
            joints[frame.name] = int(g.parentJoint)
        if not by_link:
            raise ModelError(f"robot {robot.name!r} has no collision geometry on a moving link", robot.name)
        self.robot = robot
        self.links: tuple[str, ...] = tuple(by_link)
        self.joints = joints
        self._patches = by_link

    def area(self, link: str) -> float:
        """The collision surface area of a link [m^2]."""
        return sum(p.area for p in self._patches[link])

    def draw(self, rng: np.random.Generator, link: str | None = None) -> SurfacePoint:
        """A point uniformly on a link's surface (a link drawn uniformly when None)."""
        if link is None:
            link = self.links[int(rng.integers(len(self.links)))]
        patches = self._patches[link]
        areas = np.array([p.area for p in patches])
        patch = patches[int(rng.choice(len(patches), p=areas / areas.sum()))]
        point, normal = patch.draw(rng)
        return SurfacePoint(
            link, self.joints[link], tuple(float(x) for x in point), tuple(float(x) for x in normal)  # type: ignore[arg-type]
        )
