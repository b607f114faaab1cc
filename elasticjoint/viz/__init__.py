"""3-D views of a run on Meshcat: a live viewer and a self-contained HTML replay.

Two ways to look at a run (a :class:`~elasticjoint.experiments.ScenarioRun`, a
:class:`~elasticjoint.simulation.SimulationResult`, or a CSV/Parquet/NPZ log written by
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

from .browser import capture_page, find_chromium, screenshot
from .common import DESIRED_COLOR, DETECTED_COLOR, FORCE_COLOR, IDLE_COLOR, TRACE_COLOR
from .data import ReplayData, load_replay_data
from .live import play
from .replay import replay_command, scene_commands, write_replay

__all__ = [
    "write_replay",
    "replay_command",
    "play",
    "ReplayData",
    "load_replay_data",
    "scene_commands",
    "screenshot",
    "capture_page",
    "find_chromium",
    "FORCE_COLOR",
    "DESIRED_COLOR",
    "TRACE_COLOR",
    "DETECTED_COLOR",
    "IDLE_COLOR",
]
