"""How a replay looks: the floor grid, the camera (where it shows the most) and the
detector's head-up display, fixed to the camera."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .common import (
    CAMERA,
    CAMERA_FOV,
    DESIRED_COLOR,
    DETECTED_COLOR,
    FORCE_COLOR,
    GAUGE_COLOR,
    HUD,
    IDLE_COLOR,
    ROOT,
    TRACE_COLOR,
    meshcat_module,
)
from .geometry import decimate, homogeneous, nice_step
from .objects import FacingDisc, OnTop, RawMaterial, set_raw, text_sprite, text_width


class SceneView:
    """The floor, camera and detector display of a :class:`~elasticjoint.viz.scene._Scene` (its base class)."""

    def _floor(self, vis: Any) -> None:
        """A grid on the floor under the workspace (Meshcat's own is 20 m wide)."""
        mg = meshcat_module().geometry
        span = 2.2 * self.extent
        step = nice_step(span / 16.0)
        half = step * math.ceil(0.5 * span / step)
        cx, cy = (round(float(self.center[i]) / step) * step for i in (0, 1))
        ticks = np.arange(-half, half + 0.5 * step, step)
        lines = []
        for x in ticks:
            lines += [(cx + x, cy - half, 0.0), (cx + x, cy + half, 0.0)]
            lines += [(cx - half, cy + x, 0.0), (cx + half, cy + x, 0.0)]
        pts = np.asarray(lines, dtype=np.float32).T
        vis[ROOT + "/floor"].set_object(
            mg.LineSegments(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=0xA8ABB0))
        )

    def _view_direction(self) -> np.ndarray:
        """The unit vector from the scene's centre to the camera that shows the most.

        Candidates: every 15 degrees of azimuth, 30 degrees above the horizon.
        Score: how much of the links' length (over a few frames), of the tool
        tip's path and of each force's direction (at its largest) lies across
        the line of sight, and a bonus for having the arm's reach on the
        camera's side of the base (so that the base does not hide it).
        """
        origins = np.asarray(self._joint_origins)  # (frames, njoints, 3)
        pick = np.linspace(0, origins.shape[0] - 1, min(origins.shape[0], 24)).astype(int)
        tip = self.tip[self.idx][pick]
        chains = np.concatenate([origins[pick], tip[:, None, :]], axis=1)
        segs = np.diff(chains, axis=1).reshape(-1, 3)
        segs = segs[np.linalg.norm(segs, axis=1) > 1e-6]
        path = self.tip[decimate(self.tip, 0.02 * self.extent)]
        path_segs = np.diff(path, axis=0)
        forces = []
        for _, f in self.force_frames.values():
            k = int(np.argmax(np.linalg.norm(f, axis=1)))
            forces.append(f[k] / np.linalg.norm(f[k]))
        reach = (self.tip[self.idx] - self.base_point)[:, :2].mean(axis=0)
        reach = reach / np.linalg.norm(reach) if np.linalg.norm(reach) > 1e-6 else np.zeros(2)
        best, best_score = None, -np.inf
        for elev in (30.0,):
            for az in range(0, 360, 15):
                a, e = math.radians(az), math.radians(elev)
                v = np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])
                arm = np.linalg.norm(np.cross(segs, v), axis=1).sum() / max(
                    np.linalg.norm(segs, axis=1).sum(), 1e-9
                )
                frc = np.mean([np.linalg.norm(np.cross(f, v)) for f in forces]) if forces else 0.0
                trace = (
                    (
                        np.linalg.norm(np.cross(path_segs, v), axis=1).sum()
                        / max(np.linalg.norm(path_segs, axis=1).sum(), 1e-9)
                    )
                    if len(path_segs)
                    else 0.0
                )
                # the arm on the camera's side of the base, not hidden behind it
                near = float(np.dot(reach, v[:2]) / max(np.linalg.norm(v[:2]), 1e-9))
                score = arm + frc + trace + 0.15 * near
                if score > best_score + 1e-9:
                    best, best_score = v, score
        assert best is not None
        return best

    def _camera(self, vis: Any) -> None:
        """Put the camera where it shows the most (see _view_direction) and fit the scene in view.

        The fit keeps every point of the scene (links, paths, arrows) inside the
        middle of a 16:10 view, below the detector display at the top.
        """
        direction = self._view_direction()
        pts = [self._geometry_corners(), self.tip[self.idx]]
        if self.data.tip_desired is not None:
            pts.append(self.data.tip_desired[self.idx])
        for p, f in self.force_frames.values():
            pts += [p, p - f * self.force_scale]
        P = np.vstack(pts)
        fwd = -direction
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        tan_v = math.tan(math.radians(CAMERA_FOV / 2.0))
        tan_h = 1.6 * tan_v
        lo_y, hi_y, half_x = -0.78 * tan_v, 0.62 * tan_v, 0.8 * tan_h  # room for the HUD and legend
        target = 0.5 * (P.min(axis=0) + P.max(axis=0))

        def fits(d: float, c: np.ndarray) -> tuple[bool, float, float]:
            rel = P - (c + d * direction)
            depth = rel @ fwd
            if np.any(depth <= 0.05):
                return False, 0.0, 0.0
            x, y = (rel @ right) / depth, (rel @ up) / depth
            ok = x.min() >= -half_x and x.max() <= half_x and y.min() >= lo_y and y.max() <= hi_y
            return ok, 0.5 * (x.min() + x.max()), 0.5 * (y.min() + y.max()) - 0.5 * (lo_y + hi_y)

        for _ in range(3):  # fit the distance, then centre the projection, and again
            near, far = 0.05, 100.0
            for _ in range(50):
                mid = 0.5 * (near + far)
                near, far = (near, mid) if fits(mid, target)[0] else (mid, far)
            distance = far
            _, cx, cy = fits(distance, target)
            target = target + distance * (cx * right + cy * up)
        eye = target + distance * direction
        self.camera_target = target
        self.camera_eye = eye
        # Meshcat's camera orbits the origin: move the scene so that the target is there
        # (the live viewer gets no script to move the orbit's centre instead).
        vis[ROOT].set_transform(homogeneous(p=-target))
        rel = eye - target
        # Meshcat's camera lives in a y-up frame: world (x, y, z) -> (x, z, -y)
        vis[CAMERA].set_property("position", [float(rel[0]), float(rel[2]), float(-rel[1])])
        vis[CAMERA].set_property("fov", CAMERA_FOV)

    def _hud(self, vis: Any) -> None:
        """The detector display, a child of the camera: it stays at the top of the view."""
        mg = meshcat_module().geometry

        def basic(color: int) -> RawMaterial:
            return RawMaterial(
                "MeshBasicMaterial", color=color, depthTest=False, depthWrite=False, transparent=True
            )

        # 0.5 m in front of the camera; u scales the layout to the field of view
        z = -0.5
        u = 0.5 * math.tan(math.radians(CAMERA_FOV / 2.0)) / 0.3837
        y = 0.325 * u
        self.hud_on = HUD + "/on"
        self.hud_off = HUD + "/off"
        lamp = FacingDisc(0.014 * u)
        set_raw(vis, self.hud_on + "/lamp", OnTop(lamp, basic(DETECTED_COLOR)))
        set_raw(vis, self.hud_off + "/lamp", OnTop(lamp, basic(IDLE_COLOR)))
        for node, text in ((self.hud_on, "COLLISION DETECTED"), (self.hud_off, "no collision")):
            width = 0.25 * u
            set_raw(vis, node + "/text", text_sprite(text, width, 22))
            left = (-0.125 - 0.1) * u + 0.025 * u
            vis[node + "/lamp"].set_transform(homogeneous(p=((-0.125 - 0.1) * u, y, z)))
            drop = 0.3 * 22 / 256 * width  # the canvas draws text above its middle line
            x = left + 0.5 * width * text_width(text, 22) / 256
            vis[node + "/text"].set_transform(homogeneous(p=(x, y - drop, z)))
        self.gauge = None
        if self.data.sigma is not None and self.gauge_range:
            w, h = 0.25 * u, 0.007 * u
            gy = y - 0.03 * u
            x0 = (-0.125 - 0.1) * u
            set_raw(vis, HUD + "/gauge/back", OnTop(mg.Box([w, h, 0.001]), basic(0xD8D8D8)))
            vis[HUD + "/gauge/back"].set_transform(homogeneous(p=(x0 + w / 2, gy, z)))
            vis[HUD + "/gauge/fill"].set_transform(
                homogeneous(p=(x0, gy, z)) @ np.diag([1e-4, 1.0, 1.0, 1.0])
            )
            set_raw(vis, HUD + "/gauge/fill/bar", OnTop(mg.Box([1.0, h, 0.001]), basic(GAUGE_COLOR), 11))
            vis[HUD + "/gauge/fill/bar"].set_transform(homogeneous(p=(0.5, 0.0, 0.0)))
            if self.data.threshold:
                xe = x0 + w * self.data.threshold / self.gauge_range
                tick = OnTop(mg.Box([0.0025 * u, 2.6 * h, 0.001]), basic(DETECTED_COLOR), 12)
                set_raw(vis, HUD + "/gauge/eps", tick)
                vis[HUD + "/gauge/eps"].set_transform(homogeneous(p=(xe, gy, z)))
            label, lw = "|sigma|   (red tick: threshold)", 0.25 * u
            set_raw(vis, HUD + "/gauge/label", text_sprite(label, lw, 15))
            left = x0 + w + 0.012 * u
            x = left + 0.5 * lw * text_width(label, 15) / 256
            vis[HUD + "/gauge/label"].set_transform(homogeneous(p=(x, gy - 0.3 * 15 / 256 * lw, z)))
            self.gauge = (w, HUD + "/gauge/fill", (x0, gy, z))
        # a legend along the bottom of the view
        ly = -0.34 * u
        x = (-0.125 - 0.1) * u
        items = []
        if self.force_frames:
            items.append((FORCE_COLOR, "contact forces"))
        if self.data.tip_desired is not None:
            items.append((DESIRED_COLOR, "desired tool-tip path"))
        if self.trace_chunks:
            items.append((TRACE_COLOR, "actual tool-tip path"))
        for i, (color, text) in enumerate(items):
            node = f"{HUD}/legend/{i}"
            set_raw(vis, node + "/swatch", OnTop(FacingDisc(0.008 * u), basic(color)))
            vis[node + "/swatch"].set_transform(homogeneous(p=(x, ly, z)))
            width = 0.25 * u
            tw = width * text_width(text, 18) / 256
            set_raw(vis, node + "/text", text_sprite(text, width, 18))
            vis[node + "/text"].set_transform(
                homogeneous(p=(x + 0.018 * u + 0.5 * tw, ly - 0.3 * 18 / 256 * width, z))
            )
            x += 0.018 * u + tw + 0.05 * u
