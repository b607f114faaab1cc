"""A replay is a file people send each other: no string of a URDF or a log may run as a script in it.

The robot's name (from the URDF's ``<robot name>``), its link names and a log's contact labels reach the
page: the name in the ``<title>`` and in the replay's own script, the names and labels in Meshcat's scene
tree. A robot named ``</script><script>window.__pwned=1</script>`` once closed the replay's script element
and ran its own. These tests write replays of such a robot and check the page's text, then open it in
headless Chromium (the project's :mod:`elasticjoint.viz.browser`): nothing sets ``window.__pwned``, the
replay loads cleanly, and the names are shown as text.
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

import elasticjoint as ej
from elasticjoint import viz

ROBOTS = Path(__file__).parents[2] / "robots"
PAYLOAD = "</script><script>window.__pwned=1</script>"
LINK = "<img src=x onerror=window.__pwned=3>"  # a link name: Meshcat's scene tree shows it
LABEL = "<img src=x onerror=window.__pwned=2>"  # a contact label: a log's column names carry it


def evil_robot(folder: Path, name: str = PAYLOAD, link2: str = "link2") -> ej.ElasticRobot:
    """The 3R elbow from a URDF whose robot name (and link ``link2``'s name) are ``name`` (``link2``)."""
    urdf = (ROBOTS / "elbow3r.urdf").read_text()
    urdf = urdf.replace('<robot name="elbow3r">', f'<robot name="{html.escape(name)}">')
    urdf = urdf.replace('"link2"', f'"{html.escape(link2)}"')
    (folder / "evil.urdf").write_text(urdf)
    shutil.copy(ROBOTS / "elbow3r.toml", folder / "evil.toml")
    robot = ej.ElasticRobot.from_urdf(folder / "evil.urdf", sidecar=folder / "evil.toml")
    assert robot.name == name  # the URDF's own name, not a file name
    return robot


def run_columns(robot: ej.ElasticRobot, label: str | None = None) -> dict[str, np.ndarray]:
    """A 0.2 s run at rest, with sigma; with ``label``, a contact of that label pushing from 0.1 s."""
    res = ej.simulate(robot, 0.2, robot.equilibrium_state([0.3, -0.5, 0.9]), monitors=[ej.EnergyResidual(robot)])
    cols = dict(res.column_arrays())
    if label is not None:
        t = cols["t"]
        for axis, p, f in zip("xyz", (0.5, 0.0, 1.0), (0.0, 10.0, 0.0), strict=True):
            cols[f"contact_{label}_p{axis}"] = np.full(t.size, p)
            cols[f"contact_{label}_f{axis}"] = np.where(t > 0.1, f, 0.0)
    return cols


def scripts(text: str) -> list[str]:
    """The bodies of the page's script elements, as an HTML parser splits them."""
    return re.findall(r"<script[^>]*>(.*?)</script>", text, flags=re.S)


# ------------------------------------------------------------------ the page's text
def test_script_literal_escapes_what_ends_a_script_and_reads_back():
    from elasticjoint.viz.replay import script_literal

    for value in (PAYLOAD, "a<!--b-->c", "]]>", "&amp;", "x\u2028y\u2029z", "h\u00e9llo \u2603", 'q"uote\\'):
        lit = script_literal(value)
        assert json.loads(lit) == value  # the script reads back the same string
        assert not set(lit) & set("<>&\u2028\u2029")
        assert lit.isascii()
    with pytest.raises(ValueError):
        script_literal(float("nan"))  # not JSON: refused, never written as NaN


def test_a_robot_named_like_a_script_writes_no_closing_tag(tmp_path):
    robot = evil_robot(tmp_path)
    page = viz.write_replay(run_columns(robot), tmp_path / "replay.html", robot=robot, threshold=1.0)
    text = page.read_text()
    assert PAYLOAD not in text and "window.__pwned=1</script>" not in text
    # every script element is one of the page's own: meshcat's two, the error log, the replay's, and
    # meshcat's empty embedded-json; none starts with the payload's text
    bodies = scripts(text)
    assert len(bodies) == text.count("<script") == text.count("</script>") == 5
    assert not any(b.lstrip().startswith("window.__pwned") for b in bodies)
    title = f"elasticjoint replay: the columns ({PAYLOAD})"
    assert f"<title>{html.escape(title)}</title>" in text
    (literal,) = re.findall(r"ej\.title = (.*);", text)
    assert json.loads(literal) == title


# ------------------------------------------------------------------ in a browser
CHROMIUM = viz.find_chromium()


@pytest.fixture(scope="module")
def chromium() -> str:
    if CHROMIUM is None:
        reason = "headless Chromium not found (Debian: apt-get install chromium; or set ELASTICJOINT_CHROMIUM)"
        if os.environ.get("ELASTICJOINT_REQUIRE_BROWSER"):
            pytest.fail(f"ELASTICJOINT_REQUIRE_BROWSER is set but {reason}", pytrace=False)
        pytest.skip(reason)
    return CHROMIUM


def probed(page: Path) -> Path:
    """A copy of ``page`` whose last script writes ``window.__pwned`` into the DOM (``--dump-dom`` prints it)."""
    text = page.read_text()
    probe = ('<div id="probe"></div><script>document.getElementById("probe").dataset.pwned = '
             "String(window.__pwned);</script>")
    i = text.rfind("</body>")
    out = page.with_name(page.stem + "-probe.html")
    out.write_text(text[:i] + probe + text[i:])
    return out


def test_in_chromium_no_script_runs_and_the_names_show_as_text(tmp_path, chromium):
    robot = evil_robot(tmp_path, link2=LINK)
    page = viz.write_replay(run_columns(robot, LABEL), tmp_path / "replay.html", robot=robot, threshold=1.0)
    cap = viz.capture_page(probed(page), size=(640, 400), chromium=chromium, budget_ms=4000)
    (probe,) = re.findall(r'<div id="probe" data-pwned="([^"]*)"', cap.dom)
    assert probe == "undefined"  # neither the name's script nor a name's onerror ran
    assert "<img" not in cap.dom
    assert cap.errors == [] and cap.ready, (cap.errors, cap.status)  # the replay itself still runs
    title = f"elasticjoint replay: the columns ({PAYLOAD})"
    assert cap.status["title"] == title and cap.status["documenttitle"] == title  # the browser reads the text
    (shown,) = re.findall(r"<title>(.*?)</title>", cap.dom, flags=re.S)
    assert html.unescape(shown) == title
    # the link and the contact label are in Meshcat's scene tree, as text
    assert html.escape(LINK, quote=False) + "_0" in cap.dom
    assert html.escape(LABEL, quote=False) in cap.dom


# ------------------------------------------------------------------ the campaign's Markdown report
def test_campaign_report_cells_are_text_not_html_nor_columns():
    import pandas as pd

    from elasticjoint.campaigns.outputs import markdown_text, table

    rows = pd.DataFrame({"link": [LINK, "fore|arm"], "detected": [0.5, 1.0]})
    text = table(rows, [("link", "link", ""), ("detected", "detected", "%")])
    assert "<img" not in text and "&lt;img src=x onerror=window.__pwned=3&gt;" in text
    body = text.splitlines()[2:]
    assert [len(re.split(r"(?<!\\)\|", line)) for line in body] == [4, 4]  # two cells per row, "|" escaped
    assert markdown_text("a & b <c>") == "a &amp; b &lt;c&gt;"
