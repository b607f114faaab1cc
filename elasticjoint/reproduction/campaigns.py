"""``docs/CAMPAIGNS.md`` from real campaigns: the report's 3R with torque-sensor noise, and the Panda.

For each robot: a campaign with random contacts (its twins calibrate the
thresholds at 1 false alarm per hour), then a held-out check, collision-free
runs of another seed evaluated at those thresholds. Every number in the
document comes from these runs.

    python -m elasticjoint.reproduction.campaigns            # or: elasticjoint campaign-docs
    python -m elasticjoint.reproduction.campaigns --quick    # small campaigns: checks the pipeline only
"""

from __future__ import annotations

import argparse
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..campaigns.generator import CampaignConfig, base_scenario
from ..campaigns.outputs import campaign_markdown, table
from ..campaigns.runner import CampaignResult, run_campaign

__all__ = ["write_campaign_docs"]


@dataclass(frozen=True)
class DocCampaign:
    """One robot's campaigns in the document: ``runs`` motions, ``held_out`` collision-free runs."""

    key: str
    title: str
    robot: str
    runs: int
    held_out: int
    duration: float = 10.0


DOC_CAMPAIGNS = (
    DocCampaign("elbow3r", "The report's 3R elbow, torque-sensor noise (case torque-noise)", "elbow3r", 200, 180),
    DocCampaign("panda", "The Panda, torque-sensor noise (case torque-noise's sensors, its sidecar's friction)",
                "panda", 240, 180),
)


def _sizes(c: DocCampaign, quick: bool) -> tuple[int, int, float]:
    """Runs with contacts, held-out runs, duration [s]: the document's, or a quick check's."""
    return (20, 12, 5.0) if quick else (c.runs, c.held_out, c.duration)


