"""An IMU fixed on a body (the pelvis): orientation, angular velocity, specific force."""


from dataclasses import dataclass, field
from typing import List
import math

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialAcceleration, SpatialVelocity
from pydrake.systems.framework import LeafSystem

from drake_hid.errors import ModelError
from drake_hid.geometry.kernels import all_finite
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


def _small_rotation(rotation_vector: np.ndarray) -> np.ndarray:
    """The rotation matrix (3, 3) of a rotation vector (Rodrigues' formula, scalar math)."""
    x, y, z = float(rotation_vector[0]), float(rotation_vector[1]), float(rotation_vector[2])
    angle = math.sqrt(x * x + y * y + z * z)
    if angle < 1e-12:
        return np.eye(3)
    x, y, z = x / angle, y / angle, z / angle
    s, c = math.sin(angle), math.cos(angle)
    t = 1.0 - c
    return np.array([[c + t * x * x, t * x * y - s * z, t * x * z + s * y],
                     [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
                     [t * x * z - s * y, t * y * z + s * x, c + t * z * z]])


def _quaternion_rotation(w, x, y, z) -> np.ndarray:
    """R (3, 3) of the quaternion [w, x, y, z] (any norm) as Drake's `RotationMatrix` makes it
    for the floating base's pose: 2 / |q|^2 with |q|^2 summed as (x^2 + z^2) + (y^2 + w^2),
    Eigen's pairwise order, so that R is bitwise the plant's body pose (tests/test_sensors.py
    holds it so with the base moving)."""
    w, x, y, z = float(w), float(x), float(y), float(z)
    two = 2.0 / ((x * x + z * z) + (y * y + w * w))
    sx, sy, sz = two * x, two * y, two * z
    swx, swy, swz = sx * w, sy * w, sz * w
    sxx, sxy, sxz = sx * x, sy * x, sz * x
    syy, syz, szz = sy * y, sz * y, sz * z
    return np.array([[1.0 - syy - szz, sxy - swz, sxz + swy],
                     [sxy + swz, 1.0 - sxx - szz, syz - swx],
                     [sxz - swy, syz + swx, 1.0 - sxx - syy]])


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
        state, generalized_acceleration: only on the plant's floating base body, which may
            connect both plant.get_state_output_port() and
            plant.get_generalized_acceleration_output_port() here instead of the three per-body
            ports above (`connect_imu` does): the base's orientation, spatial velocity and
            acceleration are its entries of q, v and vdot, the same numbers, without every
            body's list. Connecting one of the two alone is an error.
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
        self.noise = SeededNoise(self, config.seed)
        # Per-tick math in numpy (Drake's math objects cost microseconds per call from Python).
        self._R_BS = self._X_BS.rotation().matrix()
        self._p_BS = self._X_BS.translation().copy()
        self._has_offset = bool(np.any(self._p_BS != 0.0))
        # One noise draw per sample: [orientation (3), gyro (3), accelerometer (3)].
        self._noise_std = np.array([config.orientation_noise_std] * 3
                                   + [config.gyro_noise_std] * 3
                                   + [config.accelerometer_noise_std] * 3)
        # Four groups: the quaternion (4), angular velocity (3) and specific force (3), which
        # the outputs are (Drake's state outputs: no Python per tick), and the gyro bias (3).
        self._orientation = self.DeclareDiscreteState(4)
        self._angular_velocity = self.DeclareDiscreteState(3)
        self._specific_force = self.DeclareDiscreteState(3)
        self._gyro_bias = self.DeclareDiscreteState(3)
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._accelerations = self.DeclareAbstractInputPort(
            "body_spatial_accelerations", AbstractValue.Make([SpatialAcceleration()]))
        # The floating base's pose, velocity and acceleration from the plant's vectors: q, v and
        # vdot start with its quaternion [w, x, y, z], [w_WB; v_WBo] and [alpha_WB; a_WBo]
        # (Drake's quaternion floating joint).
        self._floating = (body.is_floating_base_body()
                          and body.floating_positions_start() == 0
                          and body.floating_velocities_start_in_v() == 0)
        if self._floating:
            self._nq = plant.num_positions()
            self._state_port = self.DeclareVectorInputPort(
                "state", plant.num_positions() + plant.num_velocities())
            self._vdot_port = self.DeclareVectorInputPort(
                "generalized_acceleration", plant.num_velocities())
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(config.update_period, 0.0, self._update)
        self.DeclareStateOutputPort("orientation", self._orientation)
        self.DeclareStateOutputPort("angular_velocity", self._angular_velocity)
        self.DeclareStateOutputPort("linear_acceleration", self._specific_force)

    def TrueReadings(self, context):
        """(R_WS, w_WS_S, specific force in S) without noise or bias, from the inputs."""
        R_WS, w_S, f_S = self._true_readings(context)
        return RotationMatrix(R_WS), w_S, f_S

    def _true_readings(self, context):
        """As `TrueReadings`, R_WS as a numpy (3, 3) array."""
        if self._floating and self._state_port.HasValue(context):
            nq = self._nq
            x = self._state_port.Eval(context)
            R_WB = _quaternion_rotation(x[0], x[1], x[2], x[3])
            w_WB_W = x[nq:nq + 3]
            if not self._vdot_port.HasValue(context):
                raise ModelError("Imu: its 'state' input is connected but not "
                                 "'generalized_acceleration'; connect both (connect_imu) or "
                                 "neither (then 'body_spatial_velocities' and "
                                 "'body_spatial_accelerations')")
            A_WB = self._vdot_port.Eval(context)[0:6]
        else:
            R_WB = self._poses.Eval(context)[self._body_index].rotation().matrix()
            w_WB_W = self._velocities.Eval(context)[self._body_index].rotational()
            A_WB = self._accelerations.Eval(context)[self._body_index].get_coeffs()
        a_WSo_W = A_WB[3:]
        if self._has_offset:
            # a_WSo = a_WBo + alpha x p + w x (w x p), p = p_BoSo_W.
            p = R_WB @ self._p_BS
            a_WSo_W = a_WSo_W + np.cross(A_WB[:3], p) + np.cross(w_WB_W, np.cross(w_WB_W, p))
        R_WS = R_WB @ self._R_BS
        # R_SW v = R_WS^T v = v @ R_WS.
        return R_WS, w_WB_W @ R_WS, (a_WSo_W - self._gravity) @ R_WS

    def _sample(self, context, gyro_bias, discrete_state):
        """Writes a reading with `gyro_bias` into `discrete_state`."""
        R_WS, w_S, f_S = self._true_readings(context)
        z = self.noise.normal(context, self._noise_std, 9)
        q = RotationMatrix(R_WS @ _small_rotation(z[:3])).ToQuaternion()
        quaternion = np.array([q.w(), q.x(), q.y(), q.z()])
        w = w_S + gyro_bias + z[3:6]
        f = f_S + self._accel_bias + z[6:9]
        if not (all_finite(quaternion) and all_finite(w) and all_finite(f)
                and all_finite(gyro_bias)):
            check_finite("Imu", np.concatenate([quaternion, w, f, gyro_bias]), context.get_time())
        discrete_state.get_mutable_vector(self._orientation).SetFromVector(quaternion)
        discrete_state.get_mutable_vector(self._angular_velocity).SetFromVector(w)
        discrete_state.get_mutable_vector(self._specific_force).SetFromVector(f)
        discrete_state.get_mutable_vector(self._gyro_bias).SetFromVector(gyro_bias)

    def _initialize(self, context, discrete_state):
        self.noise.reset(context)
        self._sample(context, self._gyro_bias0, discrete_state)

    def _update(self, context, discrete_state):
        bias = context.get_discrete_state(self._gyro_bias).value()
        if self.config.gyro_bias_random_walk > 0:
            bias = bias + self.noise.normal(
                context, self.config.gyro_bias_random_walk * np.sqrt(self.config.update_period), 3)
        self._sample(context, bias, discrete_state)


def connect_imu(builder, plant, imu: Imu) -> None:
    """Connects `imu`'s inputs to `plant`: on the floating base the state and generalized
    acceleration vectors, on another body the per-body pose, velocity and acceleration
    ports."""
    if imu.HasInputPort("state"):
        builder.Connect(plant.get_state_output_port(), imu.GetInputPort("state"))
        builder.Connect(plant.get_generalized_acceleration_output_port(),
                        imu.GetInputPort("generalized_acceleration"))
    else:
        builder.Connect(plant.get_body_poses_output_port(), imu.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(),
                        imu.GetInputPort("body_spatial_velocities"))
        builder.Connect(plant.get_body_spatial_accelerations_output_port(),
                        imu.GetInputPort("body_spatial_accelerations"))
