"""The state estimator against the simulated plant's true state."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.builder import build_diagram
from drake_hid.errors import ScenarioError
from drake_hid.scenario import load_scenario

IDEAL_SENSORS = ("joints: {position_noise_std: 0.0, position_resolution: 0.0, "
                 "velocity_filter_frequency: 0.0}, imu: {orientation_noise_std: 0.0, "
                 "gyro_noise_std: 0.0, gyro_bias: [0, 0, 0]}")


def estimate_errors(sensors_text, estimator_text="", times=(0.1, 0.3, 0.5)):
    scenario = load_scenario(
        "diagrams/scenarios.yaml", "momentum_balance",
        f"{{sensors: {{enabled: true, {sensors_text}}}, estimator: {{enabled: true"
        f"{estimator_text}}}}}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant_context = built.plant.GetMyMutableContextFromRoot(context)
    built.plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    estimator = built.extras["estimator"]
    estimator_context = estimator.GetMyContextFromRoot(context)
    nq = built.plant.num_positions()
    errors = []
    for t in times:
        simulator.AdvanceTo(t)
        error = (estimator.get_output_port().Eval(estimator_context)
                 - built.plant.GetPositionsAndVelocities(plant_context))
        errors.append({"quaternion": np.max(np.abs(error[:4])),
                       "base_position": np.max(np.abs(error[4:7])),
                       "joints": np.max(np.abs(error[7:nq])),
                       "angular_velocity": np.max(np.abs(error[nq:nq + 3])),
                       "base_velocity": np.max(np.abs(error[nq + 3:nq + 6])),
                       "joint_velocity": np.max(np.abs(error[nq + 6:]))})
    return errors


def test_ideal_sensors_give_the_true_state():
    """With noise-free sensors and no velocity filter, the estimate (IMU orientation and gyro,
    joint encoders, pelvis position and velocity from stance-leg kinematics) equals the plant's
    true state up to the sensors' one-tick sampling delay while standing: quaternion and
    positions within 1e-3, velocities within 5e-3 (rad/s, m/s)."""
    for errors in estimate_errors(IDEAL_SENSORS):
        assert errors["quaternion"] < 1e-3 and errors["joints"] < 1e-3
        assert errors["base_position"] < 1e-3
        assert errors["angular_velocity"] < 5e-3 and errors["base_velocity"] < 5e-3
        assert errors["joint_velocity"] < 5e-3


def test_noisy_sensors_give_a_bounded_error():
    """With the default sensor noise (encoder 2e-4 rad, IMU orientation 2e-3 rad, gyro 3e-3
    rad/s with bias, 50 Hz velocity filter) the estimate stays within a few noise levels of the
    true state: orientation 1e-2, pelvis position 1.5e-2 m, joints 2e-3 rad, velocities 0.2."""
    for errors in estimate_errors(""):
        assert errors["quaternion"] < 1e-2 and errors["base_position"] < 1.5e-2
        assert errors["joints"] < 2e-3
        assert max(errors["angular_velocity"], errors["base_velocity"],
                   errors["joint_velocity"]) < 0.2


def test_estimator_needs_sensors():
    """An estimator without sensors is a scenario error naming both keys."""
    with pytest.raises(ScenarioError, match="sensors.enabled"):
        load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                      "{estimator: {enabled: true}}")
