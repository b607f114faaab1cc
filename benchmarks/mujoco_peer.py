"""The MuJoCo peer: the same elastic-joint robot, built in MuJoCo from the same parameters.

MuJoCo has no elastic joint, so the reduced model is assembled from its parts:

* the links: one body per Pinocchio joint, with the joint's placement, hinge
  axis, mass, centre of mass and inertia (from robots/elbow3r.urdf through
  Pinocchio, so both engines read one file);
* the rotors: one body per joint hinged to the world, its inertia about the
  hinge equal to ``B`` (centre of mass on the axis: gravity exerts no torque on it);
* the joint springs: one fixed tendon per joint, length ``theta_i - q_i``,
  stiffness ``K_J`` (``springlength`` 0), i.e. the generalized forces
  ``-K_J (theta - q)`` on the rotor and ``+K_J (theta - q)`` on the link;
* motor viscous friction ``D_v`` as the rotor joint's damping (explicit: the
  ``eulerdamp`` flag is off), motor torques through ``qfrc_applied`` on the rotors;
* contacts off, gravity from the Pinocchio model.

MuJoCo's ``Euler`` integrator is semi-implicit (velocities first, then positions
with the new velocities), the project's default scheme. The point forces of a
contact schedule enter as body wrenches in ``xfrc_applied``: the force at the
body's centre of mass plus the moment ``(p - c) x F`` of its lever arm.

:class:`MuJoCoElastic` steps one model from Python as ``simulate`` does (the
project's controller, monitors and sensor model in the loop);
:class:`MuJoCoRollout` steps many variants with MuJoCo's batch runner
``mujoco.rollout``, the PD law of eq. 22 vectorised in numpy between calls.

Requires the ``bench`` extra (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from elasticjoint import ElasticRobot, Measurement
from elasticjoint.simulation.sensors import SensorModel, SensorReader

try:
    import mujoco
except ImportError as exc:  # pragma: no cover
    raise ImportError("the MuJoCo benchmark needs the bench extra: pip install -e '.[bench]'") from exc

INTEGRATORS = {"euler": "Euler", "rk4": "RK4"}


def _fmt(v: Any) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(v))


def _quat(R: np.ndarray) -> np.ndarray:
    q = pin.Quaternion(R)
    return np.array([q.w, q.x, q.y, q.z])


def elastic_mjcf(robot: ElasticRobot, plant_step: float, integrator: str = "euler") -> str:
    """The MJCF text of ``robot`` as an elastic-joint model (see the module docstring)."""
    model = robot.model
    data = model.createData()
    pin.computeJointJacobians(model, data, pin.neutral(model))
    g = np.array(model.gravity.linear)
    lines = [
        f'<mujoco model="{robot.name}_elastic">',
        '  <compiler angle="radian" autolimits="false"/>',
        f'  <option timestep="{float(plant_step)!r}" integrator="{INTEGRATORS[integrator]}" gravity="{_fmt(g)}">',
        '    <flag contact="disable" eulerdamp="disable"/>',
        "  </option>",
        "  <worldbody>",
    ]
    children: dict[int, list[int]] = {}
    for j in range(1, model.njoints):
        children.setdefault(model.parents[j], []).append(j)

    def body(j: int, depth: int) -> None:
        pad = "    " + "  " * depth
        M = model.jointPlacements[j]
        axis = pin.getJointJacobian(model, data, j, pin.LOCAL)[3:, model.idx_vs[j]]
        Y = model.inertias[j]
        inertia = Y.inertia
        lines.append(
            f'{pad}<body name="{model.names[j]}_body" pos="{_fmt(M.translation)}" quat="{_fmt(_quat(M.rotation))}">'
        )
        lines.append(f'{pad}  <joint name="{model.names[j]}" type="hinge" axis="{_fmt(axis)}"/>')
        full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
        lines.append(
            f'{pad}  <inertial pos="{_fmt(Y.lever)}" mass="{float(Y.mass)!r}" fullinertia="{_fmt(full)}"/>'
        )
        for c in children.get(j, []):
            body(c, depth + 1)
        lines.append(f"{pad}</body>")

    for j in children.get(0, []):
        body(j, 0)
    friction = robot.motor_friction
    viscous = np.broadcast_to(getattr(friction, "coefficient", np.zeros(robot.n)), (robot.n,))
    for i, name in enumerate(robot.joint_names):
        b = robot.motor_inertia[i]
        lines.append(f'    <body name="rotor_{name}" pos="0 {-(i + 1):d} 0">')
        lines.append(
            f'      <joint name="rotor_{name}" type="hinge" axis="0 0 1" damping="{float(viscous[i])!r}"/>'
        )
        lines.append(
            f'      <inertial pos="0 0 0" mass="1" diaginertia="{float(b)!r} {float(b)!r} {float(b)!r}"/>'
        )
        lines.append("    </body>")
    lines.append("  </worldbody>")
    lines.append("  <tendon>")
    for i, name in enumerate(robot.joint_names):
        k = robot.joint_stiffness[i]
        lines.append(f'    <fixed name="spring_{name}" stiffness="{float(k)!r}" springlength="0">')
        lines.append(f'      <joint joint="rotor_{name}" coef="1"/>')
        lines.append(f'      <joint joint="{name}" coef="-1"/>')
        lines.append("    </fixed>")
    lines.append("  </tendon>")
    lines.append("</mujoco>")
    return "\n".join(lines)


class MuJoCoElastic:
    """The elastic-joint robot in MuJoCo, driven from Python like :func:`elasticjoint.simulate`.

    Args:
        robot: the project's robot (its Pinocchio model and motor layer are translated).
        plant_step: MuJoCo's timestep [s].
        integrator: ``"euler"`` (semi-implicit) or ``"rk4"``.
    """

    def __init__(self, robot: ElasticRobot, plant_step: float = 1e-4, integrator: str = "euler") -> None:
        self.robot = robot
        self.xml = elastic_mjcf(robot, plant_step, integrator)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        m = self.model
        n = robot.n
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) for name in robot.joint_names]
        rid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"rotor_{name}") for name in robot.joint_names]
        self.link_qpos = np.array([m.jnt_qposadr[j] for j in jid])
        self.link_dof = np.array([m.jnt_dofadr[j] for j in jid])
        self.rotor_qpos = np.array([m.jnt_qposadr[j] for j in rid])
        self.rotor_dof = np.array([m.jnt_dofadr[j] for j in rid])
        self.n = n
        self.plant_step = plant_step

    def set_state(self, state: Any) -> None:
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.qpos[self.link_qpos] = state.q
        d.qpos[self.rotor_qpos] = state.theta
        d.qvel[self.link_dof] = state.dq
        d.qvel[self.rotor_dof] = state.dtheta
        mujoco.mj_forward(self.model, d)

    def _contact_terms(self, schedule: Any) -> list[tuple[float, float, bool, np.ndarray, int, np.ndarray]]:
        """(start, end, ramp, force, body id, point in the body frame) per contact."""
        model = self.robot.model
        terms = []
        for c in schedule:
            frame = model.frames[self.robot.frame_id(c.link)]
            point = frame.placement.act(np.asarray(c.offset, dtype=float))
            body = mujoco.mj_name2id(
                self.model, mujoco.mjtObj.mjOBJ_BODY, f"{model.names[frame.parentJoint]}_body"
            )
            terms.append((c.start, c.end, c.profile == "ramp", np.asarray(c.force, dtype=float), body, point))
        return terms

    def _apply_contacts(self, terms: list, t: float) -> None:
        d = self.data
        xfrc = d.xfrc_applied
        xfrc[:] = 0.0
        acting = [term for term in terms if term[0] < t < term[1]]
        if acting:  # body poses of the current state (mj_step leaves those of the state before its last step)
            mujoco.mj_kinematics(self.model, d)
        for start, end, ramp, force, body, point in acting:
            f = force * ((t - start) / (end - start)) if ramp else force
            p = d.xpos[body] + d.xmat[body].reshape(3, 3) @ point
            xfrc[body, :3] += f
            xfrc[body, 3:] += np.cross(p - d.xipos[body], f)

    def run(
        self,
        duration: float,
        state: Any,
        controller: Any,
        schedule: Any = (),
        control_period: float = 1e-3,
        substeps_inside: bool = True,
        monitors: Sequence[Any] = (),
        sensors: SensorModel | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Simulate; return (t, q log at the control instants, wall time of the loop [s]).

        Args:
            duration: [s], a whole number of control periods.
            state: initial :class:`~elasticjoint.State`.
            controller: ``controller(t, measurement) -> tau_m`` (the project's controller).
            schedule: the contacts (a :class:`~elasticjoint.simulation.point_forces.ContactSchedule`).
            control_period: [s], a whole number of plant steps.
            substeps_inside: True: ``mj_step(nstep=T_c / h)`` once per control period,
                the contact wrenches held over the period (evaluated at its midpoint with
                the lever arm of its start); False: one ``mj_step`` per plant step from
                Python, the wrenches re-evaluated before every step (the project's forcing).
            monitors: objects with ``name`` and ``update(t, measurement, tau_m)`` (the
                project's monitors), updated at every control instant with the measurement
                the controller sees and the torque held over the period that ended; their
                outputs are kept in :attr:`signals` by name.
            sensors: the measurement model (the project's
                :class:`~elasticjoint.simulation.sensors.SensorReader` draws the noise; default ideal).
        """
        m, d = self.model, self.data
        h = self.plant_step
        substeps = int(round(control_period / h))
        periods = int(round(duration / control_period))
        self.set_state(state)
        terms = self._contact_terms(schedule)
        lq, ld, rq, rd = self.link_qpos, self.link_dof, self.rotor_qpos, self.rotor_dof
        K = self.robot.joint_stiffness
        qlog = np.empty((periods + 1, self.n))
        for mon in monitors:
            reset = getattr(mon, "reset", None)
            if callable(reset):
                reset()
        updates = [mon.update for mon in monitors]
        logs: list[list[Any]] = [[] for _ in monitors]
        measure = None if sensors is None or sensors.is_ideal else SensorReader(sensors).measure
        tau_prev = np.zeros(self.n)
        step = mujoco.mj_step
        start = time.perf_counter()
        for k in range(periods + 1):
            t_k = k * control_period
            q, theta = d.qpos[lq], d.qpos[rq]
            qlog[k] = q
            if measure is None:
                meas = Measurement(t_k, q, d.qvel[ld], theta, d.qvel[rd], K * (theta - q))
            else:
                meas = measure(t_k, q, d.qvel[ld], theta, d.qvel[rd], K * (theta - q))
            command = controller(t_k, meas)
            for update, log in zip(updates, logs, strict=True):
                log.append(update(t_k, meas, tau_prev))
            if k == periods:
                break
            d.qfrc_applied[rd] = command
            tau_prev = command
            if substeps_inside:
                self._apply_contacts(terms, t_k + 0.5 * control_period)
                step(m, d, substeps)
            else:
                for i in range(substeps):
                    self._apply_contacts(terms, t_k + i * h)
                    step(m, d)
        wall = time.perf_counter() - start
        self.signals = {mon.name: np.asarray(log) for mon, log in zip(monitors, logs, strict=True)}
        return np.arange(periods + 1) * control_period, qlog, wall


