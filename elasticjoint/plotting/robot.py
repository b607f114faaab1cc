"""The robot drawn at one configuration from its URDF geometry (the report's Fig. 3).

The shapes come from Pinocchio's geometry model of the URDF
(``pinocchio.buildGeomFromUrdf``, visual or collision) placed by
``updateGeometryPlacements``: cylinders (the 3R elbow's links), boxes,
spheres, capsules and meshes. Each shape is a matplotlib artist with the gid
``"geometry:<name>"``; a cylinder or capsule also has its axis drawn as a line
(gid ``"axis:<name>"``) between the centres of its two end faces, and the rims
of those faces (gids ``"rim:<name>:lower"`` and ``"rim:<name>:upper"``). The joint
origins and the tool tip are marked (gids ``"joints"`` and ``"tip"``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import ParameterError
from ..model.geometry import GEOMETRY_KINDS, geometry_model
from .figure import figure_grid

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..model.robot import ElasticRobot

__all__ = ["plot_robot", "robot_geometry"]

_FACE = (0.95, 0.45, 0.10)  # the elbow3r's link colour
_SIDES = 32  # facets around a cylinder
_MAX_TRIANGLES = 4000  # per mesh; larger meshes are drawn with every k-th triangle


def robot_geometry(robot: ElasticRobot, q: Any, kind: str = "visual") -> list[dict[str, Any]]:
    """The URDF's shapes of ``kind`` placed at configuration ``q``, in the world frame.

    Args:
        robot: a robot loaded from a URDF.
        q: link positions [rad or m], shape (n,).
        kind: ``"visual"`` or ``"collision"``.

    Returns:
        One dict per shape: ``name``, ``type`` (``"cylinder"``, ``"box"``,
        ``"sphere"``, ``"capsule"``, ``"mesh"``...), ``placement`` (4x4, the
        shape's frame in the world), ``rgba`` and the shape's sizes [m]:
        ``radius`` and ``length`` (cylinder, capsule), ``size`` (box, full
        edges), ``radius`` (sphere), ``vertices`` (V, 3) and ``triangles``
        (T, 3) in the world frame (mesh).

    Raises:
        ModelError: the robot has no URDF file or its geometry cannot be read.
        ParameterError: a bad ``kind`` or ``q``.
    """
    import pinocchio as pin

    if kind not in GEOMETRY_KINDS:
        raise ParameterError("kind", kind, f"must be one of {GEOMETRY_KINDS}")
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.n,) or not np.all(np.isfinite(q)):
        raise ParameterError("q", q.tolist(), f"must be {robot.n} finite link positions")
    geom = geometry_model(robot, kind)
    data = robot.model.createData()
    gdata = geom.createData()
    pin.updateGeometryPlacements(robot.model, data, geom, gdata, q)
    shapes = []
    for obj, oMg in zip(geom.geometryObjects, gdata.oMg, strict=True):
        T = oMg.homogeneous.copy()
        shape: dict[str, Any] = {"name": obj.name, "placement": T, "rgba": tuple(np.asarray(obj.meshColor, dtype=float))}
        g = obj.geometry
        kind_name = type(g).__name__
        if kind_name == "Cylinder":
            shape.update(type="cylinder", radius=float(g.radius), length=2.0 * float(g.halfLength))
        elif kind_name == "Capsule":
            shape.update(type="capsule", radius=float(g.radius), length=2.0 * float(g.halfLength))
        elif kind_name == "Box":
            shape.update(type="box", size=2.0 * np.asarray(g.halfSide, dtype=float))
        elif kind_name == "Sphere":
            shape.update(type="sphere", radius=float(g.radius))
        elif hasattr(g, "vertices") and hasattr(g, "tri_indices"):
            vertices = np.asarray(g.vertices(), dtype=float)
            step = max(1, int(np.ceil(g.num_tris / _MAX_TRIANGLES)))
            tris = np.array([[t[0], t[1], t[2]] for t in (g.tri_indices(i) for i in range(0, g.num_tris, step))],
                            dtype=int).reshape(-1, 3)
            shape.update(type="mesh", vertices=vertices @ T[:3, :3].T + T[:3, 3], triangles=tris)
        else:
            shape.update(type=kind_name.lower())
        shapes.append(shape)
    return shapes


def _axis_ends(shape: dict[str, Any]) -> np.ndarray:
    """The centres of a cylinder's two end faces (its local z axis), world frame (2, 3)."""
    T = shape["placement"]
    half = 0.5 * shape["length"] * T[:3, 2]
    return np.stack([T[:3, 3] - half, T[:3, 3] + half])


def _cylinder_surface(shape: dict[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    T = shape["placement"]
    phi = np.linspace(0.0, 2.0 * np.pi, _SIDES + 1)
    z = np.array([-0.5, 0.5]) * shape["length"]
    P, Z = np.meshgrid(phi, z)
    local = np.stack([shape["radius"] * np.cos(P), shape["radius"] * np.sin(P), Z], axis=-1)
    world = local @ T[:3, :3].T + T[:3, 3]
    return world[..., 0], world[..., 1], world[..., 2]


def _box_faces(shape: dict[str, Any]) -> list[np.ndarray]:
    T = shape["placement"]
    h = 0.5 * shape["size"]
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    w = corners @ T[:3, :3].T + T[:3, 3]
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [w[list(f)] for f in quads]


def _colour(shape: dict[str, Any]) -> tuple[float, float, float]:
    rgba = shape["rgba"]
    return tuple(rgba[:3]) if len(rgba) >= 3 and any(c > 0 for c in rgba[:3]) else _FACE


def _draw(ax: Axes, shape: dict[str, Any]) -> np.ndarray:
    """Draw one shape; the points that bound it (for the axis limits)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    gid = f"geometry:{shape['name']}"
    colour = _colour(shape)
    if shape["type"] in ("cylinder", "capsule"):
        X, Y, Z = _cylinder_surface(shape)
        ax.plot_surface(X, Y, Z, color=colour, alpha=0.55, linewidth=0, shade=True, gid=gid)
        ends = _axis_ends(shape)
        ax.plot(ends[:, 0], ends[:, 1], ends[:, 2], color="0.15", lw=1.0, gid=f"axis:{shape['name']}")
        for k, side in enumerate(("lower", "upper")):  # the rims of the end faces
            ax.plot(X[k], Y[k], Z[k], color="0.25", lw=0.6, gid=f"rim:{shape['name']}:{side}")
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    if shape["type"] == "box":
        faces = _box_faces(shape)
        ax.add_collection3d(Poly3DCollection(faces, facecolor=colour, edgecolor="0.3", alpha=0.5, gid=gid))
        return np.concatenate(faces)
    if shape["type"] == "sphere":
        T, r = shape["placement"], shape["radius"]
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 24), np.linspace(0, np.pi, 12))
        X = T[0, 3] + r * np.cos(u) * np.sin(v)
        Y = T[1, 3] + r * np.sin(u) * np.sin(v)
        Z = T[2, 3] + r * np.cos(v)
        ax.plot_surface(X, Y, Z, color=colour, alpha=0.55, linewidth=0, gid=gid)
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    if shape["type"] == "mesh":
        V = shape["vertices"]
        ax.add_collection3d(Poly3DCollection(V[shape["triangles"]], facecolor=colour, edgecolor="none",
                                             alpha=0.6, gid=gid))
        return V
    return shape["placement"][None, :3, 3]


def plot_robot(
    robot: ElasticRobot,
    q: Any,
    *,
    kind: str = "visual",
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Draw the robot's URDF geometry at configuration ``q`` in a 3-D axes (Fig. 3 for the elbow3r).

    Args:
        robot: a robot loaded from a URDF.
        q: link positions [rad or m], shape (n,).
        kind: ``"visual"`` (default; the elbow3r's base disc too) or ``"collision"``.
        ax: a 3-D axes to draw into (default: a new figure).
        title: the figure title (default: the robot's name and ``q``).

    Returns:
        The figure (built without pyplot).

    Raises:
        ModelError: the robot has no URDF file or its geometry cannot be read.
        ParameterError: a bad ``kind`` or ``q``.
    """
    import pinocchio as pin

    shapes = robot_geometry(robot, q, kind)
    if ax is None:
        fig, axes = figure_grid(1, 1, subplot_kw={"projection": "3d"})
        ax = axes[0, 0]
    else:
        fig = ax.figure
    points = [_draw(ax, s) for s in shapes]
    q = np.asarray(q, dtype=float)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    joints = np.array([data.oMi[j].translation for j in range(1, robot.model.njoints)])
    tip = robot.point_position(q)
    chain = np.vstack([joints, tip])
    ax.plot(chain[:, 0], chain[:, 1], chain[:, 2], ls="none", marker="o", ms=4, color="k", gid="joints")
    ax.plot([tip[0]], [tip[1]], [tip[2]], ls="none", marker="*", ms=10, color="tab:blue", gid="tip",
            label=f"tool tip ({tip[0]:.3f}, {tip[1]:.3f}, {tip[2]:.3f}) m")
    allp = np.vstack([*points, chain])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    centre, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(loc="upper left", fontsize=8)
    qs = ", ".join(f"{v:.4g}" for v in q)
    fig.suptitle(title or f"{robot.name}: {kind} geometry at q = ({qs})", fontsize=11)
    return fig
