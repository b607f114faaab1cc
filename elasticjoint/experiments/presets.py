"""The report's cases (section 5) as :class:`~elasticjoint.experiments.scenario.Scenario` presets."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..errors import ParameterError
from ..model.robot import State
from ..simulation.sensors import OriginalModelNoise, SensorModel
from .scenario import MonitorSettings, Scenario

__all__ = ["SCENARIOS", "CASE_GROUPS", "expand_cases"]

_REAL = 0.8  # D_v of section 5.2 [Nms/rad]

#: The residual with the report's friction sign, logged as ``sigma_report``.
REPORT_SIGN_VARIANT = ("sigma_report", (("friction_sign", "report"),))
#: The residual with the elastic energy from the encoders (as in the report's model).
ENCODER_VARIANT = ("sigma_encoders", (("elastic_energy", "encoders"),))
#: The residual with the physical friction sign, beside a case that follows the report's model.
PHYSICAL_SIGN_VARIANT = ("sigma_physical", (("friction_sign", "physical"),))

#: The start of the report's own model (PARAMETERS.md): q = theta = (1.6, -0.75, 2), link velocities
#: zero, every motor velocity 0.01 rad/s; not the path's start, so the run begins with a transient.
#: ``SCENARIOS["torque-noise-original"].with_(initial_state=ORIGINAL_START)`` starts as it did.
ORIGINAL_START = State(
    q=np.array([1.6, -0.75, 2.0]),
    dq=np.zeros(3),
    theta=np.array([1.6, -0.75, 2.0]),
    dtheta=np.full(3, 0.01),
)

#: The report's cases (section 5), by name.
SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario("ideal", "Ideal conditions", "5.1", (5, 6)),
        Scenario(
            "encoder-noise",
            "Noise on the position encoders (gamma = 0.001)",
            "5.2.1",
            (7, 8),
            plant_friction=_REAL,
            sensors=SensorModel(link_encoder=1e-3, motor_encoder=1e-3, link_velocity=1e-3, motor_velocity=1e-3, seed=1),
        ),
        Scenario(
            "torque-noise",
            "Noise on the joint torque sensors (gamma = 0.01)",
            "5.2.2",
            (9, 10),
            plant_friction=_REAL,
            sensors=SensorModel(torque=1e-2, seed=2),
            monitor=MonitorSettings(elastic_energy="torque", variants=(ENCODER_VARIANT,)),
        ),
        Scenario(
            "no-friction-model",
            "Friction in the plant, none in the residual (eq. 26)",
            "5.2.3",
            (11, 12),
            plant_friction=_REAL,
            monitor=MonitorSettings(friction=None),
        ),
        Scenario(
            "encoder-noise-original",
            "Encoder noise as the report's model injects it (gamma = 0.001, into the plant too)",
            "5.2.1",
            (7, 8),
            plant_friction=_REAL,
            sensors=OriginalModelNoise(encoder=1e-3, seed=0),
            monitor=MonitorSettings(friction_sign="report", variants=(PHYSICAL_SIGN_VARIANT,)),
            torque_limit="urdf",
        ),
        Scenario(
            "torque-noise-original",
            "Torque noise as the report's model injects it (gamma = 0.01, in the plant)",
            "5.2.2",
            (9, 10),
            plant_friction=_REAL,
            sensors=OriginalModelNoise(torque=1e-2, seed=0),
            monitor=MonitorSettings(friction_sign="report", variants=(PHYSICAL_SIGN_VARIANT,)),
            torque_limit="urdf",
        ),
        *(
            Scenario(
                f"friction-sweep-{dv:g}",
                f"Viscous friction D_v = {dv:g} Nms/rad in plant and residual",
                "5.2.4",
                (fig,),
                plant_friction=dv,
                monitor=MonitorSettings(variants=(REPORT_SIGN_VARIANT,)),
            )
            for dv, fig in ((0.8, 13), (2.0, 14), (5.0, 15), (10.0, 16))
        ),
    )
}

#: Names that stand for several cases.
CASE_GROUPS: dict[str, tuple[str, ...]] = {
    "friction-sweep": tuple(n for n in SCENARIOS if n.startswith("friction-sweep-")),
    "original-noise": ("encoder-noise-original", "torque-noise-original"),
    "all": tuple(SCENARIOS),
}


def expand_cases(names: Iterable[str]) -> list[str]:
    """Case names with groups expanded, in order, without repeats; ParameterError if unknown."""
    out: list[str] = []
    for name in names:
        members = CASE_GROUPS.get(name, (name,))
        for m in members:
            if m not in SCENARIOS:
                known = sorted([*SCENARIOS, *CASE_GROUPS])
                raise ParameterError("case", name, f"unknown case; known: {known}")
            if m not in out:
                out.append(m)
    return out