class MuJoCoRollout:
    """Variants of the elastic-joint robot stepped by MuJoCo's batch runner, ``mujoco.rollout``.

    One MJCF model per distinct motor layer (the variants' frictions), one
    :class:`MjData` per thread. :meth:`run` calls ``Rollout.rollout`` once per
    control period with the state of every variant in and out, ``nstep`` =
    ``T_c / h`` physics steps, and the motor torques (``qfrc_applied`` on the
    rotor dofs, held over the period) from the PD law of eq. 22 evaluated in
    numpy on all variants at once from the tables of the project's
    :class:`~elasticjoint.simulation.control.MotorPDController` objects. No contacts, no
    sensor noise, no monitor.

    Args:
        robots: one robot per variant (one Pinocchio model; motor layers may differ).
        plant_step: MuJoCo's timestep [s].
        nthread: threads of the rollout pool (one ``MjData`` each).
    """

    def __init__(self, robots: Sequence[ElasticRobot], plant_step: float = 1e-4, nthread: int = 2) -> None:
        from mujoco import rollout  # noqa: F401  (checks the module is there)

        built: list[tuple[ElasticRobot, MuJoCoElastic]] = []
        self.models = []
        for r in robots:
            same = next(
                (
                    e
                    for known, e in built
                    if np.array_equal(known.motor_inertia, r.motor_inertia)
                    and np.array_equal(known.joint_stiffness, r.joint_stiffness)
                    and repr(known.motor_friction) == repr(r.motor_friction)
                ),
                None,
            )
            if same is None:
                same = MuJoCoElastic(r, plant_step, "euler")
                built.append((r, same))
            self.models.append(same.model)
        self.distinct = len(built)
        self.peer = built[0][1]
        m = self.peer.model
        self.nthread = int(nthread)
        self.datas = [mujoco.MjData(m) for _ in range(max(1, self.nthread))]
        self.spec = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
        self.nstate = mujoco.mj_stateSize(m, self.spec)
        qpos0 = mujoco.mj_stateSize(m, int(mujoco.mjtState.mjSTATE_TIME))
        qvel0 = mujoco.mj_stateSize(m, int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS))
        p = self.peer
        self.q_idx, self.theta_idx = qpos0 + p.link_qpos, qpos0 + p.rotor_qpos
        self.dtheta_idx = qvel0 + p.rotor_dof
        self.rotor_dof = p.rotor_dof
        self.plant_step = plant_step
        self.n = p.n

    def states(self, states: Sequence[Any]) -> np.ndarray:
        """The MuJoCo state vectors (V, nstate) of the project's initial states."""
        out = np.empty((len(states), self.nstate))
        for v, s in enumerate(states):
            self.peer.set_state(s)
            mujoco.mj_getState(self.peer.model, self.peer.data, out[v], self.spec)
        return out

    def run(
        self, duration: float, states: Sequence[Any], controllers: Sequence[Any], control_period: float = 1e-3
    ) -> tuple[np.ndarray, float]:
        """Simulate every variant; return (q log (periods + 1, V, n), wall time of the loop [s]).

        Args:
            duration: [s], a whole number of control periods.
            states: each variant's initial :class:`~elasticjoint.State`.
            controllers: each variant's :class:`~elasticjoint.simulation.control.MotorPDController`
                (its gains and tables of ``tau_d``, ``theta_d``, ``dtheta_d`` on the control grid).
            control_period: [s], a whole number of plant steps.
        """
        from mujoco import rollout

        V, n = len(states), self.n
        substeps = int(round(control_period / self.plant_step))
        periods = int(round(duration / control_period))
        laws, which = [], []
        for c in controllers:
            j = next((i for i, u in enumerate(laws) if _same_law(u, c)), None)
            if j is None:
                laws.append(c)
                j = len(laws) - 1
            which.append(j)
        if len(laws) == 1:
            tau_d, theta_d, dtheta_d = laws[0].tau_d, laws[0].theta_d, laws[0].dtheta_d
        else:
            w = np.array(which)
            tau_d, theta_d, dtheta_d = (
                np.stack([getattr(u, k) for u in laws], axis=1)[:, w]
                for k in ("tau_d", "theta_d", "dtheta_d")
            )
        kp = np.stack([c.kp for c in controllers])
        kd = np.stack([c.kd for c in controllers])
        S = self.states(states)
        out = np.empty((V, substeps, self.nstate))
        ctrl = np.zeros((V, substeps, self.peer.model.nv))
        qlog = np.empty((periods + 1, V, n))
        q_idx, th_idx, dth_idx, rd = self.q_idx, self.theta_idx, self.dtheta_idx, self.rotor_dof
        chunk = max(1, -(-V // max(1, self.nthread)))  # one chunk per thread: the fastest measured
        spec = int(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        with rollout.Rollout(nthread=self.nthread) as pool:
            roll = pool.rollout
            models, datas = self.models, self.datas
            start = time.perf_counter()
            for k in range(periods + 1):
                qlog[k] = S[:, q_idx]
                if k == periods:
                    break
                tau = tau_d[k] + kp * (theta_d[k] - S[:, th_idx]) + kd * (dtheta_d[k] - S[:, dth_idx])
                ctrl[:, :, rd] = tau[:, None, :]
                roll(
                    models,
                    datas,
                    S,
                    ctrl,
                    control_spec=spec,
                    nstep=substeps,
                    skip_checks=True,
                    state=out,
                    chunk_size=chunk,
                )
                S[...] = out[:, -1]
            wall = time.perf_counter() - start
        return qlog, wall


def _same_law(a: Any, b: Any) -> bool:
    """Two PD controllers with the same tables (so the same command for the same state)."""
    return a is b or all(
        np.array_equal(getattr(a, k), getattr(b, k)) for k in ("tau_d", "theta_d", "dtheta_d")
    )
