"""Body regions of the ISO/TS 15066 body model, read from ``regions.toml`` beside this file.

Each region has an effective spring constant ``k`` (the body's stiffness at
the contact, Table A.3 of ISO/TS 15066:2016), an effective mass ``m_H`` (the
part of the body that moves with the struck region when it is free, Table
A.3), and the permissible forces of Table A.2: quasi-static (clamping, the
body pinned against something) and transient (the body free to move away,
twice the quasi-static value; not permitted for the head). The data file
cites its sources.

Two closed forms of the body model (ISO/TS 15066 Annex A.3) follow from these
numbers for a robot of effective mass ``m_R`` at speed ``v`` striking the
region: the reduced mass ``mu = (1/m_R + 1/m_H)^-1``, the peak force of an
undamped transient contact ``F = v sqrt(mu k)``, and the largest admissible
speed ``v = F_perm / sqrt(mu k)`` (:meth:`BodyRegion.permissible_speed`).
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..errors import ParameterError

__all__ = ["BodyRegion", "BODY_REGIONS", "body_region"]

#: The data file of the body model.
REGIONS_FILE = Path(__file__).with_name("regions.toml")

#: ``"transient"``: the struck body is free to move away; ``"clamped"``: it is pinned (quasi-static contact).
CONTACT_KINDS = ("transient", "clamped")


@dataclass(frozen=True)
class BodyRegion:
    """One region of the body model.

    Attributes:
        name: the key in ``regions.toml`` (``"hand"``, ``"forearm"``, ...).
        label: the region's name in ISO/TS 15066.
        stiffness: effective spring constant ``k`` [N/m].
        effective_mass: effective mass ``m_H`` [kg].
        quasi_static_force: permissible quasi-static (clamping) force [N].
        transient_force: permissible transient force [N], None where transient
            contact is not permitted (the head).
    """

    name: str
    label: str
    stiffness: float
    effective_mass: float
    quasi_static_force: float
    transient_force: float | None

    def __post_init__(self) -> None:
        for field in ("stiffness", "effective_mass", "quasi_static_force"):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
                raise ParameterError(f"{self.name}.{field}", value, "must be a finite number > 0")
        if self.transient_force is not None and not (
            math.isfinite(self.transient_force) and self.transient_force > 0.0
        ):
            raise ParameterError(f"{self.name}.transient_force", self.transient_force, "must be > 0 or absent")

    def permissible_force(self, contact_kind: str) -> float:
        """The permissible force [N] for a ``"transient"`` or ``"clamped"`` contact.

        Where transient contact is not permitted (the head) the quasi-static value is returned.
        """
        if contact_kind not in CONTACT_KINDS:
            raise ParameterError("contact_kind", contact_kind, f"must be one of {CONTACT_KINDS}")
        if contact_kind == "transient" and self.transient_force is not None:
            return self.transient_force
        return self.quasi_static_force

    def reduced_mass(self, robot_mass: float) -> float:
        """``mu = (1/m_R + 1/m_H)^-1`` [kg] for a robot of effective mass ``robot_mass`` [kg]."""
        if not (math.isfinite(robot_mass) and robot_mass > 0.0):
            raise ParameterError("robot_mass", robot_mass, "must be a finite mass > 0 [kg]")
        return 1.0 / (1.0 / robot_mass + 1.0 / self.effective_mass)

    def permissible_speed(self, robot_mass: float, contact_kind: str = "transient") -> float:
        """The largest speed [m/s] whose undamped peak force ``v sqrt(mu k)`` stays within the limit.

        For ``"clamped"`` the body does not move: ``mu`` is the robot's mass alone.
        """
        mu = robot_mass if contact_kind == "clamped" else self.reduced_mass(robot_mass)
        return self.permissible_force(contact_kind) / math.sqrt(mu * self.stiffness)


def load_regions(path: str | Path = REGIONS_FILE) -> dict[str, BodyRegion]:
    """The regions of a TOML file (default: the bundled ISO/TS 15066 table), by name.

    Raises:
        ParameterError: the file is missing, or a region lacks a value or has a wrong one.
    """
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ParameterError("path", str(path), f"cannot read a body-region table: {exc}") from exc
    out: dict[str, BodyRegion] = {}
    for name, entry in raw.get("regions", {}).items():
        try:
            stiffness = float(entry["stiffness"]) * 1e3  # [N/mm] -> [N/m]
            transient = entry.get("transient_force")
            if not entry.get("transient_permitted", True):
                transient = None
            out[name] = BodyRegion(
                name=name,
                label=str(entry.get("label", name)),
                stiffness=stiffness,
                effective_mass=float(entry["effective_mass"]),
                quasi_static_force=float(entry["quasi_static_force"]),
                transient_force=None if transient is None else float(transient),
            )
        except KeyError as exc:
            raise ParameterError(f"regions.{name}", entry, f"lacks {exc.args[0]!r}") from exc
    if not out:
        raise ParameterError("path", str(path), "holds no [regions.<name>] table")
    return out


#: The ISO/TS 15066 body model, by region name.
BODY_REGIONS: dict[str, BodyRegion] = load_regions()


def body_region(name: str | BodyRegion) -> BodyRegion:
    """The region of that name (a :class:`BodyRegion` is returned as it is).

    Raises:
        ParameterError: no region has that name (the message lists the names).
    """
    if isinstance(name, BodyRegion):
        return name
    try:
        return BODY_REGIONS[name]
    except (KeyError, TypeError):
        raise ParameterError("body_region", name, f"unknown region; known: {sorted(BODY_REGIONS)}") from None
