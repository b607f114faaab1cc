"""``elasticjoint reproduce``: the report's cases run, their logs, figures and summary written.

:func:`reproduce` splits the cases into groups (one process per core), runs
each group as one batch through :func:`~elasticjoint.experiments.run.run_scenarios`,
writes one CSV and one Parquet log per case, the report's figures and
``summary.json``, and optionally docs/REPRODUCTION.md
(:func:`~elasticjoint.reproduction.document.write_reproduction`). The
body-contact case runs the compliant human-body experiments
(:mod:`elasticjoint.bodies.scenarios`) through the same runner.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from .. import __version__
from .._json import json_default
from ..bodies.outcome import body_contact_row
from ..bodies.outputs import body_contact_table, write_body_figures, write_body_replay
from ..bodies.scenarios import run_body_scenarios
from ..errors import ParameterError
from ..experiments.presets import expand_cases
from ..experiments.run import run_scenarios
from ..experiments.scenario import PHASES
from ..plotting.report_figures import FIGURE_FILES, FIGURES

__all__ = ["reproduce", "BODY_CONTACT_CASE"]


def reproduce(
    cases: Sequence[str] | None,
    out: Path,
    *,
    figures: bool = True,
    npz: bool = False,
    doc: Path | None = None,
    progress: bool = True,
    view: bool = False,
    speed: float = 1.0,
    jobs: int | None = None,
) -> dict[str, Any]:
    """Run cases, write logs, figures and summary.json into ``out``; return the summary.

    The cases are split into ``jobs`` groups (default: one per core, at most
    two here), each run in a process of its own: a group's cases are
    simulated together as one batch (:func:`~elasticjoint.experiments.run_scenarios`),
    then its logs and the figures whose cases it holds are written. Cases a
    figure needs together (the friction sweep) stay in one group. ``jobs=1``
    (and ``view``) runs everything in this process.
    """
    requested = list(cases or ["all"])
    body = BODY_CONTACT_CASE in requested
    requested = [c for c in requested if c != BODY_CONTACT_CASE]
    names = expand_cases(requested) if requested or not body else []
    if jobs is not None and (not isinstance(jobs, int) or isinstance(jobs, bool) or jobs < 1):
        raise ParameterError("jobs", jobs, "must be a whole number of processes >= 1")
    check_writable_dir(out, "--out", create=False)
    if doc is not None:
        if doc.is_dir():
            raise ParameterError("--doc", str(doc), "is a directory; give the path of the Markdown file to write")
        check_writable_dir(doc.parent, "--doc", create=False)
    check_writable_dir(out, "--out")  # every check passed: nothing is made before this
    if doc is not None:
        check_writable_dir(doc.parent, "--doc")
    started = time.perf_counter()
    groups = _case_groups(names, jobs or (1 if view else min(2, os.cpu_count() or 1)))
    if not names:
        summaries, written = {}, []
    elif len(groups) == 1:
        summaries, written = _run_group(names, out, figures, npz, progress, view, speed)
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        summaries, written = {}, []
        bar = None
        if progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(names), desc="cases", unit="case")
        with ProcessPoolExecutor(len(groups), mp_context=multiprocessing.get_context("spawn")) as pool:
            futures = [pool.submit(_run_group, g, out, figures, npz, False, False, 1.0) for g in groups]
            for f in as_completed(futures):
                done, paths = f.result()
                summaries.update(done)
                written.extend(paths)
                if bar is not None:
                    bar.update(len(done))
        if bar is not None:
            bar.close()
    order = {stem: i for i, stem in enumerate(FIGURE_FILES)}
    written.sort(key=lambda name: order.get(Path(name).stem, len(order)))
    summary = {
        "generated_by": f"elasticjoint {__version__}: elasticjoint reproduce",
        "cases_run": names,
        "wall_time_total": time.perf_counter() - started,
        "phases": [
            {"letter": p.letter, "start": p.start, "end": p.end, "contact": p.contact, "named_by": p.named_by}
            for p in PHASES
        ],
        "phase_labels_note": "A-G are the report's phase letters (section 5.1); the report leaves 23-26 s and "
        "29-30 s unnamed: this project calls them FG and H.",
        "figures": written,
        "cases": {name: summaries[name] for name in names},
    }
    if body:
        rows, files = _body_contact(out, figures, progress)
        summary["cases_run"] = [*names, BODY_CONTACT_CASE]
        summary["body_contact"] = rows
        summary["figures"] = [*written, *files]
        summary["wall_time_total"] = time.perf_counter() - started
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default))
    if doc is not None:
        from .document import write_reproduction

        write_reproduction(summary, doc)
    return summary


#: The case name of the compliant-body experiments (not part of ``all``).
BODY_CONTACT_CASE = "body-contact"


def _body_contact(out: Path, figures: bool, progress: bool) -> tuple[list[dict[str, Any]], list[str]]:
    """Run the body-contact scenarios with each reaction; write logs, replays, figures and the table.

    Everything goes to ``out/body-contact/``: one CSV log and one HTML replay per
    scenario and reaction, the two figures and ``body_contact.md`` (the table).
    Returns the ``"body_contact"`` rows and the figure files (relative to ``out``).
    """
    folder = out / BODY_CONTACT_CASE
    folder.mkdir(parents=True, exist_ok=True)
    runs = run_body_scenarios(progress=progress)
    rows = [body_contact_row(r) for r in runs]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(runs), desc="body-contact logs and replays", unit="run")
    for r in runs:
        stem = f"{r.scenario.name}-{r.scenario.reaction}"
        r.result.to_csv(folder / f"{stem}.csv")
        write_body_replay(r, folder / f"{stem}.html")
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    (folder / "body_contact.md").write_text(body_contact_table(rows))
    files = [str(p.relative_to(out)) for p in write_body_figures(runs, folder)] if figures else []
    return rows, files


def check_writable_dir(path: Path, option: str, *, create: bool = True) -> None:
    """Refuse before any work a ``path`` that cannot be a writable directory (ParameterError naming the
    option); then create it, unless ``create`` is False (the check alone, nothing made)."""
    if path.exists() and not path.is_dir():
        raise ParameterError(option, str(path), "exists and is not a directory")
    existing = path
    while not existing.exists():  # the nearest ancestor that exists must take the new folders
        existing = existing.parent
    if not existing.is_dir():
        raise ParameterError(option, str(path), f"cannot be created: {existing} is not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ParameterError(option, str(path), "is not writable" if existing == path else f"cannot be created in {existing}")
    if not create:
        return
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ParameterError(option, str(path), f"cannot be created: {exc.strerror or exc}") from exc


def _case_groups(names: list[str], jobs: int) -> list[list[str]]:
    """The cases in at most ``jobs`` groups of similar size; the cases a figure needs together stay together."""
    parts: list[list[str]] = [[n] for n in names]
    for _, needed, _ in FIGURES.values():
        linked = [p for p in parts if any(n in needed for n in p)]
        if len(linked) > 1:
            merged = [n for p in linked for n in p]
            parts = [p for p in parts if p not in linked] + [merged]
    groups: list[list[str]] = [[] for _ in range(min(jobs, len(parts)))]
    for part in sorted(parts, key=len, reverse=True):  # largest first, into the smallest group
        min(groups, key=len).extend(part)
    return [sorted(g, key=names.index) for g in groups if g]


def _run_group(
    names: list[str], out: Path, figures: bool, npz: bool, progress: bool, view: bool, speed: float
) -> tuple[dict[str, Any], list[str]]:
    """Run cases as one batch, write their logs and the figures they make; return (summaries, figure files)."""
    # every case in one list: the engine simulates those that can share a batch together
    runs = dict(zip(names, run_scenarios(names, progress=progress), strict=True))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(names, desc="logs", unit="case")
    for name in names if bar is None else bar:
        if bar is not None:
            bar.set_postfix_str(name)
        run = runs[name]
        run.result.to_csv(out / f"{name}.csv")
        run.result.to_parquet(out / f"{name}.parquet")
        if npz:
            run.result.to_npz(out / f"{name}.npz")
        if view:
            from ..viz.live import play

            play(run, speed=speed)
    written: list[str] = []
    if figures:
        from ..plotting.momentum import write_momentum_figure
        from ..plotting.report_figures import write_figures

        written = [p.name for p in write_figures(runs, out)]
        if "ideal" in runs and runs["ideal"].momentum is not None:
            written.append(Path(write_momentum_figure(runs["ideal"], out)).name)
    return {name: run.summary() for name, run in runs.items()}, written
