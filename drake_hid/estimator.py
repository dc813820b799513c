"""Floating-base state estimation from the robot's own sensors (the seed's "naive" estimator).

The joints come from the joint sensors (encoder position, Butterworth-filtered velocity). The
pelvis orientation and angular velocity come from the IMU (its gyro bias, estimated while the
robot stands still at the start, is removed). The pelvis position and linear velocity come from
leg kinematics: stance feet are assumed not to move, so the pelvis sits where the stance soles'
anchored positions put it, and its velocity makes the stance soles' velocities zero.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_hid.errors import ScenarioError, SignalError


@dataclass
class EstimatorConfig:
    """The state estimator.

    Attributes:
        enabled: Feed the controller the estimate instead of the true state (needs
            `sensors.enabled`).
        update_period: Estimation period [s] (the 1 kHz loop).
        gyro_bias_calibration_s: Time at the start over which the gyro's mean is taken as its
            bias (the robot stands still) [s]; 0 = no calibration.
    """

    enabled: bool = False
    update_period: float = 1e-3
    gyro_bias_calibration_s: float = 0.2
    # Time constant of the complementary filter that integrates the gyro and pulls the result
    # towards the IMU's orientation reading [s]; 0 = use the reading as it is.
    orientation_time_constant_s: float = 0.5

    def validate(self, where: str = "estimator") -> None:
        if not self.update_period > 0:
            raise ScenarioError(f"{where}.update_period must be > 0, got {self.update_period}")
        if not self.orientation_time_constant_s >= 0:
            raise ScenarioError(f"{where}.orientation_time_constant_s must be >= 0, got "
                                f"{self.orientation_time_constant_s}")
        if not self.gyro_bias_calibration_s >= 0:
            raise ScenarioError(f"{where}.gyro_bias_calibration_s must be >= 0, got "
                                f"{self.gyro_bias_calibration_s}")


class StateEstimator(LeafSystem):
    """Estimates [q; v] of the floating-base robot from joint sensors, the IMU and contacts.

    Input ports:
        joint_state: measured [q_j; v_j] of the actuated joints, actuator order (2 n).
        imu_orientation: quaternion [w, x, y, z] of the pelvis in World (4).
        imu_angular_velocity: the pelvis angular velocity in the pelvis frame [rad/s] (3).
        references: the controller's reference vector (its contact flags say which feet stand).
    Output port:
        estimated_state: [q; v] in the plant's layout, held between updates.

    Args:
        plant: A finalized MultibodyPlant of the robot (the controller's copy will do).
        robot: The `RobotQuantities` of that plant (joint indices, sole frames).
        config: `EstimatorConfig`.
        initial_state: The state at the start: the stance soles are anchored where it puts them.
        reference_layout: Layout of the `references` input.
    """

    def __init__(self, plant, robot, config: EstimatorConfig, initial_state, reference_layout):
        super().__init__()
        config.validate()
        self.config = config
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.robot = robot
        self.base = robot.base
        self.soles = robot.foot_frames
        self.contact_slice = reference_layout.contact
        self.nq, self.nv = plant.num_positions(), plant.num_velocities()
        n = len(robot.actuated_q)
        self._q_index = robot.actuated_q
        self._v_index = robot.actuated_v
        self._initial_state = np.array(initial_state, dtype=float)
        plant.SetPositionsAndVelocities(self.context, self._initial_state)
        self.anchors = np.array([frame.CalcPoseInWorld(self.context).translation()
                                 for frame in self.soles])
        self._x = self._initial_state.copy()
        self._gyro_sum = np.zeros(3)
        self._gyro_count = 0
        self._gyro_bias = np.zeros(3)
        self._zero3 = np.zeros(3)
        self._stood = np.ones(len(self.soles), dtype=bool)
        self._q_WB = None

        self.joint_port = self.DeclareVectorInputPort("joint_state", 2 * n)
        self.orientation_port = self.DeclareVectorInputPort("imu_orientation", 4)
        self.gyro_port = self.DeclareVectorInputPort("imu_angular_velocity", 3)
        self.references_port = self.DeclareVectorInputPort("references",
                                                           reference_layout.size)
        self._state_index = self.DeclareDiscreteState(self._initial_state)
        self.DeclareStateOutputPort("estimated_state", self._state_index)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)

    def _update(self, context, discrete_state):
        joints = self.joint_port.Eval(context)
        quaternion = self.orientation_port.Eval(context)
        gyro = self.gyro_port.Eval(context)
        refs = self.references_port.Eval(context)
        x = self.estimate(context.get_time(), joints, quaternion, gyro, refs[self.contact_slice])
        discrete_state.get_mutable_vector(self._state_index).SetFromVector(x)
        return EventStatus.Succeeded()

    def _filter_orientation(self, measured, omega_B):
        """Complementary filter: gyro integration, pulled towards the measured quaternion."""
        measured = measured / np.linalg.norm(measured)
        tau = self.config.orientation_time_constant_s
        if tau <= 0 or self._q_WB is None:
            self._q_WB = measured.copy()
            return self._q_WB
        dt = self.config.update_period
        w, x, y, z = self._q_WB
        p, q, r = omega_B
        # q_dot = 1/2 q * (0, omega_B) (body-frame rate).
        q_dot = 0.5 * np.array([-x * p - y * q - z * r, w * p + y * r - z * q,
                                w * q - x * r + z * p, w * r + x * q - y * p])
        predicted = self._q_WB + dt * q_dot
        if predicted @ measured < 0:
            measured = -measured
        alpha = min(1.0, dt / tau)
        blended = (1.0 - alpha) * predicted + alpha * measured
        self._q_WB = blended / np.linalg.norm(blended)
        return self._q_WB

    def estimate(self, t, joints, quaternion, gyro, contact):
        """One estimation step; returns [q; v] (a view of an internal buffer)."""
        for name, value in (("joint_state", joints), ("imu_orientation", quaternion),
                            ("imu_angular_velocity", gyro)):
            if not np.all(np.isfinite(value)):
                raise SignalError(f"state estimator input {name} is not finite at t = {t}: "
                                  f"{value}")
        n = len(self._q_index)
        if t < self.config.gyro_bias_calibration_s:
            self._gyro_sum += gyro
            self._gyro_count += 1
            self._gyro_bias = self._gyro_sum / self._gyro_count
        plant, ctx, x = self.plant, self.context, self._x
        q, v = x[:self.nq], x[self.nq:]
        q[self._q_index] = joints[:n]
        v[self._v_index] = joints[n:]
        omega_B = gyro - self._gyro_bias
        q_WB = self._filter_orientation(np.asarray(quaternion, dtype=float), omega_B)
        R_WB = RotationMatrix(Quaternion(q_WB))
        omega_W = R_WB @ omega_B
        # Place the pelvis at the origin with the estimated orientation, then shift it so the
        # stance soles sit at their anchors on average.
        plant.SetPositions(ctx, q)
        plant.SetFreeBodyPose(ctx, self.base, RigidTransform(R_WB, np.zeros(3)))
        stance = [i for i in range(len(self.soles)) if contact[i] > 0.5] or \
            list(range(len(self.soles)))
        # Feet that stood last tick locate the pelvis; a foot that just touched down is
        # anchored where that puts it.
        standing = [i for i in stance if self._stood[i]] or stance
        offset = np.zeros(3)
        for i in standing:
            offset += self.anchors[i] - self.soles[i].CalcPoseInWorld(ctx).translation()
        offset /= len(standing)
        plant.SetFreeBodyPose(ctx, self.base, RigidTransform(R_WB, offset))
        for i in stance:
            if not self._stood[i]:
                self.anchors[i] = self.soles[i].CalcPoseInWorld(ctx).translation()
        self._stood[:] = False
        self._stood[stance] = True
        q[:] = plant.GetPositions(ctx)
        # Pelvis linear velocity: stance soles do not move. With v = [omega; v_B; v_j], a sole's
        # translational velocity is J_w omega + v_B + J_j v_j (its Jacobian's v_B block is I).
        v[0:3] = omega_W
        v[3:6] = 0.0
        plant.SetVelocities(ctx, v)
        world = plant.world_frame()
        linear = np.zeros(3)
        for i in stance:
            J = plant.CalcJacobianTranslationalVelocity(
                ctx, JacobianWrtVariable.kV, self.soles[i], self._zero3, world, world)
            linear -= J @ v
        v[3:6] = linear / len(stance)
        return x