def _run(c: DocCampaign, work: Path, quick: bool, workers: int | None) -> tuple[CampaignResult, CampaignResult]:
    runs, held, duration = _sizes(c, quick)
    main = CampaignConfig(robot=c.robot, case="torque-noise", runs=runs, duration=duration, seed=1,
                          chunk=max(1, min(50, (runs + 1) // 2)))
    check = CampaignConfig(robot=c.robot, case="torque-noise", runs=held, duration=duration, seed=2,
                           contacts="none", chunk=max(1, min(50, (held + 1) // 2)))
    d1, d2 = work / f"{c.key}-seed1", work / f"{c.key}-held-out-seed2"
    r1 = run_campaign(main, d1, workers=workers)
    r2 = run_campaign(check, d2, calibration=d1 / "calibration.json", workers=workers)
    return r1, r2


def _commands(c: DocCampaign, quick: bool, work: Path) -> list[str]:
    """The two ``elasticjoint campaign`` commands :func:`_run` runs for ``c``."""
    runs, held, duration = _sizes(c, quick)
    common = f"elasticjoint campaign --robot {c.robot} --case torque-noise --duration {duration:g}"
    return [
        f"{common} --runs {runs} --seed 1 --out {work}/{c.key}-seed1",
        f"{common} --runs {held} --seed 2 --contacts none \\",
        f"    --calibration {work}/{c.key}-seed1/calibration.json --out {work}/{c.key}-held-out-seed2",
    ]


def _scaled_note(result: CampaignResult) -> str:
    """``r_scaled``'s thresholds against the noise the torque sensors predict for ``|r_j| / L_j``."""
    d = result.calibration.detectors.get("r_scaled")
    s = base_scenario(result.config)
    gamma = getattr(s.sensors, "torque", 0.0)
    if d is None or not gamma:
        return ""
    gain = np.broadcast_to(np.asarray(s.monitor.momentum.gain, dtype=float), (result.calibration.n,))
    a = np.exp(-gain * s.control_period)
    std = gamma * np.sqrt((1.0 - a) / 2.0)
    ratio = np.asarray(d.thresholds) / std
    return (
        f"`r_scaled` against the noise model: torque sensors reading {gamma:g} of the torque give `r_j / L_j` a "
        f"standard deviation of {gamma:g} sqrt((1 - a) / 2) = {float(np.mean(std)):.3g} (K_I = "
        f"{', '.join(f'{g:g}' for g in sorted(set(gain.tolist())))} 1/s, T = {1e3 * s.control_period:g} ms); its "
        f"thresholds are {', '.join(f'{x:.2g}' for x in ratio)} of them, joint by joint (a joint whose torque stays "
        "below its floor has a lower one)."
    )


def write_campaign_docs(output: str | Path = "docs/CAMPAIGNS.md", work: str | Path = "out/campaigns", *,
                        quick: bool = False, workers: int | None = None) -> Path:
    """Run the documented campaigns and write the document and its figures (``docs/campaigns/``)."""
    from ..campaigns.evaluation import summarize

    output, work = Path(output), Path(work)
    figures = output.parent / "campaigns"
    figures.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    sections = []
    for c in DOC_CAMPAIGNS:
        r1, r2 = _run(c, work, quick, workers)
        for name in ("roc.png", "delays.png"):
            shutil.copy(r1.out / name, figures / f"{c.key}-{name}")
        held = summarize(r2.rows)
        body = campaign_markdown(r1, heading="###", figures=f"campaigns/{c.key}-")
        body = body.replace(f"### Campaign: {c.robot}, case torque-noise", f"## {c.title}", 1)
        sections += [
            body,
            _scaled_note(r1),
            "",
            f"### Held out: {r2.config.runs} collision-free runs of {r2.config.duration:g} s, seed {r2.config.seed}",
            "",
            f"The thresholds above, on {r2.config.runs * r2.config.duration / 3600:.3g} h of new collision-free runs "
            f"(another seed: other noise{', other motions' if r1.config.motion_kind == 'random' else ', the same path'}). "
            f"At {r1.calibration.target_false_alarms_per_hour:g} per hour, about "
            f"{r1.calibration.target_false_alarms_per_hour * r2.config.runs * r2.config.duration / 3600:.2g} "
            "false alarms are expected per detector.",
            "",
            table(held, [("detector", "detector", ""), ("false_alarms", "false alarms", ""),
                         ("quiet_hours", "quiet time [h]", ".3g"), ("false_alarms_per_hour", "false alarms / h", ".3g")]),
            "",
        ]
    flag = " --quick" if quick else ""
    head = [
        "# Campaigns: calibrated thresholds, detection rates, delays",
        "",
        f"Generated by `python -m elasticjoint.reproduction.campaigns{flag}` (or `elasticjoint campaign-docs{flag}`) in {time.perf_counter() - start:.0f} s; "
        "do not edit by hand. Each campaign is one `elasticjoint campaign` command:",
        "",
        "```bash",
        *(line for c in DOC_CAMPAIGNS for line in _commands(c, quick, work)),
        "```",
        "",
        "On a cluster: `dask scheduler` on one machine, `dask worker tcp://HOST:8786` on every machine "
        "(each with this package installed), then add `--scheduler tcp://HOST:8786`.",
        "",
        "How to read it. A run with contacts has a twin: the same motion and the same noise draws, no contact. The "
        "twins' residuals, cut into windows of 250 ms, give the window peaks of every residual component. The runs, "
        "not the windows, are the independent samples (the torque sensors' noise is a fraction of the torque, so "
        "the residuals' noise differs from motion to motion): a tail fitted to the peaks of whole runs (Gumbel, "
        "unless the runs refute it; one run's windows when every run repeats it) gives each detector's thresholds "
        "for 1 false alarm per hour, counting the windows an alarming run holds "
        "(`elasticjoint.detection.thresholds`, `elasticjoint.campaigns.threshold_calibration`). A vector residual's per-joint thresholds "
        "are balanced so that each joint alone would give the target rate, then scaled together so that the "
        "detector as a whole does. A false "
        "alarm is a 250 ms window outside the contacts (and 1 s after each: the residuals' decay and the arm's "
        "recovery) in which the detector fires; a contact is detected by an alarm during it or up to 200 ms after. "
        "`r_scaled` is the link momentum residual against thresholds that follow the measured joint torque, "
        "`|r_j| > eps_j L_j` with `L_j` the torque's RMS over the residual's memory and at least 1 % of the "
        "joint's effort limit (`elasticjoint.monitors.TorqueLevel`): the torque sensors' noise is a fraction of "
        "what they read, so r's noise is too (its standard deviation is that fraction times `L_j sqrt((1 - a) / 2)`, "
        "`a = exp(-K_I T)`, `T` the sample period; each section compares the thresholds with it). "
        "`any(sigma,r)` fires when the energy residual or the link momentum residual does, at thresholds "
        "calibrated for the combination. The ROC scales every threshold of a detector together.",
        "",
    ]
    output.write_text("\n".join(head + sections) + "\n")
    return output


def main() -> None:
    parser = argparse.ArgumentParser(description="Run the documented campaigns and write docs/CAMPAIGNS.md.")
    parser.add_argument("--output", "-o", type=Path, default=Path("docs/CAMPAIGNS.md"))
    parser.add_argument("--work", type=Path, default=Path("out/campaigns"))
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    print(f"wrote {write_campaign_docs(args.output, args.work, quick=args.quick, workers=args.workers)}")


if __name__ == "__main__":
    main()
