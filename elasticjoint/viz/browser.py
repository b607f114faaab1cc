"""Headless Chromium: finding it, opening a replay from disk, screenshots and page capture."""

from __future__ import annotations

import html as _html
import json
import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import ElasticJointError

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
