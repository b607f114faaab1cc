"""Monte-Carlo campaigns: how good is a detector, statistically?

The data flows config -> random runs and their twins -> chunks on a Dask
cluster -> calibrated thresholds -> evaluation -> figures and report:

* :mod:`~elasticjoint.campaigns.generator`: :class:`CampaignConfig`, seeded
  random motions and contacts (:mod:`~elasticjoint.campaigns.surfaces`: points
  on the URDF's collision geometry), collision-free twins.
* :mod:`~elasticjoint.campaigns.detectors`: the detectors compared.
* :mod:`~elasticjoint.campaigns.calibration`: thresholds for a target rate of
  false alarms per hour by extreme-value statistics.
* :mod:`~elasticjoint.campaigns.evaluation`: detection, delay, false alarms,
  isolation, identification, ROC.
* :mod:`~elasticjoint.campaigns.runner`: :func:`run_campaign`, chunks through
  the batch engine on ``dask.distributed`` (imported only when a cluster is used);
  :mod:`~elasticjoint.campaigns.integrity`: the directory's lock, the record of
  what a campaign depends on, the chunks' checksums.
* :mod:`~elasticjoint.campaigns.report`: figures and Markdown;
  :mod:`~elasticjoint.campaigns.docs`: ``docs/CAMPAIGNS.md``.
"""

from __future__ import annotations

from .calibration import Calibration, DetectorCalibration, calibrate, cluster_size, load_calibration
from .detectors import LEAVES, Detector, component_matrix, component_names, parse_detector
from .evaluation import COLUMNS, roc, summarize
from .generator import (
    CONTACT_PROFILES,
    CampaignConfig,
    ContactDraw,
    RunDraw,
    base_scenario,
    draw_run,
    run_scenario_of,
)
from .runner import CampaignResult, chunks, open_client, read_runs, run_campaign, simulate_chunk
from .surfaces import LinkSurfaces, SurfacePoint

__all__ = [
    "CampaignConfig",
    "ContactDraw",
    "RunDraw",
    "CONTACT_PROFILES",
    "base_scenario",
    "draw_run",
    "run_scenario_of",
    "LinkSurfaces",
    "SurfacePoint",
    "LEAVES",
    "Detector",
    "parse_detector",
    "component_names",
    "component_matrix",
    "Calibration",
    "DetectorCalibration",
    "calibrate",
    "cluster_size",
    "load_calibration",
    "COLUMNS",
    "summarize",
    "roc",
    "CampaignResult",
    "run_campaign",
    "simulate_chunk",
    "chunks",
    "open_client",
    "read_runs",
]
