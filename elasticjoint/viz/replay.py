"""The static HTML replay: a recording stand-in for meshcat's window, the page around
Meshcat's static HTML, :func:`write_replay`, ``elasticjoint replay`` and :func:`scene_commands`."""

from __future__ import annotations

import base64
import html as _html
import json
import os
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from ..errors import ElasticJointError
from .common import meshcat_module
from .data import log_robot_name, prepare_replay
from .scene import Scene

_ANIMATED_KEYS = ("visible", "position", "quaternion", "scale")


class RecordingWindow:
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
        meshcat = meshcat_module()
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

HEAD_SCRIPT = """<script>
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
/* elasticjoint replay. Open with #t=SECONDS (or ?t=SECONDS) to start paused at that time. */
(function () {{
  var ej = window.elasticjoint, expected = {count};
  ej.title = {title_js};
  var handle = viewer.handle_command_bytearray.bind(viewer);
  function param(name) {{
    var s = location.search.replace(/^\\?/, "") + "&" + location.hash.replace(/^#/, "");
    var m = new RegExp("(?:^|&)" + name + "=([^&]*)").exec(s);
    return m ? decodeURIComponent(m[1]) : null;
  }}
  function status() {{
    var el = document.getElementById("elasticjoint-status");
    el.dataset.ready = ej.ready ? "1" : "0";
    el.dataset.title = ej.title;
    el.dataset.documenttitle = document.title;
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


def script_literal(value: Any) -> str:
    """``value`` as a JavaScript literal that is safe inside an HTML ``<script>`` element.

    JSON, with ``<``, ``>`` and ``&`` written as ``\\u003c``, ``\\u003e`` and
    ``\\u0026`` (no ``</script>``, ``<!--`` or ``]]>`` can end or change the
    element) and every character outside ASCII escaped (U+2028 and U+2029 end
    a line in older JavaScript). The script reads back the same string.
    """
    text = json.dumps(value, ensure_ascii=True, allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _finish_html(page: str, scene: Scene, count: int) -> str:
    """Meshcat's static page plus the title, the error log, the camera target and the #t= seek.

    The title holds strings of the robot's URDF and of the log (the robot's and the run's
    names): it is HTML-escaped in ``<title>`` and a :func:`script_literal` in the script.
    """
    title = f"elasticjoint replay: {scene.data.title} ({scene.robot.name})"
    page = page.replace("<title>MeshCat</title>", f"<title>{_html.escape(title)}</title>", 1)
    if "</head>" in page:
        page = page.replace("</head>", HEAD_SCRIPT + "</head>", 1)
    else:  # pragma: no cover - another meshcat template
        page = HEAD_SCRIPT + page
    tail = _TAIL_SCRIPT.format(title_js=script_literal(title), count=count)
    i = page.rfind("</body>")
    return page[:i] + tail + page[i:] if i >= 0 else page + tail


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
        run_or_result_or_path: a :class:`~elasticjoint.experiments.ScenarioRun`,
            a :class:`~elasticjoint.simulation.SimulationResult`, or the path
            of a CSV, Parquet or NPZ log written by ``elasticjoint reproduce``
            (or :meth:`~elasticjoint.simulation.result.SimulationResult.to_parquet`).
        html_path: the file to write (its directory is created).
        robot: an :class:`~elasticjoint.model.robot.ElasticRobot` or a robot name;
            default: the one the run or the Parquet/NPZ log names, else ``"elbow3r"``.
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
    mc = meshcat_module()
    data, robot_obj = prepare_replay(run_or_result_or_path, robot, threshold)
    scene = Scene(data, robot_obj, fps=fps, force_scale=force_scale)
    window = RecordingWindow()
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
    """``elasticjoint replay LOG --html HTML``: write the replay of a CSV, Parquet or NPZ log.

    A Parquet or NPZ log's own robot name (its metadata) wins over
    ``robot``, which names the robot of a CSV log (CSV logs do not record it).
    """
    path = Path(log)
    name = (log_robot_name(path) if path.is_file() else None) or robot
    return write_replay(path, html, robot=name, fps=fps, threshold=threshold)


def scene_commands(html: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The Meshcat commands a static replay embeds (decoded msgpack), in page order."""
    import umsgpack

    text = Path(html).read_text(encoding="utf-8")
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)', text)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
