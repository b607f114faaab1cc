"""The command line: ``elasticjoint reproduce | document | replay | list | monitor | calibrate | campaign | campaign-docs``.

``elasticjoint reproduce`` runs the report's cases and writes, into ``--out``:
one PNG per figure of the report, one CSV log per run (one row per monitor
sample), and ``summary.json``; ``elasticjoint document`` turns a summary into
``docs/REPRODUCTION.md``. ``elasticjoint monitor`` runs the monitors over a
robot's log (:mod:`elasticjoint.logs.monitor`), ``elasticjoint calibrate``
writes a calibrated sidecar (:mod:`elasticjoint.logs.calibration`).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import ElasticJointError, ParameterError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="elasticjoint",
        description="Elastic-joint robot simulation and collision detection from proprioceptive signals.",
    )
    parser.add_argument("--version", action="version", version=f"elasticjoint {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    rep = sub.add_parser("reproduce", help="run the report's experiments, write figures, logs and summary.json")
    rep.add_argument(
        "--case",
        action="append",
        metavar="NAME",
        help="case to run (repeatable): ideal, encoder-noise, torque-noise, no-friction-model, "
        "friction-sweep (or one of friction-sweep-0.8/2/5/10), all (default: the report's 8 cases), "
        "body-contact (compliant human-body contacts with each reaction; not part of all)",
    )
    rep.add_argument("--out", type=Path, default=Path("out"), help="output directory (default: out)")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.add_argument("--npz", action="store_true", help="also write each log as NPZ")
    rep.add_argument("--doc", type=Path, metavar="PATH", help="also write the reproduction document there")
    rep.add_argument("--view", action="store_true", help="animate each run in a live Meshcat viewer")
    rep.add_argument("--speed", type=_positive_float, default=1.0, help="live view playback speed (default 1.0)")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument(
        "--jobs", type=int, default=None, metavar="N",
        help="processes to run the cases in (default: one per core, at most 2; 1: this process only)",
    )

    doc = sub.add_parser("document", help="write docs/REPRODUCTION.md from a summary.json")
    doc.add_argument("summary", type=Path, help="summary.json written by 'elasticjoint reproduce'")
    doc.add_argument("--output", "-o", type=Path, default=Path("docs/REPRODUCTION.md"))

    rpl = sub.add_parser("replay", help="write a self-contained HTML replay of a run log")
    rpl.add_argument("log", type=Path, help="a CSV, Parquet or NPZ log written by 'elasticjoint reproduce'")
    rpl.add_argument("--html", type=Path, required=True, help="the HTML file to write")
    rpl.add_argument("--robot", default="elbow3r", help="robot name (default: elbow3r)")
    rpl.add_argument("--fps", type=_positive_float, default=30.0, help="animation frame rate (default 30)")
    rpl.add_argument("--threshold", type=float, default=None, help="detector threshold (default: from the log)")

    sub.add_parser("list", help="list the cases and the robots available")

    cmp_ = sub.add_parser(
        "campaign",
        help="Monte-Carlo campaign: random contacts, thresholds for a false-alarm rate, ROC and delays",
        description="Random runs with contacts and their collision-free twins, in chunks on a Dask cluster; "
        "writes DIR/runs.parquet, DIR/calibration.json, DIR/roc.png, DIR/delays.png and DIR/summary.md. "
        "Started again with the same settings, a campaign resumes where it stopped; one process at a time "
        "writes DIR, and a resume whose settings, package version or robot files (URDF, sidecar, meshes) changed "
        "is refused, naming what changed. A cluster: start "
        "'dask scheduler' on one machine and 'dask worker tcp://HOST:8786' on each, then pass "
        "--scheduler tcp://HOST:8786.",
    )
    cmp_.add_argument("--robot", default="elbow3r", help="robot name (default: elbow3r)")
    cmp_.add_argument("--case", default="torque-noise",
                      help="the report's case whose sensors, friction, controller and monitors the runs take "
                      "(default: torque-noise)")
    cmp_.add_argument("--runs", type=int, required=True, metavar="N",
                      help="motions; with --contacts random each gives a run with contacts and its twin")
    cmp_.add_argument("--duration", type=float, default=10.0, metavar="S", help="seconds per run (default 10)")
    cmp_.add_argument("--seed", type=int, default=0, metavar="K", help="the campaign's seed (default 0)")
    cmp_.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    cmp_.add_argument("--contacts", choices=("random", "none"), default="random",
                      help="random contacts with twins, or collision-free runs only (default: random)")
    cmp_.add_argument("--target-false-alarms-per-hour", type=float, default=1.0, metavar="X",
                      help="the rate the thresholds are calibrated for (default 1)")
    cmp_.add_argument("--calibration", type=Path, metavar="FILE",
                      help="evaluate the thresholds of an earlier campaign's calibration.json instead of calibrating")
    cmp_.add_argument("--scheduler", default="local", metavar="local|sync|tcp://HOST:PORT",
                      help="local: a LocalCluster on this machine (default); sync: this process; "
                      "tcp://HOST:PORT: a running Dask scheduler")
    cmp_.add_argument("--workers", type=int, default=None, metavar="W",
                      help="processes of the local cluster (default: one per core)")
    cmp_.add_argument("--detector", action="append", metavar="NAME",
                      help="detector (repeatable): sigma, r, r_total, r_scaled (r against thresholds that follow the measured torque), any(sigma,r), ... (default: those five)")
    cmp_.add_argument("--chunk", type=int, default=50, metavar="C", help="runs per chunk (default 50)")
    cmp_.add_argument("--contacts-per-run", type=int, default=1, metavar="K", help="contacts per run (default 1)")
    cmp_.add_argument("--magnitude", type=float, nargs=2, default=(5.0, 40.0), metavar=("LOW", "HIGH"),
                      help="range of the contact force [N] (default 5 40)")
    cmp_.add_argument("--quiet", action="store_true", help="no progress bar")

    cdoc = sub.add_parser("campaign-docs", help="run the documented campaigns and write docs/CAMPAIGNS.md")
    cdoc.add_argument("--output", "-o", type=Path, default=Path("docs/CAMPAIGNS.md"))
    cdoc.add_argument("--work", type=Path, default=Path("out/campaigns"), help="campaign directories (default out/campaigns)")
    cdoc.add_argument("--quick", action="store_true", help="small campaigns (a check of the pipeline, not the numbers)")
    cdoc.add_argument("--workers", type=int, default=None, metavar="W", help="local Dask workers (default: one per core)")
    for name, helptext in (
        ("monitor", "run the collision monitors over a robot's log (CSV or Parquet)"),
        ("calibrate", "identify link friction, payload and inertial parameters from a collision-free log"),
    ):
        cmd = sub.add_parser(name, help=helptext)
        cmd.add_argument("log", type=Path, help="the log: .csv[.gz] or .parquet, columns by libfranka names")
        cmd.add_argument("--robot", required=True, help="a catalogue name, a sidecar .toml or a .urdf")
        cmd.add_argument("--sidecar", type=Path, help="a sidecar TOML for a --robot URDF")
        cmd.add_argument("--columns", help="signal=column prefix, comma-separated (e.g. tau_J=tau_measured_raw)")
        cmd.add_argument("--torque-sign", type=float, default=1.0, help="multiplies the log's torques (1 or -1)")
        cmd.add_argument("--calibrate", metavar="T0:T1", help="the collision-free window to calibrate on [s]")
        cmd.add_argument("--no-friction", action="store_true", help="do not identify link friction")
        cmd.add_argument("--no-payload", action="store_true", help="do not identify a payload")
        cmd.add_argument("--no-inertial", action="store_true", help="do not identify inertial parameters")
        cmd.add_argument("--motor-side-positions", action="store_true",
                         help="the log's q, dq are motor-side (e.g. the KUKA iiwa): identify the joint stiffness "
                              "and monitor the link at q - tau_J / K")
        cmd.add_argument("--quiet", action="store_true", help="no progress bars")
        if name == "monitor":
            cmd.add_argument("--target-false-alarms-per-hour", type=float, default=1.0, metavar="X",
                             help="false-alarm rate the thresholds are set for (default 1)")
            cmd.add_argument("--gain", type=float, default=50.0, help="momentum observer gain K_I [1/s] (default 50)")
            cmd.add_argument("--block", type=float, default=0.25, help="extreme-value block length [s] (default 0.25)")
            cmd.add_argument("--inject", metavar="T", type=float, action="append", default=[],
                             help="inject a contact at T [s] (repeatable), for validation")
            cmd.add_argument("--inject-duration", type=float, default=0.2, help="injected contact duration [s]")
            cmd.add_argument("--inject-frame", help="link carrying the injected contact (default: the tip frame)")
            cmd.add_argument("--inject-torque", type=float, default=10.0,
                             help="largest joint torque of an injected contact [Nm] (default 10)")
            cmd.add_argument("--no-figure", action="store_true", help="skip residuals.png")
            cmd.add_argument("--out", type=Path, default=Path("monitor-out"), help="output directory")
        else:
            cmd.add_argument("--out", type=Path, required=True, help="the calibrated sidecar TOML to write")
    return parser


def campaign_command(args: argparse.Namespace) -> None:
    """``elasticjoint campaign``: build the config, run it, print the summary."""
    from .campaigns.evaluation import summarize
    from .campaigns.generator import CampaignConfig
    from .campaigns.runner import run_campaign

    kwargs = {}
    if args.detector:
        kwargs["detectors"] = tuple(args.detector)
    config = CampaignConfig(
        robot=args.robot, case=args.case, runs=args.runs, duration=args.duration, seed=args.seed,
        contacts=args.contacts, target_false_alarms_per_hour=args.target_false_alarms_per_hour,
        chunk=args.chunk, contacts_per_run=args.contacts_per_run, magnitude=tuple(args.magnitude), **kwargs,
    )
    result = run_campaign(
        config, args.out, calibration=args.calibration, scheduler=args.scheduler, workers=args.workers,
        progress=not args.quiet,
    )
    table = summarize(result.rows)
    thresholds = result.calibration.to_dict()["detectors"]
    for _, row in table.iterrows():
        detected = row.get("detection_probability", float("nan"))
        delay = row.get("delay_median", float("nan"))
        hits = (f"detected {100 * detected:5.1f} %  " if detected == detected else "") + (
            f"delay median {1e3 * delay:6.1f} ms  " if delay == delay else "")
        print(
            f"{row['detector']:<16} threshold {thresholds[row['detector']]['threshold']}  {hits}"
            f"false alarms {row['false_alarms']} in {row['quiet_hours']:.3g} h"
        )
    print(f"simulated {result.simulated_seconds:g} s at {result.throughput:.1f} s per wall second "
          f"({result.workers} workers); wrote {args.out}")


def _window(text: str | None) -> tuple[float, float] | None:

    if text is None:
        return None
    try:
        a, b = (float(x) for x in text.split(":"))
    except ValueError as exc:
        raise ParameterError("--calibrate", text, "must be T0:T1 in seconds, e.g. 0:17") from exc
    if not b > a:
        raise ParameterError("--calibrate", text, "T1 must be after T0")
    return a, b


def _log_command(args: argparse.Namespace) -> None:
    """``elasticjoint monitor`` and ``elasticjoint calibrate``."""
    from .logs.calibration import ModelCalibrationSettings
    from .logs.monitor import InjectedContact, calibrate_log, monitor_log
    from .logs.reader import LogReader
    from .model.loading import load_robot
    from .model.robot import ElasticRobot

    robot_arg = Path(args.robot)
    if args.sidecar is not None:
        robot = ElasticRobot.from_urdf(robot_arg, sidecar=args.sidecar)
    elif robot_arg.suffix.lower() == ".urdf" and not robot_arg.with_suffix(".toml").is_file():
        # a link-side log identifies no motor parameter: placeholders the link residual never reads
        robot = load_robot(robot_arg, motor_inertia=1.0, joint_stiffness=1.0)
    else:
        robot = load_robot(args.robot)
    reader = LogReader(args.log, robot.n, columns=args.columns, torque_sign=args.torque_sign)
    window = _window(args.calibrate)
    settings = ModelCalibrationSettings(friction=not args.no_friction, payload=not args.no_payload,
                                   inertial=not args.no_inertial, stiffness=args.motor_side_positions)
    if args.command == "calibrate":
        cal = calibrate_log(reader, robot, window, settings)
        path = cal.write_sidecar(args.out, robot)
        for j, a, b in zip(robot.joint_names, cal.rms_before, cal.rms_after, strict=True):
            print(f"{j:<16} rms tau_J - model: {a:7.3f} -> {b:7.3f} Nm")
        print(f"wrote {path}")
        return
    frame = args.inject_frame or robot.tip_frame
    contacts = [InjectedContact(t, args.inject_duration, frame, torque=args.inject_torque) for t in args.inject]
    summary = monitor_log(
        reader, robot, args.out, calibrate_window=window, settings=settings, gain=args.gain,
        rate_per_hour=args.target_false_alarms_per_hour, block=args.block, inject=contacts,
        figure=not args.no_figure, progress=not args.quiet,
    )
    for k, v in summary["monitors"].items():
        print(f"{k:<15} {'ran' if v['runs'] else 'not run'}: {v['reason']}")
    for j in robot.joint_names:
        before = summary.get("floor_p99_uncalibrated", {}).get(j)
        head = f"{before:8.3f} -> " if before is not None else ""
        print(f"{j:<16} floor p99 {head}{summary['floor_p99'][j]:8.3f} Nm   threshold "
              f"{summary['thresholds'][j]['threshold']:8.3f} Nm")
    print(f"detections: {len(summary['detections'])}, false alarms: {len(summary['false_alarms'])}")
    for c in summary.get("injected", []):
        delay = "not detected" if not c["detected"] else f"detected after {1e3 * c['delay']:.1f} ms on joints {c['joints']}"
        print(f"injected at {c['onset']:g} s: {delay}")
    print(f"wrote {args.out / 'summary.json'}")


def _positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _cmd_list() -> None:
    from .experiments.presets import CASE_GROUPS, SCENARIOS
    from .model.catalog import available_robots

    print("cases:")
    for name, s in SCENARIOS.items():
        figs = ", ".join(str(f) for f in s.figures)
        print(f"  {name:<22} section {s.section:<6} figures {figs:<8} {s.title}")
    for name, members in CASE_GROUPS.items():
        print(f"  {name:<22} = {', '.join(members)}")
    from .reproduction.run import BODY_CONTACT_CASE

    print(f"  {BODY_CONTACT_CASE:<22} compliant human-body contacts and reactions (not part of all)")
    print("robots:", ", ".join(available_robots()))


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``elasticjoint`` console script."""
    args = build_parser().parse_args(argv)
    try:
        if args.command == "reproduce":
            from .reproduction.run import reproduce

            summary = reproduce(
                args.case,
                args.out,
                figures=not args.no_figures,
                npz=args.npz,
                doc=args.doc,
                progress=not args.quiet,
                view=args.view,
                speed=args.speed,
                jobs=args.jobs,
            )
            for row in summary.get("body_contact", []):
                print(
                    f"{row['scenario']:<20} {row['reaction']:<7} peak {row['peak_force']:8.1f} N "
                    f"(limit {row['permissible_force']:.0f} N) {row['classified_as']}"
                )
            for name, case in summary["cases"].items():
                momentum = case.get("momentum", {}).get("contacts_detected_count", "-")
                print(
                    f"{name:<22} contacts detected: energy {case['contacts_detected_count']:<4} "
                    f"momentum {momentum:<4} false positives (energy) {case['false_positive_time']:.3f} s"
                )
            print(f"wrote {args.out / 'summary.json'}")
        elif args.command == "document":
            from .reproduction.document import write_reproduction

            summary = json.loads(args.summary.read_text())
            write_reproduction(summary, args.output)
            print(f"wrote {args.output}")
        elif args.command == "replay":
            from .viz.replay import replay_command

            path = replay_command(args.log, args.html, robot=args.robot, fps=args.fps, threshold=args.threshold)
            print(f"wrote {path}")
        elif args.command == "list":
            _cmd_list()
        elif args.command in ("monitor", "calibrate"):
            _log_command(args)
        elif args.command == "campaign":
            campaign_command(args)
        elif args.command == "campaign-docs":
            from .reproduction.campaigns import write_campaign_docs

            path = write_campaign_docs(args.output, args.work, quick=args.quick, workers=args.workers)
            print(f"wrote {path}")
    except ElasticJointError as exc:
        print(f"elasticjoint: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file or directory the command cannot read or write
        where = f" {exc.filename!r}:" if getattr(exc, "filename", None) else ""
        print(f"elasticjoint: error:{where} {exc.strerror or exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
