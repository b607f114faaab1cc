"""3-D views of a run on Meshcat: a live viewer and a self-contained HTML replay.

Two ways to look at a run (a :class:`~elasticjoint.scenarios.ScenarioRun`, a
:class:`~elasticjoint.simulation.SimulationResult`, or a CSV/NPZ log written by
``elasticjoint reproduce``):

* :func:`play` starts a Meshcat server on 127.0.0.1, prints its URL and
  animates the run in it, paced to wall-clock time (optionally scaled by
  ``speed``). The pacing lives here, in the viewer: the simulation is finished
  before the first frame is sent. ``elasticjoint reproduce --view`` calls it.
* :func:`write_replay` writes one HTML file (Meshcat's static page,
  ``Visualizer.static_html()`` after ``Visualizer.set_animation()``) that any
  browser opens from disk, with Meshcat's animation controls (``Open
  Controls`` > Animations: play, pause, time slider, speed).
  ``elasticjoint replay LOG --html replay.html`` calls it.

What the scene shows
--------------------
* The robot, drawn from its URDF's visual geometry through Pinocchio's
  ``MeshcatVisualizer`` (the 3R elbow's orange cylinders; meshes of other
  robots are found through ``robot.package_dirs``).
* Each contact force (log columns ``contact_<L>_px/py/pz`` and
  ``contact_<L>_fx/fy/fz``) as a blue arrow (:data:`FORCE_COLOR`) that
  pushes: it points along the force and its head ends at the point of
  application (a blue dot); its length is the force's magnitude times
  ``force_scale`` [m/N] (by default the largest force of the run is 30 % of
  the robot's size); it is labelled with the contact's letter, drawn over the
  links (a force on a link's axis stays visible) and hidden while the force
  is zero.
* The desired tool-tip path (``tip_d_x/y/z``) as a green tube
  (:data:`DESIRED_COLOR`) and the actual tool-tip trace (``tip_x/y/z``, or
  the forward kinematics of ``q``) as a purple tube (:data:`TRACE_COLOR`)
  that grows as the tip moves.
* The detector's state in a head-up display at the top of the view, fixed to
  the camera: a lamp that is red (:data:`DETECTED_COLOR`) with the words
  "COLLISION DETECTED" while the detector fires (``|sigma| > eps``, the
  log's ``collision`` column) and grey with "no collision" otherwise, above a
  gauge of ``|sigma|`` (the largest value since the previous frame, full
  scale 3 eps) with a red tick at the threshold ``eps``. A detection shorter
  than :data:`MIN_DETECTION_DISPLAY` seconds is shown for that long, so that a
  one-sample event is not lost between two frames. A legend of the colours
  runs along the bottom of the view.
* The camera looks at the workspace from the side that shows most of the arm,
  of the tool-tip path and of the forces, 30 degrees above the horizon, and
  frames every point of the scene; drag to orbit, scroll to zoom.

The page reads a time from its URL: ``replay.html#t=4.0`` (or ``?t=4.0``)
opens paused at t = 4.0 s; without it the animation plays once from the
start. ``python -m elasticjoint.viz screenshot replay.html shot.png --time 4``
takes a PNG with headless Chromium.

Meshcat is imported only when one of these functions runs: ``import
elasticjoint`` (and ``import elasticjoint.viz``) never loads it.
"""

from __future__ import annotations

import base64
import html as _html
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time as _time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ElasticJointError, LogFormatError, ModelError, ParameterError

__all__ = [
    "ReplayData",
    "load_replay_data",
    "write_replay",
    "replay_command",
    "play",
    "find_chromium",
    "BrowserCapture",
    "capture_page",
    "screenshot",
    "scene_commands",
    "FORCE_COLOR",
    "DESIRED_COLOR",
    "TRACE_COLOR",
    "DETECTED_COLOR",
    "IDLE_COLOR",
    "MIN_DETECTION_DISPLAY",
    "CAMERA_FOV",
    "CHROMIUM_FLAGS",
]

#: Colours (0xRRGGBB). The elbow's links keep their URDF colour (orange, rgba 0.95 0.45 0.10).
FORCE_COLOR = 0x1E64FF  # contact-force arrows: bright blue
DESIRED_COLOR = 0x22A33A  # desired tool-tip path: green
TRACE_COLOR = 0x8E3BB8  # actual tool-tip trace: purple
DETECTED_COLOR = 0xE01010  # detector lamp while |sigma| > eps: red
IDLE_COLOR = 0x9A9A9A  # detector lamp otherwise: grey
GAUGE_COLOR = 0x3C3C3C  # |sigma| gauge

#: Vertical field of view of the camera [degrees] (Meshcat's default, 75, distorts a lot).
CAMERA_FOV = 40.0

#: A detection is displayed for at least this long [s].
MIN_DETECTION_DISPLAY = 0.2

_MESHCAT_HINT = (
    "elasticjoint.viz needs meshcat (and Pinocchio's meshcat visualizer): "
    "install it with `pip install meshcat` (it is a dependency of elasticjoint: "
    "`pip install -e .` installs it)"
)

# Paths in the Meshcat scene tree.
_ROOT = "/meshcat/elasticjoint"
_ROBOT = "elasticjoint/robot"  # pinocchio's root node name, relative to /meshcat
_FORCES = _ROOT + "/forces"
_TIP = _ROOT + "/tip"
_CAMERA = "/Cameras/default/rotated/<object>"
_HUD = _CAMERA + "/elasticjoint_detector"


def _meshcat() -> Any:
    """Import meshcat (and its geometry module) or raise ImportError saying what to install."""
    import warnings

    try:
        with warnings.catch_warnings():  # meshcat's server module imports a deprecated pyzmq module
            warnings.filterwarnings("ignore", category=DeprecationWarning, module="meshcat")
            warnings.filterwarnings("ignore", message=".*zmq.eventloop.ioloop.*", category=DeprecationWarning)
            import meshcat
            import meshcat.animation  # noqa: F401
            import meshcat.geometry  # noqa: F401
            import umsgpack  # noqa: F401
    except ImportError as exc:
        raise ImportError(_MESHCAT_HINT) from exc
    return meshcat


def _pinocchio_meshcat_visualizer() -> Any:
    _meshcat()
    try:
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(_MESHCAT_HINT) from exc
    return MeshcatVisualizer


# --------------------------------------------------------------------------- data


@dataclass
class ReplayData:
    """What a replay draws, sample by sample (the log's rate).

    Attributes:
        t: sample times [s] (N,).
        q: link positions [rad] (N, n).
        detected: the detector's state, True while ``|sigma| > eps`` (N,).
        sigma: the residual [W] (N,), or None.
        threshold: ``eps`` [W], or None when unknown.
        tip: actual tool-tip position [m] (N, 3), or None (then computed from ``q``).
        tip_desired: desired tool-tip position [m] (N, 3), or None.
        contacts: label -> (points [m] (N, 3), forces [N] (N, 3)).
        robot_name: the robot the log names, or None.
        title: a line for the page title.
    """

    t: np.ndarray
    q: np.ndarray
    detected: np.ndarray
    sigma: np.ndarray | None = None
    threshold: float | None = None
    tip: np.ndarray | None = None
    tip_desired: np.ndarray | None = None
    contacts: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    robot_name: str | None = None
    title: str = "run"

    @property
    def n(self) -> int:
        return int(self.q.shape[1])


