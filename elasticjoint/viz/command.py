"""``python -m elasticjoint.viz``: the command line (screenshot, replay)."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from ..errors import ElasticJointError
from . import __doc__ as _PACKAGE_DOC
from .browser import screenshot
from .replay import replay_command


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m elasticjoint.viz", description=(_PACKAGE_DOC or "").splitlines()[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    shot = sub.add_parser("screenshot", help="take a PNG of an HTML replay with headless Chromium")
    shot.add_argument("html", type=Path)
    shot.add_argument("png", type=Path)
    shot.add_argument("--time", type=float, default=None, help="simulated time to show [s] (default: 0)")
    shot.add_argument("--size", default="1280x800", help="window size WxH (default 1280x800)")
    rep = sub.add_parser(
        "replay", help="write an HTML replay of a CSV/Parquet/NPZ log (as 'elasticjoint replay')"
    )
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
