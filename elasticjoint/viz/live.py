"""The live view: a Meshcat server on 127.0.0.1 and :func:`play`, paced to wall-clock time."""

from __future__ import annotations

import math
import sys
import time as _time
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from ..errors import ParameterError
from .common import meshcat_module
from .data import prepare_replay
from .scene import Scene

_LIVE: dict[str, Any] = {}


def live_visualizer() -> Any:
    """A Meshcat server on 127.0.0.1 (started once per process) and a client for it."""
    mc = meshcat_module()
    vis = _LIVE.get("vis")
    if vis is None:
        vis = mc.Visualizer()
        _LIVE["vis"] = vis
    return vis


def close_live() -> None:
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


def paced(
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
        run_or_result: a ScenarioRun, a SimulationResult or a CSV/Parquet/NPZ log path.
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
    meshcat_module()
    data, robot_obj = prepare_replay(run_or_result, robot, threshold)
    scene = Scene(data, robot_obj, fps=fps)
    if vis is None:
        vis = live_visualizer()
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
            close_live()
            return None
    sent: dict[str, Any] = {}
    for k in paced(scene.times, speed):
        scene.apply_frame(vis, k, sent)
    return vis