def _columns_of(source: Any) -> tuple[dict[str, np.ndarray], dict[str, Any], str]:
    """(columns, metadata, description) of a run, a result, a log path or a mapping of columns."""
    from .simulation import SimulationResult

    meta: dict[str, Any] = {}
    result = getattr(source, "result", None)
    if isinstance(result, SimulationResult):  # a ScenarioRun
        scenario = getattr(source, "scenario", None)
        meta = {
            "robot_name": result.robot_name,
            "joint_names": list(result.joint_names),
            "metadata": dict(result.metadata),
        }
        if scenario is not None:
            meta["threshold"] = float(scenario.monitor.threshold)
            meta["title"] = f"{scenario.name}: {scenario.title}"
        return result.column_arrays(), meta, f"run {getattr(source, 'name', '')!s}".strip()
    if isinstance(source, SimulationResult):
        meta = {
            "robot_name": source.robot_name,
            "joint_names": list(source.joint_names),
            "metadata": dict(source.metadata),
        }
        return source.column_arrays(), meta, "the result"
    if isinstance(source, Mapping):
        return {str(k): np.asarray(v) for k, v in source.items()}, {}, "the columns"
    if isinstance(source, (str, os.PathLike)):
        return _read_log(Path(source))
    raise ParameterError(
        "run", type(source).__name__, "must be a ScenarioRun, a SimulationResult or a CSV/NPZ log path"
    )


def _read_log(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any], str]:
    if not path.is_file():
        raise LogFormatError(f"log file not found: {str(path)!r}", missing=[str(path)])
    suffix = path.suffix.lower()
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                cols = {k: np.asarray(z[k]) for k in z.files if k != "__meta__"}
                meta_raw = str(z["__meta__"]) if "__meta__" in z.files else ""
        except (OSError, ValueError) as exc:
            raise LogFormatError(f"cannot read NPZ log {str(path)!r}: {exc}") from exc
        meta: dict[str, Any] = {}
        if meta_raw:
            try:
                meta = json.loads(meta_raw)
            except json.JSONDecodeError as exc:
                raise LogFormatError(f"{str(path)!r}: its __meta__ is not JSON: {exc}", ["__meta__"]) from exc
        return cols, meta, str(path)
    if suffix in (".csv", ".txt", ".gz") or path.name.endswith(".csv.gz"):
        import pandas as pd

        try:
            df = pd.read_csv(path)
        except (OSError, ValueError) as exc:
            raise LogFormatError(f"cannot read CSV log {str(path)!r}: {exc}") from exc
        cols = {}
        for name in df.columns:
            arr = pd.to_numeric(df[name], errors="coerce").to_numpy(dtype=float)
            cols[str(name)] = arr
        return cols, {}, str(path)
    raise LogFormatError(
        f"{str(path)!r}: unknown log format {suffix or '(no extension)'!r}; expected a .csv or .npz "
        "file written by 'elasticjoint reproduce'"
    )


def _group(cols: Mapping[str, np.ndarray], names: Sequence[str], what: str, src: str) -> np.ndarray | None:
    """Stack columns into (N, k); None if none is present, LogFormatError if only some are."""
    present = [c for c in names if c in cols]
    if not present:
        return None
    missing = [c for c in names if c not in cols]
    if missing:
        raise LogFormatError(
            f"{src}: the log has part of the {what} but lacks the column(s) {', '.join(missing)}",
            missing=missing,
        )
    return np.column_stack([np.asarray(cols[c], dtype=float) for c in names])


def load_replay_data(
    source: Any,
    n: int | None = None,
    *,
    threshold: float | None = None,
    robot_name: str | None = None,
) -> ReplayData:
    """Read what a replay needs from a run, a result, a CSV/NPZ log or a mapping of columns.

    Required: ``t``, ``q_1 .. q_n`` (``n`` the robot's joint count, when
    given) and the detector's state: the ``collision`` column, or ``sigma``
    with a ``threshold``. Optional, each group all or nothing: ``tip_x/y/z``,
    ``tip_d_x/y/z``, and per contact ``contact_<L>_px/py/pz/fx/fy/fz``.

    Raises:
        LogFormatError: a required column is missing, a group is incomplete,
            the joint count differs from ``n``, or the values are not usable;
            ``.missing`` lists the columns looked for and not found.
    """
    return _replay_data(_columns_of(source), n, threshold, robot_name)


