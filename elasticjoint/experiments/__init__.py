"""Experiments as data: scenarios, the report's presets, the one runner, its result and evaluation.

The data flows scenario -> run spec -> simulation -> log -> summaries:

* :mod:`~elasticjoint.experiments.scenario`: :class:`Scenario` and its settings.
* :mod:`~elasticjoint.experiments.presets`: the report's cases, :data:`SCENARIOS`.
* :mod:`~elasticjoint.experiments.run`: :func:`run_scenario`, :func:`run_scenarios`
  (one :func:`~elasticjoint.simulation.simulate_runs` call for a list),
  :func:`run_study`; the gains of a scenario without them come from
  :func:`~elasticjoint.simulation.gains.motor_pd_gains`.
* :mod:`~elasticjoint.experiments.columns`: the log's extra columns.
* :mod:`~elasticjoint.experiments.scenario_run`: :class:`ScenarioRun` and its typed summaries.
* :mod:`~elasticjoint.experiments.evaluation` and
  :mod:`~elasticjoint.experiments.momentum_evaluation`: reading a log.
"""

from __future__ import annotations

from .presets import CASE_GROUPS, SCENARIOS, expand_cases
from .run import PreparedRun, finish_run, prepare_run, run_cases, run_scenario, run_scenarios, run_study
from .scenario import PHASES, MomentumSettings, MonitorSettings, Phase, Scenario
from .scenario_run import ContactSummary, MomentumSummary, PhaseSummary, ScenarioRun

__all__ = [
    "Scenario",
    "MonitorSettings",
    "MomentumSettings",
    "Phase",
    "PHASES",
    "SCENARIOS",
    "CASE_GROUPS",
    "expand_cases",
    "run_scenario",
    "run_scenarios",
    "run_cases",
    "run_study",
    "prepare_run",
    "finish_run",
    "PreparedRun",
    "ScenarioRun",
    "PhaseSummary",
    "ContactSummary",
    "MomentumSummary",
]
