"""Rigid-body terms of one control tick, computed once with Pinocchio and shared by all tasks.

The decision vector of the hierarchical inverse dynamics (Sec. IV) is
x = [q'' (nv: base twist rate in Pinocchio's local convention, then joints), lambda (the 6D
contact wrench of each sole, force then moment about the sole origin, world-aligned axes; left
foot first)]; torques are recovered from the actuated rows of Eq. 9, so they are not variables.
A flat rectangular sole is modelled by its wrench rather than by corner forces: the CoP and
friction constraints are then linear in it (Sec. IV-C) and only bind when the CoP really
reaches the sole's edge. The wrench is scaled: x holds lambda / wrench_scale (half the robot's
weight for forces, that times 0.1 m for moments), so that accelerations and wrenches have the
same order of magnitude for OSQP.

A point foot is a ball of radius r (the spec's ``contact_radius_m``; its sole frame at the
ball's bottom in the nominal posture) that rolls on the ground: it touches it at
p_c = center - r e_z, not at a point fixed on the ball. Its terms are those of the ball's point
now at p_c, and the contact holds the rolling constraint d/dt (v_center - r w x e_z) = 0, whose
drift is a_center(q'' = 0) - r (w'(q'' = 0) x e_z). Held at a point fixed on the ball instead,
the contact force acts up to r times the ball's rotation away from it, and its lateral force
times that fore-aft offset turns the robot in yaw (docs/bolt.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from dcm_stepping.robots.spec import SIDES, RobotSpec

WRENCH_SIZE = 6


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class FootTerms:
    """One sole frame at this tick (world-aligned, at the sole origin)."""

    p_sole_world: np.ndarray  # (3,) m
    rotation_world_sole: np.ndarray  # (3, 3)
    twist_sole_world: np.ndarray  # (6,) linear m/s then angular rad/s, world-aligned
    jacobian: np.ndarray  # (6, nv) world-aligned 6D Jacobian of the sole frame
    drift: np.ndarray  # (6,) J' q': classical acceleration of the sole at q'' = 0


# a per-tick record: not frozen (a frozen dataclass's __init__ costs 3x)
@dataclass
class WholeBodyTerms:
    """Everything the tasks need from the rigid-body model at one tick (Eq. 9 and the tasks)."""

    q: np.ndarray
    v: np.ndarray
    mass_matrix: np.ndarray  # M(q), (nv, nv), symmetric
    nonlinear_effects: np.ndarray  # N(q, q') of Eq. 9: Coriolis, centrifugal, gravity
    feet: dict[str, FootTerms]
    p_com_world: np.ndarray  # (3,)
    v_com_world: np.ndarray  # (3,)
    com_jacobian: np.ndarray  # (3, nv)
    com_drift: np.ndarray  # (3,) J_com' q'
    rotation_world_base: np.ndarray  # (3, 3)
    omega_base_local: np.ndarray  # (3,) base angular velocity, base frame
    contact_jacobian: np.ndarray  # Jc (12, nv): the two sole Jacobians, left first


class WholeBodyModel:
    """Pinocchio model and data of the controller, plus the frames the tasks use."""

    def __init__(self, pin_model: pin.Model, spec: RobotSpec) -> None:
        self.model = pin_model
        self.data = pin_model.createData()
        self.spec = spec
        # a point foot: its wrench's moment is held at zero (rank 0), its force in the cone
        self.point_contact = {f.side: f.contact == "point" for f in spec.feet}
        # a point foot rolls on a ball of this radius (0: a sharp point)
        self.ball_radius_m = {
            f.side: f.contact_radius_m if f.contact == "point" else 0.0 for f in spec.feet
        }
        self.nv = pin_model.nv
        self.n_forces = WRENCH_SIZE * len(SIDES)
        self.n_variables = self.nv + self.n_forces
        self.sole_frame_ids = {s: pin_model.getFrameId(spec.foot(s).sole_frame) for s in SIDES}
        for side, frame_id in self.sole_frame_ids.items():
            if frame_id >= pin_model.nframes:
                raise ValueError(f"{spec.name}: sole frame of the {side} foot is not in the model")
        joint_v_index = {name: 6 + k for k, name in enumerate(spec.joints)}
        self.v_index_actuated = np.array([joint_v_index[j] for j in spec.actuated_joints])
        self.v_index_passive = np.array([joint_v_index[j] for j in spec.passive_joints], dtype=int)
        # S_a, the actuated rows of the identity (n_actuated x nv): q''_a = S_a q''
        self.actuated_selection = np.eye(self.nv)[self.v_index_actuated]
        self.passive_damping = np.asarray(spec.passive_joint_damping_nms, dtype=float)
        self.torque_limits = spec.torque_limit_vector()
        # joint-position limits of the actuated joints, bounds in rank 0 (the spec may leave
        # them to the simulation alone: `RobotSpec.joint_limits_in_qp`)
        self.joint_limits = spec.joint_limits_in_qp
        self.q_index_actuated = self.v_index_actuated + 1  # in q: after the quaternion
        self.joint_lower = pin_model.lowerPositionLimit.take(self.q_index_actuated)
        self.joint_upper = pin_model.upperPositionLimit.take(self.q_index_actuated)
        half_weight_n = 0.5 * spec.mass_kg * 9.81
        foot_scale = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1]) * half_weight_n
        self.wrench_scale = np.tile(foot_scale, len(SIDES))  # N and N m per unit of x
        lower = np.tril_indices(self.nv, -1)
        self._lower_flat = np.ravel_multi_index(lower, (self.nv, self.nv))
        self._upper_flat = np.ravel_multi_index(lower[::-1], (self.nv, self.nv))

    def wrench_slice(self, side: str) -> slice:
        """Columns of x holding the (scaled) contact wrench of the sole on `side`."""
        start = self.nv + WRENCH_SIZE * SIDES.index(side)
        return slice(start, start + WRENCH_SIZE)

    def nominal_q(self) -> np.ndarray:
        q = pin.neutral(self.model)
        q[2] = self.spec.nominal_base_height_m
        q[7:] = self.spec.nominal_joint_positions_rad
        return q

    def hip_height_m(self) -> float:
        """Height of the hip above the sole in the nominal posture (m), mean of both legs.

        The hip is the first joint of the chain from the base to the sole frame (found from the
        kinematic tree, not from joint names)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.nominal_q())
        heights = []
        for frame_id in self.sole_frame_ids.values():
            joint = self.model.frames[frame_id].parentJoint
            while self.model.parents[joint] > 1:  # joint 1 is the free flyer
                joint = self.model.parents[joint]
            heights.append(data.oMi[joint].translation[2] - data.oMf[frame_id].translation[2])
        return float(np.mean(heights))

    def compute(self, q: np.ndarray, v: np.ndarray) -> WholeBodyTerms:
        """All rigid-body terms at (q, v), Pinocchio's convention.

        One pass of Pinocchio's computeAllTerms (M, N, joint Jacobians, CoM and its Jacobian).
        Its recursive Newton-Euler pass for N runs at q'' = 0, so the body accelerations it
        leaves in `data.a` are the drift terms: J' q' of each sole and of the CoM come from
        them without a second kinematics pass (a test checks them against finite differences).
        """
        model, data = self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        mass = data.M.copy()  # upper triangle only: mirror it
        flat = mass.ravel()
        flat[self._lower_flat] = flat[self._upper_flat]
        nle = data.nle.copy()
        p_com = data.com[0].copy()
        v_com = data.vcom[0].copy()
        com_jac = data.Jcom.copy()
        # drift terms: the accelerations at q'' = 0 that computeAllTerms left in data.a
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, False)
        com_drift = data.acom[0].copy()
        feet = {}
        frame = pin.LOCAL_WORLD_ALIGNED
        jacobians = []
        for side, frame_id in self.sole_frame_ids.items():
            placement = pin.updateFramePlacement(model, data, frame_id)  # the soles' frames only
            jac = pin.getFrameJacobian(model, data, frame_id, frame)
            twist = pin.getFrameVelocity(model, data, frame_id, frame).vector
            drift = pin.getFrameClassicalAcceleration(model, data, frame_id, frame).vector
            p_sole, rotation = placement.translation.copy(), placement.rotation.copy()
            radius = self.ball_radius_m[side]
            if radius > 0.0:  # the contact frame of a ball: at p_c, the ground's axes
                p_sole = rolling_ball_contact(p_sole, rotation, radius, jac, twist, drift)
                rotation = np.eye(3)
            feet[side] = FootTerms(
                p_sole_world=p_sole,
                rotation_world_sole=rotation,
                twist_sole_world=twist,
                jacobian=jac,
                drift=drift,
            )
            jacobians.append(jac)
        base = data.oMi[1]
        return WholeBodyTerms(
            q=q,
            v=v,
            mass_matrix=mass,
            nonlinear_effects=nle,
            feet=feet,
            p_com_world=p_com,
            v_com_world=v_com,
            com_jacobian=com_jac,
            com_drift=com_drift,
            rotation_world_base=base.rotation.copy(),
            omega_base_local=v[3:6].copy(),
            contact_jacobian=np.concatenate(jacobians),
        )


E_Z = np.array([0.0, 0.0, 1.0])


def rolling_ball_contact(p_sole, rotation_world_sole, radius_m, jac, twist, drift) -> np.ndarray:
    """A ball foot's contact point p_c = center - r e_z; ``jac``, ``twist`` and ``drift`` (of
    the sole frame) are made, in place, those of the ball's point at p_c and of the rolling
    constraint (module notes). Returns p_c."""
    to_center = rotation_world_sole @ (radius_m * E_Z)
    to_contact = to_center - radius_m * E_Z  # sole frame -> p_c
    w_angular, alpha0 = twist[3:], drift[3:]
    jac[:3] -= pin.skew(to_contact) @ jac[3:]
    twist[:3] += np.cross(w_angular, to_contact)
    center_drift = (
        drift[:3]
        + np.cross(alpha0, to_center)
        + np.cross(w_angular, np.cross(w_angular, to_center))
    )
    drift[:3] = center_drift - radius_m * np.cross(alpha0, E_Z)
    return p_sole + to_contact
