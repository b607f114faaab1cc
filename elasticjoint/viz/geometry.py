"""Geometry and timing helpers of the scene: rotations, tubes along polylines,
on/off intervals, frame indices."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def rot_y_to(direction: np.ndarray) -> np.ndarray:
    """A rotation matrix taking +y (Three.js cylinders' axis) to the unit vector ``direction``."""
    y = np.array([0.0, 1.0, 0.0])
    d = direction / np.linalg.norm(direction)
    v = np.cross(y, d)
    c = float(np.dot(y, d))
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx * (1.0 / (1.0 + c))


def homogeneous(
    R: np.ndarray | None = None, p: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0)
) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def decimate(points: np.ndarray, spacing: float) -> np.ndarray:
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


def tube_mesh(points: np.ndarray, radius: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray] | None:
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


def intervals(t: np.ndarray, on: np.ndarray, hold: float = 0.0) -> list[tuple[float, float]]:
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


def visible_at(intervals: Sequence[tuple[float, float]], t: float) -> bool:
    return any(a <= t < b for a, b in intervals)


def nice_step(x: float) -> float:
    """1, 2 or 5 times a power of ten, the first >= x."""
    p = 10.0 ** math.floor(math.log10(x))
    return next(m * p for m in (1.0, 2.0, 5.0, 10.0) if m * p >= x - 1e-12)


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Sample indices of the frames: about ``fps`` per simulated second, first and last included."""
    span = float(t[-1] - t[0])
    count = max(int(math.floor(span * fps + 1e-9)) + 1, 1)
    wanted = t[0] + np.arange(count) / fps
    idx = np.unique(np.clip(np.searchsorted(t, wanted - 1e-12), 0, t.size - 1))
    if idx[-1] != t.size - 1:
        idx = np.append(idx, t.size - 1)
    return idx
