"""The HTML replay in a real browser: headless Chromium opens it from disk (file://).

The page is a replay of 4 s of the ideal case. Opened at ``#t=4`` (the page's own seek:
it pauses the animation and jumps to 4 s), contact B pushes on the tool tip and the
detector fires: the screenshot must show the orange robot, the blue force arrow and the
red detector lamp. Opened at ``#t=1`` there is no force and no detection: no arrow, no
red. Every page must load without a JavaScript error: the page records uncaught
exceptions, unhandled rejections and console.error calls in a status element that
``--dump-dom`` prints, and Chromium's console log (``--enable-logging=stderr``) is
searched for "Uncaught" as well. A page with a deliberate error checks that both catch it.

Chromium: ``$ELASTICJOINT_CHROMIUM`` or ``chromium`` / ``google-chrome`` on PATH (Debian:
``apt-get install chromium``). Without it the tests are skipped, unless
``ELASTICJOINT_REQUIRE_BROWSER=1`` (as in CI), where they fail.
"""

from __future__ import annotations

import os

import numpy as np
import pytest

from elasticjoint import ElasticJointError, viz
from elasticjoint.experiments import SCENARIOS, run_scenario
from elasticjoint.viz import command as viz_command
from elasticjoint.viz import common as viz_common
from elasticjoint.viz import replay as viz_replay

CHROMIUM = viz.find_chromium()

if CHROMIUM is None:
    reason = (
        "headless Chromium not found (install it: `apt-get install chromium` on Debian/Ubuntu, "
        "or set ELASTICJOINT_CHROMIUM to a Chromium/Chrome executable)"
    )
    if os.environ.get("ELASTICJOINT_REQUIRE_BROWSER"):
        pytest.fail(f"ELASTICJOINT_REQUIRE_BROWSER is set but {reason}", pytrace=False)
    pytest.skip(reason, allow_module_level=True)

SIZE = (1024, 640)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    run = run_scenario(SCENARIOS["ideal"].with_(duration=4.0))
    return viz.write_replay(run, tmp_path_factory.mktemp("browser") / "replay.html")


def pixels(png):
    """The screenshot's RGB values, Meshcat's control panel (top right, 245 px wide) and the
    legend (bottom, with a swatch of each colour) blanked."""
    from PIL import Image

    with Image.open(png) as im:
        assert im.size == SIZE
        rgb = np.asarray(im.convert("RGB")).astype(int)
    rgb[:320, -250:] = 255
    rgb[int(0.9 * SIZE[1]) :, :] = 255
    return rgb


def masks(rgb):
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return {
        # the URDF's orange (0.95, 0.45, 0.10), lit: red high, green about half, little blue
        "orange": (r > 150) & (g > 0.3 * r) & (g < 0.7 * r) & (b < 0.35 * r),
        # FORCE_COLOR 0x1E64FF (30, 100, 255), lit: the same proportions, darker
        "blue": (b > 100) & (r < 0.3 * b) & (g > 0.25 * b) & (g < 0.5 * b),
        # DETECTED_COLOR 0xE01010 (unlit)
        "red": (r > 190) & (g < 60) & (b < 60),
    }


def test_replay_at_a_force_frame(page, tmp_path):
    cap = viz.capture_page(page, tmp_path / "t4.png", time=4.0, size=SIZE, chromium=CHROMIUM)
    assert cap.errors == [], cap.errors
    assert not [line for line in cap.console if "Uncaught" in line]
    assert cap.ready, cap.status
    assert cap.status["time"] == 4.0
    assert cap.status["duration"] == pytest.approx(4.0)
    assert cap.status["commands"] == len(viz.scene_commands(page))
    rgb = pixels(cap.png)
    # not blank: many colours, and the background is not everything
    assert len(np.unique(rgb.reshape(-1, 3), axis=0)) > 200
    assert (rgb.sum(axis=2) > 3 * 235).mean() < 0.8
    assert rgb.std() > 20
    m = masks(rgb)
    total = rgb.shape[0] * rgb.shape[1]
    assert m["orange"].sum() > 0.03 * total, m["orange"].sum()  # the robot
    assert m["blue"].sum() > 150, m["blue"].sum()  # contact B's arrow
    assert m["red"].sum() > 200, m["red"].sum()  # the detector lamp (and the gauge's threshold tick)
    # the camera looks at the workspace from a distance that frames it
    cam = cap.status["camera"]
    assert cam["fov"] == viz_common.CAMERA_FOV
    assert 1.0 < np.linalg.norm(np.subtract(cam["position"], cam["target"])) < 5.0


def test_replay_before_the_contact(page, tmp_path):
    png = tmp_path / "t1.png"
    # the documented command (python -m elasticjoint.viz screenshot ...)
    w, h = SIZE
    assert viz_command.main(["screenshot", str(page), str(png), "--time", "1.0", "--size", f"{w}x{h}"]) == 0
    m = masks(pixels(png))
    assert m["orange"].sum() > 0.03 * SIZE[0] * SIZE[1]
    assert m["blue"].sum() < 20  # no force acts at 1 s: the arrow is hidden
    assert m["red"].sum() < 80  # the lamp is grey: only the gauge's threshold tick is red


def test_errors_are_caught(tmp_path):
    bad = tmp_path / "bad.html"
    bad.write_text(
        viz_replay.HEAD_SCRIPT
        + '<div id="elasticjoint-status" data-ready="0"></div>'
        + "<script>console.error('boom'); window.setTimeout(function () {"
        "  var el = document.getElementById('elasticjoint-status');"
        "  el.dataset.errors = JSON.stringify(window.elasticjoint.errors); }, 0);"
        "  undefinedFunction();</script>"
    )
    cap = viz.capture_page(bad, time=None, size=(320, 200), chromium=CHROMIUM, budget_ms=1000)
    assert not cap.ready
    assert any("undefinedFunction" in e and "Uncaught" in e for e in cap.errors), cap.errors
    assert any("boom" in e for e in cap.errors), cap.errors
    with pytest.raises(ElasticJointError, match="did not load cleanly"):
        viz.screenshot(bad, tmp_path / "bad.png", size=(320, 200), chromium=CHROMIUM)
