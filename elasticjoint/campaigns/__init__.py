"""Monte-Carlo campaigns: how good is a detector, statistically?

The data flows config -> random runs and their twins -> chunks on a Dask
cluster -> calibrated thresholds -> evaluation -> figures and report:

* :mod:`~elasticjoint.campaigns.generator`: :class:`CampaignConfig`, seeded
  random motions and contacts (:mod:`~elasticjoint.campaigns.surfaces`: points
  on the URDF's collision geometry), collision-free twins.
* :mod:`~elasticjoint.campaigns.detectors`: the detectors compared.
* :mod:`~elasticjoint.campaigns.threshold_calibration`: thresholds for a target rate of
  false alarms per hour by extreme-value statistics.
* :mod:`~elasticjoint.campaigns.evaluation`: detection, delay, false alarms,
  isolation, identification, ROC.
* :mod:`~elasticjoint.campaigns.runner`: :func:`run_campaign`, chunks through
  the batch engine on ``dask.distributed`` (imported only when a cluster is used);
  :mod:`~elasticjoint.campaigns.integrity`: the directory's lock, the record of
  what a campaign depends on, the chunks' checksums.
* :mod:`~elasticjoint.campaigns.outputs`: figures and Markdown;
  :mod:`~elasticjoint.reproduction.campaigns`: ``docs/CAMPAIGNS.md``.
"""

from __future__ import annotations

from .detectors import Detector, parse_detector
from .evaluation import roc, summarize
from .generator import CampaignConfig
from .runner import CampaignResult, read_runs, run_campaign
from .threshold_calibration import ThresholdCalibration, calibrate_thresholds, load_threshold_calibration

__all__ = [
    "CampaignConfig",
    "run_campaign",
    "CampaignResult",
    "read_runs",
    "summarize",
    "roc",
    "Detector",
    "parse_detector",
    "ThresholdCalibration",
    "calibrate_thresholds",
    "load_threshold_calibration",
]
