"""The report's cases (section 5) as :class:`~elasticjoint.experiments.scenario.Scenario` presets."""

from __future__ import annotations

from collections.abc import Iterable

from ..errors import ParameterError
from ..sensors import SensorModel
from .scenario import MonitorSettings, Scenario

__all__ = ["SCENARIOS", "CASE_GROUPS", "REPORT_SIGN_VARIANT", "ENCODER_VARIANT", "expand_cases"]

_REAL = 0.8  # D_v of section 5.2 [Nms/rad]

#: The residual with the report's friction sign, logged as ``sigma_report``.
REPORT_SIGN_VARIANT = ("sigma_report", (("friction_sign", "report"),))
#: The residual with the elastic energy from the encoders (as in the report's model).
ENCODER_VARIANT = ("sigma_encoders", (("elastic_energy", "encoders"),))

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