def _replay_data(
    read: tuple[dict[str, np.ndarray], dict[str, Any], str],
    n: int | None,
    threshold: float | None,
    robot_name: str | None,
) -> ReplayData:
    cols, meta, src = read
    if "t" not in cols:
        raise LogFormatError(f"{src}: the log lacks the time column t", missing=["t"])
    t = np.asarray(cols["t"], dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise LogFormatError(f"{src}: the time column t is empty", missing=["t"])
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise LogFormatError(f"{src}: the time column t must be finite and increasing")
    q_idx = sorted(int(m.group(1)) for c in cols if (m := re.fullmatch(r"q_(\d+)", c)))
    if n is None:
        n = len(q_idx)
        if n == 0:
            raise LogFormatError(f"{src}: the log has no joint position columns q_1, q_2, ...", ["q_1"])
    missing_q = [f"q_{i}" for i in range(1, n + 1) if i not in q_idx]
    extra_q = [f"q_{i}" for i in q_idx if i > n]
    who = f"robot {robot_name!r}" if robot_name else "the robot"
    if missing_q or extra_q:
        found = f"q_1..q_{max(q_idx)}" if q_idx else "no q_ column"
        raise LogFormatError(
            f"{src}: {who} has {n} joints, the log has {len(q_idx)} joint columns ({found}); "
            + (f"missing {', '.join(missing_q)}; " if missing_q else "")
            + "replay it with the robot it was written for (elasticjoint replay --robot NAME)",
            missing=missing_q,
        )
    names = meta.get("joint_names")
    if robot_name and names and len(names) != n:
        raise LogFormatError(f"{src}: the log's joints {names} are not those of {who}", missing=[])
    q = np.column_stack([np.asarray(cols[f"q_{i}"], dtype=float) for i in range(1, n + 1)])
    if q.shape[0] != t.size or not np.all(np.isfinite(q)):
        raise LogFormatError(f"{src}: the joint positions q_1..q_{n} must be finite, one per sample of t")

    sigma = np.asarray(cols["sigma"], dtype=float) if "sigma" in cols else None
    scenario_name = (meta.get("metadata") or {}).get("scenario")
    if threshold is None and meta.get("threshold") is not None:
        known_threshold: float | None = float(meta["threshold"])
    else:
        known_threshold = None if threshold is None else float(threshold)
        if known_threshold is None and scenario_name:
            from .scenarios import SCENARIOS

            if scenario_name in SCENARIOS:
                known_threshold = float(SCENARIOS[scenario_name].monitor.threshold)
    if threshold is not None:
        if not (math.isfinite(float(threshold)) and float(threshold) > 0):
            raise ParameterError("threshold", threshold, "must be a positive number [W]")
        if sigma is None:
            raise LogFormatError(
                f"{src}: a threshold was given but the log lacks the residual column sigma", missing=["sigma"]
            )
        detected = np.abs(sigma) > float(threshold)
    elif "collision" in cols:
        detected = np.nan_to_num(np.asarray(cols["collision"], dtype=float)) != 0
        if known_threshold is None and sigma is not None and detected.any():
            # the smallest |sigma| the log flags: just above eps at the log's rate
            known_threshold = float(np.min(np.abs(sigma[detected])))
    elif sigma is not None and known_threshold is not None:
        detected = np.abs(sigma) > known_threshold
    else:
        raise LogFormatError(
            f"{src}: the log lacks the detector state: the column collision "
            "(or sigma, with a threshold: elasticjoint replay --threshold EPS)",
            missing=["collision"] if sigma is not None else ["collision", "sigma"],
        )

    tip = _group(cols, ["tip_x", "tip_y", "tip_z"], "actual tool-tip columns", src)
    tip_d = _group(cols, ["tip_d_x", "tip_d_y", "tip_d_z"], "desired tool-tip columns", src)
    labels: list[str] = []
    for c in cols:
        m = re.fullmatch(r"contact_(.+)_[pf][xyz]", c)
        if m and m.group(1) not in labels:
            labels.append(m.group(1))
    contacts: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for lab in labels:
        p = _group(cols, [f"contact_{lab}_p{a}" for a in "xyz"], f"contact {lab} columns", src)
        f = _group(cols, [f"contact_{lab}_f{a}" for a in "xyz"], f"contact {lab} columns", src)
        assert p is not None and f is not None
        contacts[lab] = (np.nan_to_num(p), np.nan_to_num(f))
    for name, arr in (("tip", tip), ("tip_d", tip_d)):
        if arr is not None and not np.all(np.isfinite(arr)):
            raise LogFormatError(f"{src}: the {name}_x/y/z columns must be finite")
    title = meta.get("title") or (meta.get("metadata") or {}).get("title") or Path(src).stem
    return ReplayData(
        t=t,
        q=q,
        detected=np.asarray(detected, dtype=bool),
        sigma=sigma,
        threshold=known_threshold,
        tip=tip,
        tip_desired=tip_d,
        contacts=contacts,
        robot_name=meta.get("robot_name"),
        title=str(title),
    )


def _resolve_robot(robot: Any, meta: Mapping[str, Any]) -> Any:
    """The ElasticRobot to draw: the one given, the one named, or the one the log names."""
    from .robot import ElasticRobot, load_robot

    if isinstance(robot, ElasticRobot):
        return robot
    return load_robot(robot or meta.get("robot_name") or "elbow3r")


# ------------------------------------------------------------------- geometry helpers


def _rot_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking +y (Three.js cylinders' axis) to the unit vector ``direction``."""
    y = np.array([0.0, 1.0, 0.0])
    d = direction / np.linalg.norm(direction)
    v = np.cross(y, d)
    c = float(np.dot(y, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def _homogeneous(
    R: np.ndarray | None = None, p: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def _decimate(points: np.ndarray, spacing: float) -> np.ndarray:
    """Indices of a polyline's points at least ``spacing`` apart (first and last kept)."""
    keep = [0]
    last = points[0]
    for i in range(1, len(points)):
        if np.linalg.norm(points[i] - last) >= spacing:
            keep.append(i)
            last = points[i]
    if keep[-1] != len(points) - 1 and np.linalg.norm(points[-1] - points[keep[-1]]) > 1e-9:
        keep.append(len(points) - 1)
    return np.asarray(keep)


def _tube(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
    """Vertices and faces of a tube along a polyline (parallel-transport frames)."""
    pts = [points[0]]
    for p in points[1:]:
        if np.linalg.norm(p - pts[-1]) > 1e-7:
            pts.append(p)
    if len(pts) < 2:
        return None
    P = np.asarray(pts)
    T = np.gradient(P, axis=0)
    T /= np.linalg.norm(T, axis=1, keepdims=True)
    ref = np.array([0.0, 0.0, 1.0]) if abs(T[0, 2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    N = np.empty_like(P)
    n0 = np.cross(T[0], ref)
    N[0] = n0 / np.linalg.norm(n0)
    for i in range(1, len(P)):
        v = N[i - 1] - np.dot(N[i - 1], T[i]) * T[i]
        norm = np.linalg.norm(v)
        N[i] = v / norm if norm > 1e-9 else N[i - 1]
    B = np.cross(T, N)
    a = np.linspace(0.0, 2.0 * np.pi, sides, endpoint=False)
    ring = np.cos(a)[None, :, None] * N[:, None, :] + np.sin(a)[None, :, None] * B[:, None, :]
    verts = (P[:, None, :] + radius * ring).reshape(-1, 3)
    faces = []
    for i in range(len(P) - 1):
        for k in range(sides):
            a0, a1 = i * sides + k, i * sides + (k + 1) % sides
            b0, b1 = a0 + sides, a1 + sides
            faces.append((a0, b0, b1))
            faces.append((a0, b1, a1))
    return verts.astype(np.float32), np.asarray(faces, dtype=np.uint32)


def _intervals(t: np.ndarray, on: np.ndarray, hold: float = 0.0) -> list[tuple[float, float]]:
    """Intervals [start, end) of the samples where ``on``; each lasts at least ``hold``; merged."""
    on = np.asarray(on, dtype=bool)
    if not on.any():
        return []
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    edges = np.flatnonzero(np.diff(np.concatenate([[0], on.astype(np.int8), [0]])))
    out: list[tuple[float, float]] = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        start = float(t[a])
        end = float(t[b]) if b < t.size else float(t[-1]) + dt
        end = max(end, start + hold)
        if out and start <= out[-1][1]:
            out[-1] = (out[-1][0], max(out[-1][1], end))
        else:
            out.append((start, end))
    return out


def _visible_at(intervals: Sequence[tuple[float, float]], t: float) -> bool:
    return any(a <= t < b for a, b in intervals)


def _nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, the first >= x."""
    p = 10.0 ** math.floor(math.log10(x))
    return next(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p >= x - 1e-12)


def _frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Sample indices of the frames: about ``fps`` per simulated second, first and last included."""
    span = float(t[-1] - t[0])
    count = max(int(math.floor(span * fps + 1e-9)) + 1, 1)
    wanted = t[0] + np.arange(count) / fps
    idx = np.unique(np.clip(np.searchsorted(t, wanted - 1e-12), 0, t.size - 1))
    if idx[-1] != t.size - 1:
        idx = np.append(idx, t.size - 1)
    return idx


# ------------------------------------------------------------------------- the scene


@dataclass
class _NodeState:
    """One node's pose in one frame: a rigid transform, an optional scale."""

    matrix: np.ndarray
    scale: tuple[float, float, float] | None = None


class _Scene:
    """The objects of a replay and their state frame by frame (shared by the live view and HTML)."""

    def __init__(self, data: ReplayData, robot: Any, *, fps: float, force_scale: float | None = None) -> None:
        import pinocchio as pin

        if not (math.isfinite(fps) and fps > 0):
            raise ParameterError("fps", fps, "must be a positive number of frames per second")
        self.pin = pin
        self.data = data
        self.robot = robot
        self.fps = float(fps)
        if robot.urdf_path is None:
            raise ModelError(
                f"robot {robot.name!r} has no URDF file to draw its visual geometry from", robot.name
            )
        self.model = robot.model
        self.mdata = self.model.createData()
        try:
            self.visual_model = pin.buildGeomFromUrdf(
                self.model,
                str(robot.urdf_path),
                pin.GeometryType.VISUAL,
                package_dirs=list(robot.package_dirs) or None,
            )
        except (RuntimeError, ValueError) as exc:
            raise ModelError(
                f"cannot load the visual geometry of robot {robot.name!r} from {str(robot.urdf_path)!r} "
                f"(package_dirs {list(robot.package_dirs)}): {exc}",
                robot.name,
            ) from exc
        self.visual_data = self.visual_model.createData()
        self.idx = _frame_indices(data.t, self.fps)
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
        self.detections = _intervals(data.t, data.detected, MIN_DETECTION_DISPLAY)
        self.force_intervals: dict[str, list[tuple[float, float]]] = {}
        self.force_frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for lab, (p, f) in data.contacts.items():
            mag = np.linalg.norm(f, axis=1)
            on = mag > 1e-9 * max(fmax, 1e-300)
            if not on.any():
                continue
            self.force_intervals[lab] = _intervals(data.t, on)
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
        keep = _decimate(tip, 0.003 * self.robot_size)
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
        mc = _meshcat()
        mg = mc.geometry
        # the look of the page first: a browser that connects to a live viewer gets the
        # scene in the order it was first built
        vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        vis["/Background"].set_property("bottom_color", [0.82, 0.84, 0.87])
        vis["/Axes"].set_property("visible", False)
        vis["/Grid"].set_property("visible", False)
        vis[_HUD].delete()
        vis["/meshcat/elasticjoint"].delete()
        self._camera(vis)
        self._floor(vis)

        MeshcatVisualizer = _pinocchio_meshcat_visualizer()
        pviz = MeshcatVisualizer(
            self.model, None, self.visual_model, data=self.mdata, visual_data=self.visual_data
        )
        import warnings

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            pviz.initViewer(viewer=vis)
            pviz.loadViewerModel(rootNodeName=_ROBOT)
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
            pts = self.data.tip_desired[_decimate(self.data.tip_desired, 0.003 * self.robot_size)]
            tube = _tube(pts, radius * 0.8)
            if tube is not None:
                vis[_TIP + "/desired"].set_object(
                    mg.TriangularMeshGeometry(*tube), mg.MeshLambertMaterial(color=DESIRED_COLOR)
                )
        trace_mat = mg.MeshLambertMaterial(color=TRACE_COLOR)
        for k, (_, pts) in enumerate(self.trace_chunks):
            tube = _tube(pts, radius)
            if tube is not None:
                vis[f"{_TIP}/trace/{k:04d}"].set_object(mg.TriangularMeshGeometry(*tube), trace_mat)

        # force arrows, pushing: the group sits at the point of application with +y along
        # the force; the head ends at the point, the shaft (scaled) and the tail (with the
        # label) move back with the magnitude. Drawn over the links, so that a force on a
        # link's axis is seen.
        arrow_mat = _RawMaterial(
            "MeshLambertMaterial", color=FORCE_COLOR, side=0, depthTest=False, depthWrite=False
        )
        h = self.head_length
        for lab in self.force_frames:
            base = f"{_FORCES}/{lab}"
            _set_raw(vis, base + "/point", _OnTop(mg.Sphere(2.0 * self.shaft_radius), arrow_mat, 6))
            _set_raw(vis, base + "/shaft/body", _OnTop(mg.Cylinder(1.0, self.shaft_radius), arrow_mat, 5))
            vis[base + "/shaft/body"].set_transform(_homogeneous(p=(0.0, 0.5, 0.0)))
            cone = mg.Cylinder(h, radiusTop=0.0, radiusBottom=self.head_radius)
            _set_raw(vis, base + "/head/body", _OnTop(cone, arrow_mat, 6))
            vis[base + "/head"].set_transform(_homogeneous(p=(0.0, -h, 0.0)))
            vis[base + "/head/body"].set_transform(_homogeneous(p=(0.0, 0.5 * h, 0.0)))
            _set_raw(vis, base + "/tail/label", _text_sprite(lab, 0.13 * self.robot_size))
            vis[base + "/tail/label"].set_transform(_homogeneous(p=(0.0, -0.035 * self.robot_size, 0.0)))

        self._hud(vis)
        self.apply_frame(vis, 0, {})

    def _floor(self, vis: Any) -> None:
        """A grid on the floor under the workspace (Meshcat's own is 20 m wide)."""
        mg = _meshcat().geometry
        span = 2.2 * self.extent
        step = _nice_step(span / 16.0)
        half = step * math.ceil(0.5 * span / step)
        cx, cy = (round(float(self.center[i]) / step) * step for i in (0, 1))
        ticks = np.arange(-half, half + 0.5 * step, step)
        lines = []
        for x in ticks:
            lines += [(cx + x, cy - half, 0.0), (cx + x, cy + half, 0.0)]
            lines += [(cx - half, cy + x, 0.0), (cx + half, cy + x, 0.0)]
        pts = np.asarray(lines, dtype=np.float32).T
        vis[_ROOT + "/floor"].set_object(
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
        path = self.tip[_decimate(self.tip, 0.02 * self.extent)]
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
        vis[_ROOT].set_transform(_homogeneous(p=-target))
        rel = eye - target
        # Meshcat's camera lives in a y-up frame: world (x, y, z) -> (x, z, -y)
        vis[_CAMERA].set_property("position", [float(rel[0]), float(rel[2]), float(-rel[1])])
        vis[_CAMERA].set_property("fov", CAMERA_FOV)

    def _hud(self, vis: Any) -> None:
        """The detector display, a child of the camera: it stays at the top of the view."""
        mg = _meshcat().geometry

        def basic(color: int) -> _RawMaterial:
            return _RawMaterial(
                "MeshBasicMaterial", color=color, depthTest=False, depthWrite=False, transparent=True
            )

        # 0.5 m in front of the camera; u scales the layout to the field of view
        z = -0.5
        u = 0.5 * math.tan(math.radians(CAMERA_FOV / 2.0)) / 0.3837
        y = 0.325 * u
        self.hud_on = _HUD + "/on"
        self.hud_off = _HUD + "/off"
        lamp = _FacingDisc(0.014 * u)
        _set_raw(vis, self.hud_on + "/lamp", _OnTop(lamp, basic(DETECTED_COLOR)))
        _set_raw(vis, self.hud_off + "/lamp", _OnTop(lamp, basic(IDLE_COLOR)))
        for node, text in ((self.hud_on, "COLLISION DETECTED"), (self.hud_off, "no collision")):
            width = 0.25 * u
            _set_raw(vis, node + "/text", _text_sprite(text, width, 22))
            left = (-0.125 - 0.1) * u + 0.025 * u
            vis[node + "/lamp"].set_transform(_homogeneous(p=((-0.125 - 0.1) * u, y, z)))
            drop = 0.3 * 22 / 256 * width  # the canvas draws text above its middle line
            x = left + 0.5 * width * _text_width(text, 22) / 256
            vis[node + "/text"].set_transform(_homogeneous(p=(x, y - drop, z)))
        self.gauge = None
        if self.data.sigma is not None and self.gauge_range:
            w, h = 0.25 * u, 0.007 * u
            gy = y - 0.03 * u
            x0 = (-0.125 - 0.1) * u
            _set_raw(vis, _HUD + "/gauge/back", _OnTop(mg.Box([w, h, 0.001]), basic(0xD8D8D8)))
            vis[_HUD + "/gauge/back"].set_transform(_homogeneous(p=(x0 + w / 2, gy, z)))
            vis[_HUD + "/gauge/fill"].set_transform(
                _homogeneous(p=(x0, gy, z)) @ np.diag([1e-4, 1.0, 1.0, 1.0])
            )
            _set_raw(vis, _HUD + "/gauge/fill/bar", _OnTop(mg.Box([1.0, h, 0.001]), basic(GAUGE_COLOR), 11))
            vis[_HUD + "/gauge/fill/bar"].set_transform(_homogeneous(p=(0.5, 0.0, 0.0)))
            if self.data.threshold:
                xe = x0 + w * self.data.threshold / self.gauge_range
                tick = _OnTop(mg.Box([0.0025 * u, 2.6 * h, 0.001]), basic(DETECTED_COLOR), 12)
                _set_raw(vis, _HUD + "/gauge/eps", tick)
                vis[_HUD + "/gauge/eps"].set_transform(_homogeneous(p=(xe, gy, z)))
            label, lw = "|sigma|   (red tick: threshold)", 0.25 * u
            _set_raw(vis, _HUD + "/gauge/label", _text_sprite(label, lw, 15))
            left = x0 + w + 0.012 * u
            x = left + 0.5 * lw * _text_width(label, 15) / 256
            vis[_HUD + "/gauge/label"].set_transform(_homogeneous(p=(x, gy - 0.3 * 15 / 256 * lw, z)))
            self.gauge = (w, _HUD + "/gauge/fill", (x0, gy, z))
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
            node = f"{_HUD}/legend/{i}"
            _set_raw(vis, node + "/swatch", _OnTop(_FacingDisc(0.008 * u), basic(color)))
            vis[node + "/swatch"].set_transform(_homogeneous(p=(x, ly, z)))
            width = 0.25 * u
            tw = width * _text_width(text, 18) / 256
            _set_raw(vis, node + "/text", _text_sprite(text, width, 18))
            vis[node + "/text"].set_transform(
                _homogeneous(p=(x + 0.018 * u + 0.5 * tw, ly - 0.3 * 18 / 256 * width, z))
            )
            x += 0.018 * u + tw + 0.05 * u

    # -- frames
    def frame_nodes(self, k: int) -> dict[str, _NodeState]:
        """Pose of every animated node at frame ``k``."""
        out: dict[str, _NodeState] = {}
        for name, path in self.robot_paths.items():
            s = self.mesh_scales[name]
            out[path] = _NodeState(self._robot_frames[name][k], None if s == (1.0, 1.0, 1.0) else s)
        for lab, (p, f) in self.force_frames.items():
            base = f"{_FORCES}/{lab}"
            mag = float(np.linalg.norm(f[k]))
            total = max(mag * self.force_scale, 1e-6)
            R = _rot_y_to(f[k]) if mag > 0 else np.eye(3)
            shrink = min(1.0, total / (2.0 * self.head_length))
            length = total / shrink
            shaft = max(length - self.head_length, 1e-6)
            out[base] = _NodeState(_homogeneous(R, p[k]), (shrink, shrink, shrink))
            out[base + "/shaft"] = _NodeState(_homogeneous(p=(0.0, -length, 0.0)), (1.0, shaft, 1.0))
            out[base + "/tail"] = _NodeState(_homogeneous(p=(0.0, -length, 0.0)))
        if self.gauge is not None:
            i0 = self.idx[k - 1] + 1 if k > 0 else 0
            i1 = self.idx[k] + 1
            level = float(np.max(np.abs(self.data.sigma[i0:i1]))) / self.gauge_range
            width, path, origin = self.gauge
            out[path] = _NodeState(_homogeneous(p=origin), (max(min(level, 1.0), 1e-4) * width, 1.0, 1.0))
        return out

    def visibility(self) -> dict[str, tuple[bool, list[tuple[float, float]]]]:
        """Node -> (visible outside the intervals?, intervals where it is the opposite)."""
        out: dict[str, tuple[bool, list[tuple[float, float]]]] = {}
        end = float(self.data.t[-1]) + 1.0
        for lab, iv in self.force_intervals.items():
            out[f"{_FORCES}/{lab}"] = (False, iv)
        out[self.hud_on] = (False, self.detections)
        out[self.hud_off] = (True, self.detections)
        for k, (t_on, _) in enumerate(self.trace_chunks):
            out[f"{_TIP}/trace/{k:04d}"] = (False, [(t_on, end)])
        return out

    def visible_at(self, t: float) -> dict[str, bool]:
        return {
            path: (not default) if _visible_at(iv, t) else default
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
        mc = _meshcat()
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
            keys = [(t0, default if not _visible_at(iv, t0) else not default)]
            for a, b in iv:
                for tt, val in ((a, not default), (b, default)):
                    if t0 < tt < t1:
                        keys.append((tt, val))
            keys.append((t1, (not default) if _visible_at(iv, t1) else default))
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


# --------------------------------------------------------------- meshcat extensions


class _FacingDisc:
    """A flat disc facing the camera (a Three.js CircleGeometry lies in its xy plane)."""

    def __init__(self, radius: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.radius = radius

    def intrinsic_transform(self) -> np.ndarray:
        return np.eye(4)

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault("geometries", []).append(
            {"uuid": self.uuid, "type": "CircleGeometry", "radius": self.radius, "segments": 40}
        )
        return self.uuid


class _RawSetObject:
    """A set_object command for an object that lowers itself (sprites, meshes with a render order)."""

    def __init__(self, obj: Any, path: Any) -> None:
        self.obj = obj
        self.path = path

    def lower(self) -> dict:
        return {"type": "set_object", "object": self.obj.lower(), "path": self.path.lower()}


def _set_raw(vis: Any, path: str, obj: Any) -> None:
    node = vis[path]
    node.window.send(_RawSetObject(obj, node.path))


class _RawMaterial:
    """A Three.js material given by its JSON fields (for depthTest and SpriteMaterial)."""

    field = "materials"

    def __init__(self, type_: str, texture: Any = None, **props: Any) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.type = type_
        self.texture = texture
        self.props = props

    def lower_in_object(self, object_data: dict) -> str:
        data = {"uuid": self.uuid, "type": self.type, **self.props}
        if self.texture is not None:
            data["map"] = self.texture.lower_in_object(object_data)
        object_data.setdefault(self.field, []).append(data)
        return self.uuid


class _OnTop:
    """A mesh drawn over everything else (HUD), with a render order."""

    def __init__(self, geometry: Any, material: Any, order: int = 10) -> None:
        mg = _meshcat().geometry
        self.inner = mg.Mesh(geometry, material)
        self.order = order

    def lower(self) -> dict:
        data = self.inner.lower()
        data["object"]["renderOrder"] = self.order
        return data


class _Sprite:
    """A Three.js Sprite (always faces the camera) with a material, ``width`` wide."""

    def __init__(self, material: Any, width: float, height: float) -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.material = material
        self.scale = (width, height)

    def lower(self) -> dict:
        data: dict[str, Any] = {
            "metadata": {"version": 4.5, "type": "Object"},
            "geometries": [],
            "materials": [],
            "textures": [],
            "object": {
                "uuid": self.uuid,
                "type": "Sprite",
                "material": self.material.uuid,
                "matrix": [self.scale[0], 0, 0, 0, 0, self.scale[1], 0, 0, 0, 0, 1, 0, 0, 0, 0, 1],
                "renderOrder": 20,
            },
        }
        self.material.lower_in_object(data)
        return data


class _TextTexture:
    """Meshcat's ``_text`` texture: the text drawn in black on a 256 x 256 canvas."""

    field = "textures"

    def __init__(self, text: str, font_size: int = 64, font_face: str = "sans-serif") -> None:
        import uuid

        self.uuid = str(uuid.uuid1())
        self.text = text
        self.font_size = font_size
        self.font_face = font_face

    def lower_in_object(self, object_data: dict) -> str:
        object_data.setdefault(self.field, []).append(
            {
                "uuid": self.uuid,
                "type": "_text",
                "text": self.text,
                "font_size": self.font_size,
                "font_face": self.font_face,
            }
        )
        return self.uuid


def _text_width(text: str, font_size: int) -> float:
    """Rough width of ``text`` in canvas pixels (sans-serif), at most the canvas' 256."""
    wide = sum(0.72 if c.isupper() else 0.3 if c in " il|()." else 0.56 for c in text)
    return min(256.0, wide * font_size)


def _text_sprite(text: str, width: float, font_size: int = 64) -> _Sprite:
    tex = _TextTexture(text, font_size, "sans-serif")
    mat = _RawMaterial("SpriteMaterial", texture=tex, transparent=True, depthTest=False, depthWrite=False)
    return _Sprite(mat, width, width)


# ---------------------------------------------------------- the static HTML "window"


_ANIMATED_KEYS = ("visible", "position", "quaternion", "scale")


class _RecordingWindow:
    """A stand-in for meshcat's ViewerWindow that keeps the scene in memory.

    It stores the commands in the same scene tree as meshcat's server
    (``meshcat.servers.tree``) and ``get_scene()`` returns the same static HTML
    as the server's ``get_scene`` (meshcat's ``main.min.js`` and the commands
    as base64 msgpack), without starting a server or opening a port.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = None
        self.zmq_url = None
        self.count = 0

    def send(self, command: Any) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        path = [p for p in data.get("path", "").split("/") if p]
        packed = umsgpack.packb(data, force_float_precision="single")
        node = find_node(self.tree, path)
        kind = data["type"]
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                from meshcat.servers.tree import SceneTree

                self.tree = SceneTree()

    def drop_static(self, paths: Sequence[str], keys: Sequence[str] = _ANIMATED_KEYS) -> None:
        """Forget the static pose and visibility of animated nodes.

        Three.js' animation mixer only writes a property when its value differs
        from the one it wrote last (at first, the one it found when the
        animation was loaded, before these commands ran); a static value sent
        after that would stick. Without them the mixer owns these properties.
        """
        import umsgpack
        from meshcat.servers.tree import find_node

        for path in paths:
            node = find_node(self.tree, [p for p in path.split("/") if p])
            node.transform = None
            node.properties = [p for p in node.properties if umsgpack.unpackb(p).get("property") not in keys]

    def commands(self) -> list[bytes]:
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def get_scene(self) -> str:
        meshcat = _meshcat()
        js_path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
        commands = "".join(
            '\nfetch("data:application/octet-binary;base64,{}")\n'
            "    .then(res => res.arrayBuffer())\n"
            "    .then(buffer => viewer.handle_command_bytearray(new Uint8Array(buffer)));\n".format(
                base64.b64encode(c).decode("ascii")
            )
            for c in self.commands()
        )
        return _STATIC_TEMPLATE.format(mainminjs=js_path.read_text(encoding="utf-8"), commands=commands)

    def get_image(self) -> Any:
        raise ElasticJointError("a static replay has no browser to take an image from: use screenshot()")

    def close(self) -> None:
        pass


# The page meshcat's server writes for get_scene (meshcat 0.3), verbatim.
_STATIC_TEMPLATE = """
                <!DOCTYPE html>
                <html>
                    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
                    <body>
                        <div id="meshcat-pane">
                        </div>
                        <script>
                            {mainminjs}
                        </script>
                        <script>
                            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
                            {commands}
                        </script>
                         <style>
                            body {{margin: 0; }}
                            #meshcat-pane {{
                                width: 100vw;
                                height: 100vh;
                                overflow: hidden;
                            }}
                        </style>
                        <script id="embedded-json"></script>
                    </body>
                </html>
            """

_HEAD_SCRIPT = """<script>
/* elasticjoint: record the page's errors (for tests and for the curious: window.elasticjoint) */
window.elasticjoint = {ready: false, errors: [], warnings: [], commands: 0};
(function () {
  var ej = window.elasticjoint;
  window.addEventListener("error", function (e) {
    ej.errors.push("Uncaught " + (e.message || e.error) + " (" + (e.filename || "") + ":" + (e.lineno || 0) + ")");
  });
  window.addEventListener("unhandledrejection", function (e) {
    ej.errors.push("Unhandled rejection: " + (e.reason && (e.reason.stack || e.reason.message) || e.reason));
  });
  var error = console.error, warn = console.warn;
  console.error = function () { ej.errors.push(Array.prototype.join.call(arguments, " ")); error.apply(console, arguments); };
  console.warn = function () { ej.warnings.push(Array.prototype.join.call(arguments, " ")); warn.apply(console, arguments); };
})();
</script>
"""

_TAIL_SCRIPT = """<div id="elasticjoint-status" hidden data-ready="0"></div>
<script>
/* elasticjoint replay of {title_js}.
   Open with #t=SECONDS (or ?t=SECONDS) to start paused at that time. */
(function () {{
  var ej = window.elasticjoint, expected = {count};
  var handle = viewer.handle_command_bytearray.bind(viewer);
  function param(name) {{
    var s = location.search.replace(/^\\?/, "") + "&" + location.hash.replace(/^#/, "");
    var m = new RegExp("(?:^|&)" + name + "=([^&]*)").exec(s);
    return m ? decodeURIComponent(m[1]) : null;
  }}
  function status() {{
    var el = document.getElementById("elasticjoint-status");
    el.dataset.ready = ej.ready ? "1" : "0";
    el.dataset.commands = String(ej.commands);
    el.dataset.time = String(ej.time);
    el.dataset.duration = String(viewer.animator.duration);
    el.dataset.errors = JSON.stringify(ej.errors);
    el.dataset.warnings = JSON.stringify(ej.warnings);
    var c = viewer.camera, g = viewer.controls.target;
    el.dataset.camera = JSON.stringify({{position: [c.position.x, c.position.y, c.position.z],
                                         target: [g.x, g.y, g.z], fov: c.fov}});
  }}
  function ready() {{
    viewer.gui.open();
    if (viewer.gui.__folders["Scene"]) viewer.gui.__folders["Scene"].close();
    var t = parseFloat(param("t"));
    if (isFinite(t)) {{
      viewer.animator.pause();
      viewer.animator.seek(t);
      viewer.animator.display_progress(t);
    }}
    ej.time = isFinite(t) ? t : null;
    ej.ready = true;
    viewer.set_dirty();
    status();
  }}
  viewer.handle_command_bytearray = function (bytes) {{
    try {{ handle(bytes); }} finally {{
      ej.commands += 1;
      if (ej.commands === expected) {{ ready(); }}
      status();
    }}
  }};
  window.addEventListener("error", status);
  window.addEventListener("unhandledrejection", function () {{ setTimeout(status, 0); }});
  status();
}})();
</script>
"""


def _finish_html(page: str, scene: _Scene, count: int) -> str:
    """Meshcat's static page plus the title, the error log, the camera target and the #t= seek."""
    title = f"elasticjoint replay: {scene.data.title} ({scene.robot.name})"
    page = page.replace("<title>MeshCat</title>", f"<title>{_html.escape(title)}</title>", 1)
    if "</head>" in page:
        page = page.replace("</head>", _HEAD_SCRIPT + "</head>", 1)
    else:  # pragma: no cover - another meshcat template
        page = _HEAD_SCRIPT + page
    tail = _TAIL_SCRIPT.format(
        title_js=json.dumps(title).replace("*/", "* /"),
        count=count,
    )
    i = page.rfind("</body>")
    return page[:i] + tail + page[i:] if i >= 0 else page + tail


# ----------------------------------------------------------------------- public API


def _prepare(source: Any, robot: Any, threshold: float | None) -> tuple[ReplayData, Any]:
    read = _columns_of(source)
    robot_obj = _resolve_robot(robot, read[1])
    data = _replay_data(read, robot_obj.n, threshold, robot_obj.name)
    return data, robot_obj


def write_replay(
    run_or_result_or_path: Any,
    html_path: str | os.PathLike[str],
    robot: Any = None,
    fps: float = 30.0,
    threshold: float | None = None,
    *,
    force_scale: float | None = None,
) -> Path:
    """Write a self-contained HTML replay of a run; return its path.

    Args:
        run_or_result_or_path: a :class:`~elasticjoint.scenarios.ScenarioRun`,
            a :class:`~elasticjoint.simulation.SimulationResult`, or the path
            of a CSV or NPZ log written by ``elasticjoint reproduce``.
        html_path: the file to write (its directory is created).
        robot: an :class:`~elasticjoint.robot.ElasticRobot` or a robot name;
            default: the one the run or the NPZ log names, else ``"elbow3r"``.
        fps: frames per simulated second of the animation (the log is
            subsampled to it; detections and force on/off times keep the
            log's resolution).
        threshold: the detector threshold ``eps`` [W]: with it the detector
            state is ``|sigma| > threshold``; without it, the log's
            ``collision`` column (or the scenario's threshold).
        force_scale: arrow length per newton [m/N]; default: the largest
            force of the run is 45 % of the workspace's size.

    The page is meshcat's static HTML (``static_html()`` after
    ``set_animation()``): the robot, the forces, the tool-tip paths and the
    detector display described in the module's docstring. Open it from disk;
    ``#t=SECONDS`` in its URL opens it paused at that time.

    Raises:
        LogFormatError: the log lacks what the replay reads (the message and
            ``.missing`` name it), or has another number of joints than the robot.
        ModelError: the robot's visual geometry cannot be loaded.
        ImportError: meshcat is not installed.
    """
    mc = _meshcat()
    data, robot_obj = _prepare(run_or_result_or_path, robot, threshold)
    scene = _Scene(data, robot_obj, fps=fps, force_scale=force_scale)
    window = _RecordingWindow()
    vis = mc.Visualizer(window=window)
    scene.load(vis)
    anim = scene.animation()
    window.drop_static([path.lower() for path in anim.clips])
    vis.set_animation(anim, play=True, repetitions=1)
    page = vis.static_html()
    page = _finish_html(page, scene, len(window.commands()))
    out = Path(html_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(page, encoding="utf-8")
    return out


def replay_command(
    log: str | os.PathLike[str],
    html: str | os.PathLike[str],
    robot: str | None = "elbow3r",
    fps: float = 30.0,
    threshold: float | None = None,
) -> Path:
    """``elasticjoint replay LOG --html HTML``: write the replay of a CSV/NPZ log.

    An NPZ log's own robot name (its metadata) wins over ``robot``, which
    names the robot of a CSV log (CSV logs do not record it).
    """
    path = Path(log)
    name = robot
    if path.suffix.lower() == ".npz" and path.is_file():
        _, meta, _ = _read_log(path)
        if meta.get("robot_name"):
            name = meta["robot_name"]
    return write_replay(path, html, robot=name, fps=fps, threshold=threshold)


# ---------------------------------------------------------------------- live view

_LIVE: dict[str, Any] = {}


def _live_visualizer() -> Any:
    """A Meshcat server on 127.0.0.1 (started once per process) and a client for it."""
    mc = _meshcat()
    vis = _LIVE.get("vis")
    if vis is None:
        vis = mc.Visualizer()
        _LIVE["vis"] = vis
    return vis


def _close_live() -> None:
    vis = _LIVE.pop("vis", None)
    if vis is None:
        return
    proc = getattr(vis.window, "server_proc", None)
    try:
        vis.window.zmq_socket.close(linger=0)
    except Exception:  # pragma: no cover - best effort
        pass
    if proc is not None:
        proc.kill()
        proc.wait()


def _paced(
    times: np.ndarray,
    speed: float,
    clock: Callable[[], float] = _time.perf_counter,
    sleep: Callable[[float], None] = _time.sleep,
) -> Iterator[int]:
    """Frame indices, each yielded when its (scaled) time has come on ``clock``.

    Frame ``k`` is due ``(times[k] - times[0]) / speed`` seconds after the
    start; when showing frames falls behind, late frames are skipped (the
    last frame is always shown).
    """
    rel = (np.asarray(times, dtype=float) - float(times[0])) / float(speed)
    last = len(rel) - 1
    start = clock()
    shown = -1
    while True:
        now = clock() - start
        k = int(np.searchsorted(rel, now, side="right")) - 1
        k = min(max(k, 0), last)
        if k > shown:
            yield k
            shown = k
        if shown >= last:
            return
        wait = rel[shown + 1] - (clock() - start)
        if wait > 0:
            sleep(wait)


def play(
    run_or_result: Any,
    speed: float = 1.0,
    robot: Any = None,
    *,
    fps: float = 30.0,
    threshold: float | None = None,
    wait: bool | None = None,
    vis: Any = None,
) -> Any:
    """Animate a run in a live Meshcat viewer, paced to wall-clock time; return the visualizer.

    Starts a Meshcat server on 127.0.0.1 (once per process: later calls reuse
    it), prints its URL, draws the scene of :func:`write_replay` and sends
    one frame every ``1 / fps`` simulated seconds, each when
    ``(t - t_0) / speed`` seconds of wall-clock time have passed (frames are
    skipped if sending falls behind). The simulation is not involved: the
    run is complete before the first frame.

    Args:
        run_or_result: a ScenarioRun, a SimulationResult or a CSV/NPZ log path.
        speed: playback speed (2.0: twice as fast as real time), > 0.
        robot: as for :func:`write_replay`.
        fps: frames per simulated second.
        threshold: as for :func:`write_replay`.
        wait: wait for a browser to connect before animating. Default: only
            when stdin and stdout are a terminal (Ctrl-C skips the view).
        vis: a ``meshcat.Visualizer`` to draw into instead of starting a server.
    """
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
        raise ParameterError("speed", speed, "must be a positive playback speed")
    _meshcat()
    data, robot_obj = _prepare(run_or_result, robot, threshold)
    scene = _Scene(data, robot_obj, fps=fps)
    if vis is None:
        vis = _live_visualizer()
    url = vis.url() if hasattr(vis, "url") else None
    span = float(data.t[-1] - data.t[0])
    print(
        f"elasticjoint: live view of {data.title} at {url} "
        f"({span:g} s of simulated time at speed {speed:g}: {span / speed:.1f} s)",
        flush=True,
    )
    if wait is None:
        wait = bool(sys.stdin and sys.stdin.isatty() and sys.stdout.isatty()) and url is not None
    scene.load(vis)
    if wait:
        print(
            f"elasticjoint: open {url} in a browser; the replay starts when it connects (Ctrl-C: skip)",
            flush=True,
        )
        try:
            vis.wait()
        except KeyboardInterrupt:
            print("elasticjoint: live view skipped", flush=True)
            _close_live()
            return None
    sent: dict[str, Any] = {}
    for k in _paced(scene.times, speed):
        scene.apply_frame(vis, k, sent)
    return vis


# ------------------------------------------------------------------ browser capture


_CHROMIUM_NAMES = (
    "chromium",
    "chromium-browser",
    "google-chrome",
    "google-chrome-stable",
    "chrome",
    "headless_shell",
    "chrome-headless-shell",
)


def find_chromium() -> str | None:
    """The Chromium (or Chrome) executable: $ELASTICJOINT_CHROMIUM, else the first on PATH; or None."""
    env = os.environ.get("ELASTICJOINT_CHROMIUM")
    if env:
        return env if (Path(env).is_file() or shutil.which(env)) else None
    for name in _CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


#: Flags for a headless Chromium on a machine without display, GPU or network.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",  # WebGL in software (SwiftShader), needed without a GPU
    "--use-angle=swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--hide-scrollbars",
    "--mute-audio",
)


@dataclass
class BrowserCapture:
    """What headless Chromium saw of a page.

    Attributes:
        png: the screenshot, or None.
        ready: the replay's script ran to the end (every command handled).
        status: the replay's status fields (commands, time, duration...).
        errors: JavaScript errors: uncaught exceptions, rejections, console.error calls
            (from the page itself and from Chromium's console log).
        console: Chromium's console lines (its stderr log).
        dom: the page's DOM after the time budget.
    """

    png: Path | None
    ready: bool
    status: dict[str, Any]
    errors: list[str]
    console: list[str]
    dom: str


_CONSOLE_RE = re.compile(r':CONSOLE(?:\(\d+\)|:\d+)\] "(.*)", source: (.*)$')


def capture_page(
    html: str | os.PathLike[str],
    png: str | os.PathLike[str] | None = None,
    *,
    time: float | None = None,
    size: tuple[int, int] = (1280, 800),
    chromium: str | None = None,
    budget_ms: int = 8000,
    timeout: float = 120.0,
) -> BrowserCapture:
    """Open a replay from disk (file://) in headless Chromium, optionally seek and take a screenshot.

    ``time`` seeks the animation (``#t=time``); ``budget_ms`` is the virtual
    time the page gets before the DOM is read and the screenshot taken.

    Raises:
        ElasticJointError: no Chromium found, or it failed.
    """
    exe = chromium or find_chromium()
    if exe is None:
        raise ElasticJointError(
            "no Chromium found: install it (Debian: `apt-get install chromium`) or set ELASTICJOINT_CHROMIUM"
        )
    page = Path(html).resolve()
    if not page.is_file():
        raise ElasticJointError(f"no such page: {str(page)!r}")
    url = page.as_uri() + (f"#t={float(time):g}" if time is not None else "")
    with tempfile.TemporaryDirectory(prefix="elasticjoint-chromium-") as profile:
        shot = Path(png).resolve() if png is not None else None
        if shot is not None:
            shot.parent.mkdir(parents=True, exist_ok=True)
            if shot.exists():
                shot.unlink()
        args = [
            exe,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            "--enable-logging=stderr",
            "--v=0",
            f"--window-size={int(size[0])},{int(size[1])}",
            f"--virtual-time-budget={int(budget_ms)}",
            "--dump-dom",
        ]
        if shot is not None:
            args.append(f"--screenshot={shot}")
        args.append(url)
        try:
            proc = subprocess.run(args, capture_output=True, text=True, timeout=timeout, cwd=profile)
        except subprocess.TimeoutExpired as exc:
            raise ElasticJointError(
                f"Chromium did not finish within {timeout:g} s: {' '.join(args)}"
            ) from exc
    dom = proc.stdout
    console = []
    errors = []
    for line in proc.stderr.splitlines():
        m = _CONSOLE_RE.search(line)
        if m:
            console.append(m.group(1))
            msg = m.group(1)
            if "Uncaught" in msg or "Error" in msg.split(":")[0]:
                errors.append(msg)
    status: dict[str, Any] = {}
    m = re.search(r'<div id="elasticjoint-status"([^>]*)>', dom)
    if m:
        for key, val in re.findall(r'data-([a-z]+)="([^"]*)"', m.group(1)):
            val = _html.unescape(val)
            try:
                status[key] = json.loads(val)
            except json.JSONDecodeError:
                status[key] = val
    for e in status.get("errors") or []:
        if e not in errors:
            errors.append(str(e))
    if proc.returncode != 0 and not dom:
        raise ElasticJointError(f"Chromium failed (exit {proc.returncode}): {proc.stderr[-2000:]}")
    if shot is not None and not shot.is_file():
        raise ElasticJointError(f"Chromium wrote no screenshot: {proc.stderr[-2000:]}")
    return BrowserCapture(
        png=shot,
        ready=status.get("ready") == 1,
        status=status,
        errors=errors,
        console=console,
        dom=dom,
    )


def screenshot(
    html: str | os.PathLike[str],
    png: str | os.PathLike[str],
    *,
    time: float | None = None,
    size: tuple[int, int] = (1280, 800),
    chromium: str | None = None,
) -> Path:
    """Take a PNG of a replay with headless Chromium, at simulated time ``time``; return its path.

    Raises:
        ElasticJointError: no Chromium, or the page did not load cleanly
            (the message lists its JavaScript errors).
    """
    cap = capture_page(html, png, time=time, size=size, chromium=chromium)
    if cap.errors or not cap.ready:
        raise ElasticJointError(
            f"the page {str(html)!r} did not load cleanly (ready={cap.ready}): " + "; ".join(cap.errors[:5])
        )
    assert cap.png is not None
    return cap.png


def scene_commands(html: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The Meshcat commands a static replay embeds (decoded msgpack), in page order."""
    import umsgpack

    text = Path(html).read_text(encoding="utf-8")
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', text)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


# ----------------------------------------------------------------------------- CLI


def _main(argv: Sequence[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(prog="python -m elasticjoint.viz", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    shot = sub.add_parser("screenshot", help="take a PNG of an HTML replay with headless Chromium")
    shot.add_argument("html", type=Path)
    shot.add_argument("png", type=Path)
    shot.add_argument("--time", type=float, default=None, help="simulated time to show [s] (default: 0)")
    shot.add_argument("--size", default="1280x800", help="window size WxH (default 1280x800)")
    rep = sub.add_parser("replay", help="write an HTML replay of a CSV/NPZ log (as 'elasticjoint replay')")
    rep.add_argument("log", type=Path)
    rep.add_argument("html", type=Path)
    rep.add_argument("--robot", default="elbow3r")
    rep.add_argument("--fps", type=float, default=30.0)
    rep.add_argument("--threshold", type=float, default=None)
    args = parser.parse_args(argv)
    try:
        if args.command == "screenshot":
            w, _, h = args.size.lower().partition("x")
            path = screenshot(args.html, args.png, time=args.time, size=(int(w), int(h)))
        else:
            path = replay_command(
                args.log, args.html, robot=args.robot, fps=args.fps, threshold=args.threshold
            )
    except ElasticJointError as exc:
        print(f"elasticjoint.viz: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(_main())
