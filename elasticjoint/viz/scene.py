"""The scene of a replay: the robot's links, the force arrows and the tool-tip paths, their
state frame by frame, and the Meshcat animation of the run (shared by the live view and HTML)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..model.geometry import geometry_model
from .common import (
    DESIRED_COLOR,
    FORCE_COLOR,
    FORCES,
    HUD,
    MIN_DETECTION_DISPLAY,
    ROBOT,
    ROOT,
    TIP,
    TRACE_COLOR,
    meshcat_module,
    pinocchio_meshcat_visualizer,
)
from .data import ReplayData
from .geometry import decimate, frame_indices, homogeneous, intervals, rot_y_to, tube_mesh, visible_at
from .objects import OnTop, RawMaterial, set_raw, text_sprite
from .view import SceneView


@dataclass
class _NodeState:
    """One node's pose in one frame: a rigid transform, an optional scale."""

    matrix: np.ndarray
    scale: tuple[float, float, float] | None = None


class Scene(SceneView):
    """The objects of a replay and their state frame by frame (shared by the live view and HTML)."""

    def __init__(self, data: ReplayData, robot: Any, *, fps: float, force_scale: float | None = None) -> None:
        import pinocchio as pin

        if not (math.isfinite(fps) and fps > 0):
            raise ParameterError("fps", fps, "must be a positive number of frames per second")
        self.pin = pin
        self.data = data
        self.robot = robot
        self.fps = float(fps)
        self.model = robot.model
        self.mdata = self.model.createData()
        self.visual_model = geometry_model(robot, "visual")
        self.visual_data = self.visual_model.createData()
        self.idx = frame_indices(data.t, self.fps)
        self.times = data.t[self.idx]
        tip = data.tip
        if tip is None:
            fid = robot.frame_id(robot.tip_frame)
            tip = np.empty((data.t.size, 3))
            for k in range(data.t.size):
                pin.framesForwardKinematics(self.model, self.mdata, data.q[k])
                tip[k] = self.mdata.oMf[fid].translation
        self.tip = tip
        self._robot_frames = self._robot_transforms()
        self._frame_extent()
        fmax = max((float(np.max(np.linalg.norm(f, axis=1))) for _, f in data.contacts.values()), default=0.0)
        if force_scale is None:  # the largest force: 30 % of the robot's size
            force_scale = 0.3 * self.robot_size / fmax if fmax > 0 else 0.01
        if not (math.isfinite(force_scale) and force_scale > 0):
            raise ParameterError("force_scale", force_scale, "must be a positive number [m/N]")
        self.force_scale = float(force_scale)
        size = self.robot_size
        self.head_length = 0.05 * size
        self.head_radius = 0.02 * size
        self.shaft_radius = 0.0075 * size
        self.detections = intervals(data.t, data.detected, MIN_DETECTION_DISPLAY)
        self.force_intervals: dict[str, list[tuple[float, float]]] = {}
        self.force_frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for lab, (p, f) in data.contacts.items():
            mag = np.linalg.norm(f, axis=1)
            on = mag > 1e-9 * max(fmax, 1e-300)
            if not on.any():
                continue
            self.force_intervals[lab] = intervals(data.t, on)
            # frames where the force is zero take the nearest acting sample's arrow
            fp, ff = p[self.idx].copy(), f[self.idx].copy()
            acting = np.flatnonzero(on)
            nearest = acting[np.clip(np.searchsorted(acting, self.idx), 0, acting.size - 1)]
            prev = acting[np.clip(np.searchsorted(acting, self.idx) - 1, 0, acting.size - 1)]
            use = np.where(
                np.abs(data.t[prev] - data.t[self.idx]) < np.abs(data.t[nearest] - data.t[self.idx]),
                prev,
                nearest,
            )
            idle = ~on[self.idx]
            fp[idle], ff[idle] = p[use[idle]], f[use[idle]]
            self.force_frames[lab] = (fp, ff)
        self.gauge_range = 3.0 * data.threshold if data.threshold else None
        if self.gauge_range is None and data.sigma is not None:
            self.gauge_range = float(np.max(np.abs(data.sigma))) or 1.0
        self.trace_chunks = self._trace_chunks()

    # -- geometry over the run
    def _robot_transforms(self) -> dict[str, list[np.ndarray]]:
        pin = self.pin
        out: dict[str, list[np.ndarray]] = {g.name: [] for g in self.visual_model.geometryObjects}
        self._joint_origins = []
        for i in self.idx:
            pin.forwardKinematics(self.model, self.mdata, self.data.q[i])
            pin.updateGeometryPlacements(self.model, self.mdata, self.visual_model, self.visual_data)
            for gid, g in enumerate(self.visual_model.geometryObjects):
                out[g.name].append(self.visual_data.oMg[gid].homogeneous.copy())
            self._joint_origins.append(
                [self.mdata.oMi[j].translation.copy() for j in range(self.model.njoints)]
            )
        return out

    def _geometry_corners(self) -> np.ndarray:
        """Corners of every visual's bounding box, in the world, at a few frames."""
        boxes = []
        for g in self.visual_model.geometryObjects:
            try:
                g.geometry.computeLocalAABB()
                lo, hi = np.array(g.geometry.aabb_local.min_), np.array(g.geometry.aabb_local.max_)
            except (AttributeError, RuntimeError):  # pragma: no cover - no coal geometry
                lo = hi = np.zeros(3)
            lo, hi = lo * np.asarray(g.meshScale), hi * np.asarray(g.meshScale)
            corners = np.array(
                [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
            )
            boxes.append((g.name, corners))
        pick = np.linspace(0, len(self.idx) - 1, min(len(self.idx), 24)).astype(int)
        pts = []
        for k in pick:
            for name, corners in boxes:
                T = self._robot_frames[name][k]
                pts.append(corners @ T[:3, :3].T + T[:3, 3])
        return np.vstack(pts)

    def _frame_extent(self) -> None:
        pts = [np.asarray(self._joint_origins).reshape(-1, 3), self.tip[self.idx], self._geometry_corners()]
        if self.data.tip_desired is not None:
            pts.append(self.data.tip_desired[self.idx])
        for p, _ in self.data.contacts.values():
            pts.append(p[self.idx])
        allp = np.vstack(pts)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        self.extent = float(max(np.max(hi - lo), 0.1))
        corners = self._geometry_corners()
        self.robot_size = float(max(np.max(corners.max(axis=0) - corners.min(axis=0)), 0.1))
        pad = 0.03 * self.extent
        self.box = (lo - pad, hi + pad)
        self.center = 0.5 * (self.box[0] + self.box[1])
        # where the robot stands and where its arm reaches, for the choice of the view
        self.base_point = np.asarray(self._joint_origins)[0, 1] if self.model.njoints > 1 else np.zeros(3)

    def _trace_chunks(self) -> list[tuple[float, np.ndarray]]:
        """(time it appears, points) of the pieces of the actual tip trace."""
        t, tip = self.data.t, self.tip
        span = float(t[-1] - t[0])
        piece = max(span / 150.0, 1.0 / self.fps)
        keep = decimate(tip, 0.003 * self.robot_size)
        chunks: list[tuple[float, np.ndarray]] = []
        start = 0
        for j in range(1, keep.size):
            if t[keep[j]] - t[keep[start]] >= piece or j == keep.size - 1:
                seg = tip[keep[start : j + 1]]
                if len(seg) >= 2:
                    chunks.append((float(t[keep[j]]), seg))
                start = j
        return chunks

    # -- objects
    def load(self, vis: Any) -> None:
        """Send every object of the scene (and frame 0) to a Meshcat visualizer."""
        mc = meshcat_module()
        mg = mc.geometry
        # the look of the page first: a browser that connects to a live viewer gets the
        # scene in the order it was first built
        vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        vis["/Background"].set_property("bottom_color", [0.82, 0.84, 0.87])
        vis["/Axes"].set_property("visible", False)
        vis["/Grid"].set_property("visible", False)
        vis[HUD].delete()
        vis["/meshcat/elasticjoint"].delete()
        self._camera(vis)
        self._floor(vis)

        MeshcatVisualizer = pinocchio_meshcat_visualizer()
        pviz = MeshcatVisualizer(
            self.model, None, self.visual_model, data=self.mdata, visual_data=self.visual_data
        )
        import warnings

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pviz.initViewer(viewer=vis)
            pviz.loadViewerModel(rootNodeName=ROBOT)
        for w in caught:  # pinocchio warns about geometry it cannot draw: pass that on
            warnings.warn(f"robot {self.robot.name!r}: {w.message}", UserWarning, stacklevel=3)
        self.robot_paths = {
            g.name: pviz.getViewerNodeName(g, self.pin.GeometryType.VISUAL)
            for g in self.visual_model.geometryObjects
        }
        self.robot_paths = {k: "/meshcat/" + v for k, v in self.robot_paths.items()}
        self.mesh_scales = {
            g.name: tuple(float(s) for s in g.meshScale) for g in self.visual_model.geometryObjects
        }

        # tool-tip paths
        radius = 0.0035 * self.robot_size
        if self.data.tip_desired is not None:
            pts = self.data.tip_desired[decimate(self.data.tip_desired, 0.003 * self.robot_size)]
            tube = tube_mesh(pts, radius * 0.8)
            if tube is not None:
                vis[TIP + "/desired"].set_object(
                    mg.TriangularMeshGeometry(*tube), mg.MeshLambertMaterial(color=DESIRED_COLOR)
                )
        trace_mat = mg.MeshLambertMaterial(color=TRACE_COLOR)
        for k, (_, pts) in enumerate(self.trace_chunks):
            tube = tube_mesh(pts, radius)
            if tube is not None:
                vis[f"{TIP}/trace/{k:04d}"].set_object(mg.TriangularMeshGeometry(*tube), trace_mat)

        # force arrows, pushing: the group sits at the point of application with +y along
        # the force; the head ends at the point, the shaft (scaled) and the tail (with the
        # label) move back with the magnitude. Drawn over the links, so that a force on a
        # link's axis is seen.
        arrow_mat = RawMaterial(
            "MeshLambertMaterial", color=FORCE_COLOR, side=0, depthTest=False, depthWrite=False
        )
        h = self.head_length
        for lab in self.force_frames:
            base = f"{FORCES}/{lab}"
            set_raw(vis, base + "/point", OnTop(mg.Sphere(2.0 * self.shaft_radius), arrow_mat, 6))
            set_raw(vis, base + "/shaft/body", OnTop(mg.Cylinder(1.0, self.shaft_radius), arrow_mat, 5))
            vis[base + "/shaft/body"].set_transform(homogeneous(p=(0.0, 0.5, 0.0)))
            cone = mg.Cylinder(h, radiusTop=0.0, radiusBottom=self.head_radius)
            set_raw(vis, base + "/head/body", OnTop(cone, arrow_mat, 6))
            vis[base + "/head"].set_transform(homogeneous(p=(0.0, -h, 0.0)))
            vis[base + "/head/body"].set_transform(homogeneous(p=(0.0, 0.5 * h, 0.0)))
            set_raw(vis, base + "/tail/label", text_sprite(lab, 0.13 * self.robot_size))
            vis[base + "/tail/label"].set_transform(homogeneous(p=(0.0, -0.035 * self.robot_size, 0.0)))

        # obstacles (bodies, a table), their pose animated; text labels (a reaction's state)
        for name, shape, color, _ in self.data.bodies:
            mat = mg.MeshLambertMaterial(color=color, opacity=0.85, transparent=True)
            base = f"{ROOT}/bodies/{name}"
            kind = type(shape).__name__
            if kind == "Sphere":
                vis[base + "/shape"].set_object(mg.Sphere(shape.radius), mat)
            elif kind == "Box":
                vis[base + "/shape"].set_object(mg.Box(list(shape.size)), mat)
            else:  # a capsule along its local z: a cylinder (meshcat's axis is y) and two caps
                vis[base + "/shape"].set_object(mg.Cylinder(shape.length, shape.radius), mat)
                vis[base + "/shape"].set_transform(homogeneous(np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])))
                for sign in (-1.0, 1.0):
                    vis[f"{base}/cap{int(sign)}"].set_object(mg.Sphere(shape.radius), mat)
                    vis[f"{base}/cap{int(sign)}"].set_transform(homogeneous(p=(0.0, 0.0, 0.5 * sign * shape.length)))
        for i, text in enumerate(self.data.labels):
            set_raw(vis, f"{ROOT}/labels/{i}", text_sprite(text, 0.12 * self.robot_size))
            vis[f"{ROOT}/labels/{i}"].set_transform(homogeneous(p=(0.0, 0.0, 0.9 * self.robot_size)))
        self._hud(vis)
        self.apply_frame(vis, 0, {})

    # -- frames
    def frame_nodes(self, k: int) -> dict[str, _NodeState]:
        """Pose of every animated node at frame ``k``."""
        out: dict[str, _NodeState] = {}
        for name, path in self.robot_paths.items():
            s = self.mesh_scales[name]
            out[path] = _NodeState(self._robot_frames[name][k], None if s == (1.0, 1.0, 1.0) else s)
        for lab, (p, f) in self.force_frames.items():
            base = f"{FORCES}/{lab}"
            mag = float(np.linalg.norm(f[k]))
            total = max(mag * self.force_scale, 1e-6)
            R = rot_y_to(f[k]) if mag > 0 else np.eye(3)
            shrink = min(1.0, total / (2.0 * self.head_length))
            length = total / shrink
            shaft = max(length - self.head_length, 1e-6)
            out[base] = _NodeState(homogeneous(R, p[k]), (shrink, shrink, shrink))
            out[base + "/shaft"] = _NodeState(homogeneous(p=(0.0, -length, 0.0)), (1.0, shaft, 1.0))
            out[base + "/tail"] = _NodeState(homogeneous(p=(0.0, -length, 0.0)))
        for name, _, _, poses in self.data.bodies:
            out[f"{ROOT}/bodies/{name}"] = _NodeState(poses[self.idx[k]])
        if self.gauge is not None:
            i0 = self.idx[k - 1] + 1 if k > 0 else 0
            i1 = self.idx[k] + 1
            level = float(np.max(np.abs(self.data.sigma[i0:i1]))) / self.gauge_range
            width, path, origin = self.gauge
            out[path] = _NodeState(homogeneous(p=origin), (max(min(level, 1.0), 1e-4) * width, 1.0, 1.0))
        return out

    def visibility(self) -> dict[str, tuple[bool, list[tuple[float, float]]]]:
        """Node -> (visible outside the intervals?, intervals where it is the opposite)."""
        out: dict[str, tuple[bool, list[tuple[float, float]]]] = {}
        end = float(self.data.t[-1]) + 1.0
        for lab, iv in self.force_intervals.items():
            out[f"{FORCES}/{lab}"] = (False, iv)
        for i, iv in enumerate(self.data.labels.values()):
            out[f"{ROOT}/labels/{i}"] = (False, list(iv))
        out[self.hud_on] = (False, self.detections)
        out[self.hud_off] = (True, self.detections)
        for k, (t_on, _) in enumerate(self.trace_chunks):
            out[f"{TIP}/trace/{k:04d}"] = (False, [(t_on, end)])
        return out

    def visible_at(self, t: float) -> dict[str, bool]:
        return {
            path: (not default) if visible_at(iv, t) else default
            for path, (default, iv) in self.visibility().items()
        }

    def apply_frame(self, vis: Any, k: int, sent: dict[str, Any]) -> None:
        """Send frame ``k`` to a live visualizer (only what changed since ``sent``)."""
        t = float(self.times[k])
        for path, st in self.frame_nodes(k).items():
            M = st.matrix if st.scale is None else st.matrix @ np.diag([*st.scale, 1.0])
            key = ("T", path)
            if key not in sent or not np.array_equal(sent[key], M):
                vis[path].set_transform(M)
                sent[key] = M
        for path, on in self.visible_at(t).items():
            key = ("V", path)
            if sent.get(key) is not on:
                vis[path].set_property("visible", on)
                sent[key] = on

    def animation(self) -> Any:
        """A meshcat Animation of the whole run (time in the clip = simulated time)."""
        mc = meshcat_module()
        anim = mc.animation.Animation(default_framerate=self.fps)
        root = _PathVisualizer()
        t0, t1 = float(self.times[0]), float(self.times[-1])
        for k, t in enumerate(self.times):
            frame = anim.at_frame(root, float(t) * self.fps)
            for path, st in self.frame_nodes(k).items():
                node = frame[path]
                node.set_transform(st.matrix)
                if st.scale is not None:
                    node.set_property("scale", "vector3", [float(x) for x in st.scale])
        for path, (default, iv) in self.visibility().items():
            keys = [(t0, default if not visible_at(iv, t0) else not default)]
            for a, b in iv:
                for tt, val in ((a, not default), (b, default)):
                    if t0 < tt < t1:
                        keys.append((tt, val))
            keys.append((t1, (not default) if visible_at(iv, t1) else default))
            for tt, val in keys:
                anim.at_frame(root, tt * self.fps)[path].set_property("visible", "boolean", bool(val))
        _compress(anim)
        return anim


class _PathVisualizer:
    """The root an AnimationFrameVisualizer needs: it only reads ``.path``."""

    def __init__(self) -> None:
        from meshcat.path import Path as MPath

        self.path = MPath(())


def _compress(anim: Any) -> None:
    """Drop keys equal to both neighbours; round floats to 1e-5; times to 1e-6 frames."""

    def rounded(v: Any) -> Any:
        if isinstance(v, (list, tuple)):
            return [round(float(x), 5) for x in v]
        if isinstance(v, float):
            return round(v, 5)
        return v

    for clip in anim.clips.values():
        for track in clip.tracks.values():
            frames = [round(float(f), 6) for f in track.frames]
            values = [rounded(v) for v in track.values]
            # keys at the same time: keep the last one
            fr2, va2 = [], []
            for f, v in zip(frames, values, strict=True):
                if fr2 and f == fr2[-1]:
                    va2[-1] = v
                else:
                    fr2.append(f)
                    va2.append(v)
            keep = [0] + [i for i in range(1, len(fr2) - 1) if not (va2[i] == va2[i - 1] == va2[i + 1])]
            if len(fr2) > 1:
                keep.append(len(fr2) - 1)
            track.frames = [fr2[i] for i in keep]
            track.values = [va2[i] for i in keep]
