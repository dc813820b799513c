"""Sensors of the robot as Drake systems: joints, load cells, foot F/T sensors, IMU."""

from drake_hid.sensors._common import NOISE_SEED_PORT, add_noise_seed
from drake_hid.sensors.force_torque import ForceTorqueSensor, ForceTorqueSensorConfig
from drake_hid.sensors.imu import Imu, ImuConfig, connect_imu
from drake_hid.sensors.joint_sensors import (
    JointSensors, JointSensorsConfig, LoadCell, LoadCellConfig)

__all__ = [
    "ForceTorqueSensor", "ForceTorqueSensorConfig", "Imu", "ImuConfig", "JointSensors",
    "JointSensorsConfig", "LoadCell", "LoadCellConfig", "NOISE_SEED_PORT", "add_noise_seed",
    "connect_imu",
]
