"""Per-tick dynamics quantities of a floating-base robot, from the controller's own MultibodyPlant.

The controller never reads the simulated plant: it owns a separate MultibodyPlant (and context) of
the same model, sets the estimated state into it each tick and asks it for the quantities below.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.tree import JacobianWrtVariable

from drake_hid.errors import ModelError, SignalError
from drake_hid.geometry.kernels import all_finite
from drake_hid.robot.kernels import (actuated_torques_into, centroidal_momentum, matvec_into,
                                     subtract_gravity)


def skew(r: np.ndarray) -> np.ndarray:
    """Returns the 3x3 matrix [r]x with [r]x p = r x p."""
    return np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])


class FootQuantities:
    """One foot's kinematics at the sole frame S, all in World.

    Attributes:
        J: Spatial-velocity Jacobian of S, rows [omega; v], shape (6, nv).
        Jdot_v: Bias spatial acceleration Jdot v of S, shape (6,).
        R_WS: Orientation of S in World, shape (3, 3).
        p_WS: Position of S's origin in World, shape (3,).
        V_WS: Spatial velocity of S, [omega; v], shape (6,).
    """

    def __init__(self, nv: int):
        self.J = np.zeros((6, nv))
        self.Jdot_v = np.zeros(6)
        self.R_WS = np.eye(3)
        self.p_WS = np.zeros(3)
        self.V_WS = np.zeros(6)


class RobotQuantities:
    """The dynamics quantities the tasks need, recomputed by `update(x)` once a tick.

    With h = C(q, v) v - tau_g the equations of motion read
    ``M qdd + h = B u + sum_i J_i^T lambda_i``. The centroidal momentum ``[k_G; l] = A_G v``
    (angular about the CoM first, then linear) comes from the floating base's rows of M and C v:
    with r = p_WBo - p_WCcm and X = [[I, [r]x], [0, I]], ``A_G = X M[:6]`` and
    ``Adot_G v = X (C v)[:6]`` (Drake's floating velocities are [omega_WB_W; v_WBo_W]).

    Args:
        plant: A finalized MultibodyPlant (the controller's own copy), with one floating base.
        foot_frames: Names of the sole frames, one per foot (left first).
        base_body: Name of the floating base body (None: the plant's one floating body).
        hand_frames: Names of the hand frames (left first), for hand tasks; may be empty.
    """

    def __init__(self, plant, foot_frames, base_body=None, hand_frames=()):
        if not plant.is_finalized():
            raise ModelError("RobotQuantities needs a finalized MultibodyPlant")
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.nq = plant.num_positions()
        self.nv = plant.num_velocities()
        self.mass = plant.CalcTotalMass(self.context)
        if base_body is None:
            floating = [plant.get_body(index) for index in plant.GetFloatingBaseBodies()]
            if len(floating) != 1:
                raise ModelError(f"RobotQuantities: the plant has {len(floating)} floating "
                                 "bodies; name the base body")
            base_body = floating[0].name()
        try:
            self.base = plant.GetBodyByName(base_body)
        except RuntimeError as error:
            raise ModelError(f"the model has no base body {base_body!r}: {error}") from None
        if not self.base.is_floating_base_body() or self.base.floating_velocities_start_in_v() != 0:
            raise ModelError(
                f"body {base_body!r} must be the floating base with velocities at v[0:6]")
        self.foot_names = tuple(foot_frames)
        self.foot_frames = []
        for name in foot_frames:
            if not plant.HasFrameNamed(name):
                raise ModelError(f"the model has no frame named {name!r} (a sole frame)")
            self.foot_frames.append(plant.GetFrameByName(name))
        self.hand_names = tuple(hand_frames)
        for name in self.hand_names:
            if not plant.HasFrameNamed(name):
                raise ModelError(f"the model has no frame named {name!r} (a hand frame)")
        self._world = plant.world_frame()

        # Actuated joints, in actuator order: their indices in q and v, and torque limits.
        self.actuated_q = np.zeros(plant.num_actuators(), dtype=int)
        self.actuated_v = np.zeros(plant.num_actuators(), dtype=int)
        self.torque_limits = np.zeros(plant.num_actuators())
        self.actuator_names = []
        for k, index in enumerate(plant.GetJointActuatorIndices()):
            actuator = plant.get_joint_actuator(index)
            joint = actuator.joint()
            if joint.num_velocities() != 1:
                raise ModelError(f"actuated joint {joint.name()!r} must have one DoF")
            self.actuated_q[k] = joint.position_start()
            self.actuated_v[k] = joint.velocity_start()
            self.torque_limits[k] = actuator.effort_limit()
            self.actuator_names.append(joint.name())
        self.position_lower = plant.GetPositionLowerLimits()[self.actuated_q]
        self.position_upper = plant.GetPositionUpperLimits()[self.actuated_q]

        nv = self.nv
        self.x = np.zeros(self.nq + nv)
        self.q = self.x[: self.nq]
        self.v = self.x[self.nq:]
        self.M = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self.feet = [FootQuantities(nv) for _ in foot_frames]
        self.p_WCcm = np.zeros(3)
        self.v_WCcm = np.zeros(3)
        self.A_G = np.zeros((6, nv))
        self.Adot_G_v = np.zeros(6)
        self.momentum = np.zeros(6)
        self.R_WB = np.eye(3)
        self.p_WB = np.zeros(3)
        self._zero3 = np.zeros(3)
        self._actuated_torques = np.zeros(self.actuated_v.shape[0])
        self.gravity_W = plant.gravity_field().gravity_vector().copy()
        self.gravity_from_mass_matrix = self._gravity_from_mass_matrix_holds()

    def _gravity_from_mass_matrix_holds(self) -> bool:
        """Whether tau_g = M[3:6]' g holds for this plant (checked at two states against
        CalcGravityGeneralizedForces to 1e-9 of its size).

        The floating base's translational rows of M are the total linear momentum's map,
        (M v)[3:6] = m v_WCcm, so M[3:6] = m J_WCcm and, in uniform gravity, tau_g =
        sum_i J_i' m_i g = M[3:6]' g: a product instead of a second inverse-dynamics pass.
        It fails where a body is not in the base's tree or gravity is off for some instance;
        then `update` asks Drake."""
        plant, context = self.plant, self.plant.CreateDefaultContext()
        random = np.random.default_rng(0)
        for perturb in (False, True):
            if perturb:
                q = plant.GetPositions(context) + 0.3 * random.standard_normal(self.nq)
                if self.base.has_quaternion_dofs():
                    start = self.base.floating_positions_start()
                    q[start:start + 4] /= np.linalg.norm(q[start:start + 4])
                plant.SetPositions(context, q)
            drake = plant.CalcGravityGeneralizedForces(context)
            mine = plant.CalcMassMatrix(context)[3:6].T @ self.gravity_W
            if not np.allclose(mine, drake, rtol=0.0,
                               atol=1e-9 * max(1.0, np.abs(drake).max())):
                return False
        return True

    def update(self, x: np.ndarray) -> None:
        """Recomputes every quantity at the state x = [q; v] (the plant's layout)."""
        if x.shape != self.x.shape:
            raise SignalError(f"state must have shape {self.x.shape}, got {x.shape}")
        if not all_finite(x):
            raise SignalError(f"state is not finite: {x}")
        self.x[:] = x
        plant, context = self.plant, self.context
        plant.SetPositionsAndVelocities(context, x)
        # pydrake returns new arrays: keep them (rebinding) rather than copy them again.
        self.M = plant.CalcMassMatrix(context)
        Cv = plant.CalcBiasTerm(context)
        if self.gravity_from_mass_matrix:
            subtract_gravity(Cv, self.M, self.gravity_W, self.h)
        else:
            np.subtract(Cv, plant.CalcGravityGeneralizedForces(context), out=self.h)
        world, zero, v = self._world, self._zero3, self.v
        for frame, foot in zip(self.foot_frames, self.feet):
            foot.J = plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, frame, zero, world, world)
            foot.Jdot_v = plant.CalcBiasSpatialAcceleration(
                context, JacobianWrtVariable.kV, frame, zero, world, world).get_coeffs()
            # One call for the pose: R and p as views of its 4 x 4 matrix.
            X_WS = frame.CalcPoseInWorld(context).GetAsMatrix4()
            foot.R_WS = X_WS[:3, :3]
            foot.p_WS = X_WS[:3, 3]
            matvec_into(foot.J, v, foot.V_WS)
        X_WB = self.base.EvalPoseInWorld(context).GetAsMatrix4()
        self.R_WB = X_WB[:3, :3]
        self.p_WB = X_WB[:3, 3]
        self.p_WCcm = plant.CalcCenterOfMassPositionInWorld(context)
        centroidal_momentum(self.M, Cv, v, self.p_WB, self.p_WCcm, self.mass, self.A_G,
                            self.Adot_G_v, self.momentum, self.v_WCcm)

    def actuated_torques(self, y: np.ndarray, lambda_matrix: np.ndarray) -> np.ndarray:
        """Returns tau = S (M qdd + h - Jc^T lambda) for y = [qdd; lambda], in an array this
        object keeps and the next call overwrites (copy what must outlive the tick).

        Args:
            y: Decision vector, shape (nv + 6 * num_feet,).
            lambda_matrix: Stacked Jc^T for the active feet (zero columns for inactive ones),
                shape (nv, 6 * num_feet).
        """
        torques = self._actuated_torques
        actuated_torques_into(self.M, self.h, lambda_matrix, y, self.nv, self.actuated_v, torques)
        return torques
