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

Requires the ``bench`` extra (``pip install -e ".[bench]"``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from elasticjoint import ElasticRobot, Measurement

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
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Simulate; return (t, q log at the control instants, wall time of the loop [s]).

        Args:
            duration: [s], a whole number of control periods.
            state: initial :class:`~elasticjoint.State`.
            controller: ``controller(t, measurement) -> tau_m`` (the project's controller).
            schedule: the contacts (a :class:`~elasticjoint.contacts.ContactSchedule`).
            control_period: [s], a whole number of plant steps.
            substeps_inside: True: ``mj_step(nstep=T_c / h)`` once per control period,
                the contact wrenches held over the period (evaluated at its midpoint with
                the lever arm of its start); False: one ``mj_step`` per plant step from
                Python, the wrenches re-evaluated before every step (the project's forcing).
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
        step = mujoco.mj_step
        start = time.perf_counter()
        for k in range(periods + 1):
            t_k = k * control_period
            q, theta = d.qpos[lq].copy(), d.qpos[rq].copy()
            meas = Measurement(t_k, q, d.qvel[ld].copy(), theta, d.qvel[rd].copy(), K * (theta - q))
            qlog[k] = q
            if k == periods:
                break
            d.qfrc_applied[rd] = controller(t_k, meas)
            if substeps_inside:
                self._apply_contacts(terms, t_k + 0.5 * control_period)
                step(m, d, substeps)
            else:
                for i in range(substeps):
                    self._apply_contacts(terms, t_k + i * h)
                    step(m, d)
        wall = time.perf_counter() - start
        return np.arange(periods + 1) * control_period, qlog, wall
