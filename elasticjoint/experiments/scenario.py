"""An experiment as data: what a run needs, from the robot to the monitors' thresholds.

A :class:`Scenario` names the robot (a catalogue name for
:func:`~elasticjoint.model.loading.load_robot`, or an :class:`~elasticjoint.model.robot.ElasticRobot`),
the desired trajectory (None: the report's path of eqs. 15-17 on the 3R elbow),
the contacts, the sensors, the plant's motor friction, the controller settings
(gains, feedforward), the monitors' settings (:class:`MonitorSettings`, with
the momentum residual's :class:`MomentumSettings`), the initial state, the
rates, the integrator and the phases summarised. The report's cases
(:mod:`~elasticjoint.experiments.presets`) and any-robot studies are the same
type; :func:`~elasticjoint.experiments.run.run_scenario` runs either.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError
from ..model.friction import FrictionModel
from ..model.robot import ElasticRobot, State
from ..simulation.control import ControlGains
from ..simulation.point_forces import ContactSchedule, report_contacts
from ..simulation.sensors import OriginalModelNoise, SensorModel
from ..trajectories.protocols import Trajectory, TrajectoryPlan

if TYPE_CHECKING:
    from ..bodies.classification import ClassificationRules
    from ..bodies.obstacle import Obstacle

__all__ = ["Phase", "PHASES", "MomentumSettings", "MonitorSettings", "Scenario"]

#: The robot of the report (Table 1), the default of :attr:`Scenario.robot`.
DEFAULT_ROBOT = "elbow3r"


@dataclass(frozen=True)
class Phase:
    """An interval of the report's experiment.

    Attributes:
        letter: the report's letter (A-G), or this project's label for the two
            intervals the report leaves unnamed.
        start, end: the interval [s].
        contact: label of the contact acting in it, or None.
        named_by: ``"report"`` or ``"elasticjoint"``.
    """

    letter: str
    start: float
    end: float
    contact: str | None = None
    named_by: str = "report"


#: Phases of section 5.1; "FG" (23-26 s) and "H" (29-30 s) are this project's labels.
PHASES: tuple[Phase, ...] = (
    Phase("A", 0.0, 3.0),
    Phase("B", 3.0, 6.0, "B"),
    Phase("C", 6.0, 12.0),
    Phase("D", 12.0, 16.0, "D"),
    Phase("E", 16.0, 18.0),
    Phase("F", 18.0, 23.0, "F"),
    Phase("FG", 23.0, 26.0, named_by="elasticjoint"),
    Phase("G", 26.0, 29.0, "G"),
    Phase("H", 29.0, 30.0, named_by="elasticjoint"),
)


@dataclass(frozen=True)
class MomentumSettings:
    """Settings of the generalized-momentum residual ``r`` and its per-joint thresholds.

    Attributes:
        enabled: log the momentum residual (columns ``r_1 .. r_n``).
        gain: ``K_I`` [1/s], scalar or per joint. 50 1/s: time constant 20 ms,
            detection within a few ms for contact torques well above eps, r
            settled (5 time constants) 0.1 s after a contact starts; the noise the
            residual passes grows like ``K_I`` (encoder/velocity noise, through
            the momentum difference) or ``sqrt(K_I)`` (torque-sensor noise), so the
            energy residual's 900 1/s would multiply the noisy cases' quiet level
            by about 4 to 18.
        thresholds: ``eps_j`` [Nm] per joint. The noise-free run's quiet level
            (outside contacts and 10/K_I after each) is 4e-4, 1e-3, 4.5e-4 Nm;
            eps = (0.5, 0.5, 0.2) Nm keeps a margin of about 500 over it, of 1.8 or
            more over the noisy cases' quiet peaks at K_I = 50 1/s (worst: 0.27 Nm on
            joint 2 with torque-sensor noise, 0.09 Nm on joints 1-2 with encoder
            noise), and stays a fifth or less of the smallest contact torque to
            detect (contact D on joint 3: 2.7 Nm). Joint 3 gets the lower value:
            its quiet level is 2 to 5 times lower in every case.
        variant: the logged ``r``: ``"link"`` (torque sensors; the report's robot has them)
            or ``"total"``.
        friction: the monitor's motor friction for the ``"total"`` variant:
            ``"monitor"`` (whatever the energy residual uses: the case's friction
            model), ``"plant"``, None or a viscous coefficient.
        variants: further momentum residuals logged beside ``r``, as (column name,
            variant) pairs (default: the torque-free one as ``r_total``).
        tip_frame: where the identified force ``F_hat`` is computed (None: the robot's tool tip).
        window_factor: detections count ``window_factor / K_I`` after a contact ends,
            and false positives leave that time out (10: r has decayed to 4.5e-5 of
            the contact torque, below 1e-3 Nm here).
    """

    enabled: bool = True
    gain: ArrayLike = 50.0
    thresholds: tuple[float, ...] = (0.5, 0.5, 0.2)
    variant: str = "link"
    friction: FrictionModel | float | str | None = "monitor"
    variants: tuple[tuple[str, str], ...] = (("r_total", "total"),)
    tip_frame: str | None = None
    window_factor: float = 10.0

    def threshold_array(self, n: int) -> np.ndarray:
        """``eps_j`` [Nm] for ``n`` joints (one value is repeated); ParameterError naming the value."""
        eps = np.atleast_1d(np.asarray(self.thresholds, dtype=float))
        if eps.size == 1:
            eps = np.full(n, eps[0])
        if eps.shape != (n,) or not np.all(np.isfinite(eps)) or np.any(eps < 0.0):
            raise ParameterError(
                "monitor.momentum.thresholds", self.thresholds, f"must be one value or {n} values >= 0 [Nm]"
            )
        return eps

    @property
    def settling_time(self) -> float:
        """``5 / min(K_I)`` [s]: r reaches 99.3 % of a step in tau_ext."""
        return 5.0 / float(np.min(np.atleast_1d(np.asarray(self.gain, dtype=float))))

    @property
    def window(self) -> float:
        """``window_factor / min(K_I)`` [s]: the detection and settling window after a contact."""
        return self.window_factor / float(np.min(np.atleast_1d(np.asarray(self.gain, dtype=float))))


@dataclass(frozen=True)
class MonitorSettings:
    """Settings of the energy-residual monitor and its detector.

    Attributes:
        gain: ``k_sigma`` [1/s] (report: 900).
        threshold: ``eps_sigma`` [W] (report: 2).
        friction: the monitor's motor friction: ``"plant"`` (the plant's own,
            exact), None (no friction term, eq. 26), a viscous coefficient
            [Nms/rad] (a wrong one, say) or a :class:`~elasticjoint.model.friction.FrictionModel`.
        friction_sign: ``"physical"`` or ``"report"`` (see :mod:`elasticjoint.monitors.energy_residual`).
        elastic_energy: ``"encoders"`` or ``"torque"``.
        variants: further residuals logged beside ``sigma``, as (column name,
            settings changed) pairs, e.g. ``("sigma_report", {"friction_sign": "report"})``.
        momentum: :class:`MomentumSettings` of the momentum residual logged beside.
    """

    gain: float = 900.0
    threshold: float = 2.0
    friction: FrictionModel | float | str | None = "plant"
    friction_sign: str = "physical"
    elastic_energy: str = "encoders"
    variants: tuple[tuple[str, tuple[tuple[str, Any], ...]], ...] = ()
    momentum: MomentumSettings = field(default_factory=MomentumSettings)

    @property
    def settling_time(self) -> float:
        """``5 / k_sigma`` [s]: after a contact ends, sigma needs this long to decay by e^-5."""
        return 5.0 / self.gain


@dataclass(frozen=True)
class Scenario:
    """One experiment: everything a run needs.

    Attributes:
        name: the case's name (``elasticjoint reproduce --case NAME`` for a preset).
        title: one line for plots and tables.
        section: the report's section.
        figures: the report's figure numbers this case reproduces.
        duration: [s], a whole number of control periods.
        plant_step: integrator step [s].
        control_period: controller and monitor period [s].
        plant_friction: the plant's motor friction: a viscous coefficient ``D_v``
            [Nms/rad] (0: none), None (none), ``"robot"`` (the robot's own model,
            from its sidecar) or a :class:`~elasticjoint.model.friction.FrictionModel`.
        sensors: the measurement model.
        monitor: :class:`MonitorSettings`.
        gains: :class:`~elasticjoint.simulation.control.ControlGains`, or None for
            :func:`~elasticjoint.simulation.gains.motor_pd_gains` at the
            trajectory's start (20 rad/s).
        feedforward: ``"gravity"`` (eq. 22) or ``"full"``.
        contacts: the contact schedule.
        phases: the phases summarised (empty for a study without phases).
        robot: a name for :func:`~elasticjoint.model.loading.load_robot` or an
            :class:`~elasticjoint.model.robot.ElasticRobot`.
        trajectory: the desired joint trajectory on the control grid from t = 0
            (e.g. :func:`~elasticjoint.trajectories.joint_trajectory` or
            :func:`~elasticjoint.trajectories.cartesian_trajectory`), or None for
            the report's tool-tip path (eqs. 15-17) through the 3R inverse kinematics.
        initial_state: the state at t = 0, or None for the static equilibrium
            at the trajectory's start.
        integrator: ``"euler"``, ``"symplectic"`` or ``"verlet"`` (see
            :func:`~elasticjoint.simulation.simulate`).
        metadata: more entries for the log's metadata.
        torque_limit: the plant's motor torque saturation: ``"robot"`` (the
            robot's own, default), None (none), ``"urdf"`` (the URDF's effort
            limits) or a number [Nm] or one per joint.
        gain_bandwidth: the motor PD's bandwidth [rad/s] when ``gains`` is None
            (:func:`~elasticjoint.simulation.gains.motor_pd_gains`).
        bodies: compliant bodies the robot may touch
            (:class:`~elasticjoint.bodies.obstacle.Obstacle`): the struck body
            (with a body region) first, then objects such as a table; their
            contact forces are the plant's external torque
            (:class:`~elasticjoint.bodies.body_contact.BodyContact`).
        body_links: the links whose collision geometry meets the bodies (None: all that move).
        reaction: None (the task controller alone) or one of
            :data:`~elasticjoint.bodies.reactions.REACTIONS`: the task runs inside a
            :class:`~elasticjoint.bodies.reactions.ReactionController` whose momentum
            residual has ``monitor.momentum``'s gain and thresholds.
        classification: the rules that classify a body contact (default rules when None).
    """

    name: str
    title: str = ""
    section: str = ""
    figures: tuple[int, ...] = ()
    duration: float = 30.0
    plant_step: float = 1e-4
    control_period: float = 1e-3
    plant_friction: FrictionModel | float | str | None = 0.0
    sensors: SensorModel | OriginalModelNoise = field(default_factory=SensorModel)
    monitor: MonitorSettings = field(default_factory=MonitorSettings)
    gains: ControlGains | None = field(default_factory=ControlGains)
    feedforward: str = "gravity"
    contacts: ContactSchedule = field(default_factory=report_contacts)
    phases: tuple[Phase, ...] = PHASES
    robot: str | ElasticRobot = DEFAULT_ROBOT
    trajectory: Trajectory | TrajectoryPlan | None = None
    initial_state: State | None = None
    integrator: str = "euler"
    metadata: Mapping[str, Any] = field(default_factory=dict)
    torque_limit: ArrayLike | str | None = "robot"
    gain_bandwidth: float = 20.0
    bodies: tuple[Obstacle, ...] = ()
    body_links: tuple[str, ...] | None = None
    reaction: str | None = None
    classification: ClassificationRules | None = None

    @property
    def body(self) -> Obstacle | None:
        """The struck body (the first of :attr:`bodies`), or None."""
        return self.bodies[0] if self.bodies else None

    @property
    def contact_kind(self) -> str | None:
        """``"transient"`` (the struck body is free), ``"clamped"``, or None without bodies."""
        return None if not self.bodies else self.bodies[0].kind

    def with_(self, **changes: Any) -> Scenario:
        """A copy with some fields changed."""
        return replace(self, **changes)

    @property
    def robot_name(self) -> str:
        """The robot's name (its catalogue name, or the model's name)."""
        return self.robot if isinstance(self.robot, str) else self.robot.name

    def parameters(self) -> dict[str, Any]:
        """The scenario's settings as plain data (for summary.json)."""
        info = getattr(self.trajectory, "info", None)
        return {
            "duration": self.duration,
            "plant_step": self.plant_step,
            "control_period": self.control_period,
            "plant_friction": _friction_entry(self.plant_friction),
            "sensors": asdict(self.sensors),
            "monitor": asdict(self.monitor),
            "gains": None if self.gains is None else {"kp": _plain(self.gains.kp), "kd": _plain(self.gains.kd)},
            "feedforward": self.feedforward,
            "contacts": [asdict(c) for c in self.contacts],
            "robot": self.robot_name,
            "trajectory": "report" if self.trajectory is None else dict(info or {"kind": type(self.trajectory).__name__}),
            "integrator": self.integrator,
            "torque_limit": self.torque_limit if isinstance(self.torque_limit, (str, type(None))) else _plain(self.torque_limit),
            **({"bodies": [b.name for b in self.bodies]} if self.bodies else {}),
            **({"reaction": self.reaction} if self.reaction is not None else {}),
        }


def _plain(x: Any) -> Any:
    return np.asarray(x).tolist()


def _friction_entry(f: Any) -> Any:
    if f is None or isinstance(f, (str, int, float)):
        return f
    return repr(f)
