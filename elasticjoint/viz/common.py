"""What the views share: the colours, the camera's field of view, the Meshcat scene paths,
and the lazy import of meshcat (with a message saying what to install)."""

from __future__ import annotations

from typing import Any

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
ROOT = "/meshcat/elasticjoint"
ROBOT = "elasticjoint/robot"  # pinocchio's root node name, relative to /meshcat
FORCES = ROOT + "/forces"
TIP = ROOT + "/tip"
CAMERA = "/Cameras/default/rotated/<object>"
HUD = CAMERA + "/elasticjoint_detector"


def meshcat_module() -> Any:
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


def pinocchio_meshcat_visualizer() -> Any:
    meshcat_module()
    try:
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(_MESHCAT_HINT) from exc
    return MeshcatVisualizer
