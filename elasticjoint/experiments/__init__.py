"""Experiments as data: scenarios, the report's presets, the one runner, its result and evaluation.

The data flows scenario -> run spec -> simulation -> log -> summaries:

* :mod:`~elasticjoint.experiments.scenario`: :class:`Scenario` and its settings.
* :mod:`~elasticjoint.experiments.presets`: the report's cases, :data:`SCENARIOS`.
* :mod:`~elasticjoint.simulation.gains`: :func:`motor_pd_gains` for any robot.
* :mod:`~elasticjoint.experiments.run`: :func:`run_scenario`, :func:`run_scenarios`
  (one :func:`~elasticjoint.simulation.simulate_runs` call for a list),
  :func:`run_study`.
* :mod:`~elasticjoint.experiments.columns`: the log's extra columns.
* :mod:`~elasticjoint.experiments.scenario_run`: :class:`ScenarioRun` and its typed summaries.
* :mod:`~elasticjoint.experiments.evaluation` and
  :mod:`~elasticjoint.experiments.momentum_evaluation`: reading a log.
"""

from __future__ import annotations

from ..simulation.gains import motor_pd_gains
from .columns import add_log_columns, add_momentum_columns
from .evaluation import quiet_sigma, summarize_contacts, summarize_phases, summarize_signal
from .momentum_evaluation import summarize_momentum
from .presets import (
    CASE_GROUPS,
    ENCODER_VARIANT,
    ORIGINAL_START,
    PHYSICAL_SIGN_VARIANT,
    REPORT_SIGN_VARIANT,
    SCENARIOS,
    expand_cases,
)
from .run import (
    PreparedRun,
    build_momentum_monitors,
    build_monitors,
    finish_run,
    prepare_run,
    run_cases,
    run_scenario,
    run_scenarios,
    run_study,
)
from .scenario import PHASES, MomentumSettings, MonitorSettings, Phase, Scenario
from .scenario_run import ContactSummary, MomentumSummary, PhaseSummary, ScenarioRun

__all__ = [
    "Phase",
    "PHASES",
    "MomentumSettings",
    "MonitorSettings",
    "Scenario",
    "SCENARIOS",
    "CASE_GROUPS",
    "REPORT_SIGN_VARIANT",
    "ENCODER_VARIANT",
    "PHYSICAL_SIGN_VARIANT",
    "ORIGINAL_START",
    "expand_cases",
    "motor_pd_gains",
    "PreparedRun",
    "prepare_run",
    "finish_run",
    "run_scenario",
    "run_scenarios",
    "run_cases",
    "run_study",
    "build_monitors",
    "build_momentum_monitors",
    "add_log_columns",
    "add_momentum_columns",
    "ScenarioRun",
    "PhaseSummary",
    "ContactSummary",
    "MomentumSummary",
    "quiet_sigma",
    "summarize_signal",
    "summarize_phases",
    "summarize_contacts",
    "summarize_momentum",
]
