"""An IMU fixed on a body (the pelvis): orientation, angular velocity, specific force."""


from dataclasses import dataclass, field
from typing import List

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialAcceleration, SpatialVelocity
from pydrake.systems.framework import LeafSystem

from drake_hid.sensors._common import (
    SeededNoise, as_vector, check_finite, check_nonnegative, check_period)


@dataclass
class ImuConfig:
    """An IMU of the Microstrain 3DM-GX3-25 class [cfg]; noise figures [est]."""

    # Standard deviation of the orientation error, per axis [rad].
    orientation_noise_std: float = 0.002
    # Standard deviation of the gyro noise [rad/s].
    gyro_noise_std: float = 0.003
    # Constant gyro bias in the sensor frame [rad/s]: empty = none, one value = all axes.
    gyro_bias: List[float] = field(default_factory=lambda: [0.002, -0.001, 0.0015])
    # Random walk of the gyro bias [rad/s/sqrt(s)]; 0 = constant bias.
    gyro_bias_random_walk: float = 0.0
    # Standard deviation of the accelerometer noise [m/s^2].
    accelerometer_noise_std: float = 0.02
    # Constant accelerometer bias in the sensor frame [m/s^2].
    accelerometer_bias: List[float] = field(default_factory=list)
    # Sample period [s].
    update_period: float = 1e-3
    # Seed of the noise.
    seed: int = 3

    def validate(self, where: str = "sensors.imu") -> None:
        check_period(self, where)
        check_nonnegative(self, ["orientation_noise_std", "gyro_noise_std",
                                 "gyro_bias_random_walk", "accelerometer_noise_std"], where)


def _small_rotation(rotation_vector: np.ndarray) -> RotationMatrix:
    angle = np.linalg.norm(rotation_vector)
    if angle < 1e-12:
        return RotationMatrix()
    from pydrake.common.eigen_geometry import AngleAxis
    return RotationMatrix(AngleAxis(angle, rotation_vector / angle))


class Imu(LeafSystem):
    """IMU on body B at pose X_BS.

    Outputs are sampled once per tick, with noise: orientation ``R_WS`` perturbed by a small
    random rotation (quaternion [w, x, y, z]), gyro ``w_WS_S + bias + noise``, accelerometer
    specific force ``R_SW (a_WSo_W - g_W) + bias + noise`` (reads +9.81 up when at rest).

    Input ports:
        body_poses: plant.get_body_poses_output_port() (abstract).
        body_spatial_velocities: plant.get_body_spatial_velocities_output_port() (abstract).
        body_spatial_accelerations: plant.get_body_spatial_accelerations_output_port()
            (abstract).
    Output ports:
        orientation: quaternion of R_WS [w, x, y, z], size 4.
        angular_velocity: [rad/s] in S, size 3.
        linear_acceleration: specific force [m/s^2] in S, size 3.
    """

    def __init__(self, plant, body_name: str = "pelvis", X_BS: RigidTransform = RigidTransform(),
                 config: ImuConfig = ImuConfig()):
        super().__init__()
        config.validate()
        self.config = config
        body = plant.GetBodyByName(body_name)
        self._body_index = int(body.index())
        self._X_BS = RigidTransform(X_BS)
        self._gravity = np.array(plant.gravity_field().gravity_vector())
        self._gyro_bias0 = as_vector(config.gyro_bias, 3, "sensors.imu.gyro_bias")
        self._accel_bias = as_vector(config.accelerometer_bias, 3,
                                     "sensors.imu.accelerometer_bias")
        self._noise = SeededNoise(config.seed)
        # [quaternion (4), angular velocity (3), specific force (3), gyro bias (3)]
        self._state = self.DeclareDiscreteState(13)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._accelerations = self.DeclareAbstractInputPort(
            "body_spatial_accelerations", AbstractValue.Make([SpatialAcceleration()]))
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)
        ticket = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("orientation", 4, self._calc_orientation,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("angular_velocity", 3, self._calc_angular_velocity,
                                     prerequisites_of_calc=ticket)
        self.DeclareVectorOutputPort("linear_acceleration", 3, self._calc_acceleration,
                                     prerequisites_of_calc=ticket)

    def TrueReadings(self, context):
        """(R_WS, w_WS_S, specific force in S) without noise or bias, from the inputs."""
        X_WB = self._poses.Eval(context)[self._body_index]
        V_WB = self._velocities.Eval(context)[self._body_index]
        A_WB = self._accelerations.Eval(context)[self._body_index]
        R_WB = X_WB.rotation()
        R_WS = R_WB.multiply(self._X_BS.rotation())
        p_BoSo_W = R_WB.multiply(self._X_BS.translation())
        w_WB_W = V_WB.rotational()
        a_WSo_W = A_WB.Shift(p_BoSo_W, w_WB_W).translational()
        R_SW = R_WS.inverse()
        return R_WS, R_SW.multiply(w_WB_W), R_SW.multiply(a_WSo_W - self._gravity)

    def _sample(self, context, gyro_bias):
        R_WS, w_S, f_S = self.TrueReadings(context)
        noise = self._noise
        c = self.config
        R_noisy = R_WS.multiply(_small_rotation(noise.normal(c.orientation_noise_std, 3)))
        q = R_noisy.ToQuaternion()
        state = np.zeros(13)
        state[:4] = [q.w(), q.x(), q.y(), q.z()]
        state[4:7] = w_S + gyro_bias + noise.normal(c.gyro_noise_std, 3)
        state[7:10] = f_S + self._accel_bias + noise.normal(c.accelerometer_noise_std, 3)
        state[10:13] = gyro_bias
        check_finite("Imu", state, context.get_time())
        return state

    def _initialize(self, context, discrete_state):
        self._noise.reset()
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            self._sample(context, self._gyro_bias0))

    def _update(self, context, discrete_state):
        bias = context.get_discrete_state(self._state).value()[10:13].copy()
        if self.config.gyro_bias_random_walk > 0:
            bias += self._noise.normal(
                self.config.gyro_bias_random_walk * np.sqrt(self.config.update_period), 3)
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            self._sample(context, bias))

    def _calc_orientation(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[:4])

    def _calc_angular_velocity(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[4:7])

    def _calc_acceleration(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).value()[7:10])
