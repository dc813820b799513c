"""The state estimator against the simulated plant's true state."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.errors import ScenarioError
from drake_hid.sim.builder import build_diagram
from drake_hid.sim.scenario import load_scenario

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


def _moving_right_foot_estimate(threshold_n, right_normal_force_n, left_normal_force_n=220.0,
                                flags=(1.0, 1.0)):
    """The estimator's base velocity for the standing pose with the pelvis and the left leg at
    rest and the right leg's HFE and KFE turning at 0.5 rad/s (so the right sole moves), the
    feet flagged in contact as `flags` says (left, right), the left F/T sensor reading
    `left_normal_force_n` and the right one `right_normal_force_n`."""
    from drake_hid.sim.builder import make_controller_plant
    from drake_hid.sensors.estimator import EstimatorConfig, StateEstimator
    from drake_hid.robot.model import SOLE_FRAMES, set_standing_pose
    from drake_hid.tasks.base import ReferenceLayout
    from drake_hid.robot.quantities import RobotQuantities

    scenario = load_scenario("diagrams/scenarios.yaml", "momentum_balance")
    plant = make_controller_plant(scenario)
    plant_context = plant.CreateDefaultContext()
    set_standing_pose(plant, plant_context)
    x0 = plant.GetPositionsAndVelocities(plant_context)
    robot = RobotQuantities(plant, SOLE_FRAMES)
    layout = ReferenceLayout(2)
    estimator = StateEstimator(plant, robot, EstimatorConfig(
        enabled=True, orientation_time_constant_s=0.0, stance_force_threshold_n=threshold_n),
        x0, layout)
    context = estimator.CreateDefaultContext()
    nq = plant.num_positions()
    q, v = x0[:nq], np.zeros(plant.num_velocities())
    for name in ("R_HFE", "R_KFE"):
        v[plant.GetJointByName(name).velocity_start()] = 0.5
    joints = np.concatenate([q[robot.actuated_q], v[robot.actuated_v]])
    estimator.GetInputPort("joint_state").FixValue(context, joints)
    estimator.GetInputPort("imu_orientation").FixValue(context, q[:4])
    estimator.GetInputPort("imu_angular_velocity").FixValue(context, np.zeros(3))
    refs = np.zeros(layout.size)
    refs[layout.contact] = flags
    estimator.GetInputPort("references").FixValue(context, refs)
    wrenches = np.zeros(12)
    wrenches[5], wrenches[11] = left_normal_force_n, right_normal_force_n
    estimator.GetInputPort("foot_wrenches").FixValue(context, wrenches)
    context.SetTime(0.001)
    x = estimator.get_output_port().Eval(context)
    return x[nq:nq + 6]


def test_an_unloaded_flagged_foot_is_left_out_of_the_kinematics():
    """A foot flagged in contact whose F/T sensor reads less than stance_force_threshold_n
    (30 N) does not take part in the leg kinematics: with the pelvis truly at rest and only the
    right leg moving, the estimated pelvis velocity is zero (1e-9) when the right sensor reads
    5 N; with the flags alone (threshold 0) or a loaded right foot (200 N) the moving foot is
    taken as fixed and the estimate is off by more than 0.05 (rad/s, m/s)."""
    np.testing.assert_allclose(_moving_right_foot_estimate(30.0, 5.0), 0.0, atol=1e-9)
    assert np.max(np.abs(_moving_right_foot_estimate(0.0, 5.0))) > 0.05
    assert np.max(np.abs(_moving_right_foot_estimate(30.0, 200.0))) > 0.05


def test_a_stance_foot_reading_under_the_threshold_keeps_the_flags():
    """When no flagged foot reads the stance threshold (single support, the stance foot's
    reading dipping to 50 N under a 100 N threshold), the flags alone say which foot stands:
    with the unflagged right leg moving, the estimated pelvis velocity stays zero (1e-9); with
    every foot taken instead, the moving right sole counts as fixed and the estimate is off by
    more than 0.05 (as the flags-alone-with-both-feet case shows)."""
    single = (1.0, 0.0)
    np.testing.assert_allclose(
        _moving_right_foot_estimate(100.0, 0.0, left_normal_force_n=50.0, flags=single), 0.0,
        atol=1e-9)
    assert np.max(np.abs(_moving_right_foot_estimate(100.0, 0.0, left_normal_force_n=50.0,
                                                     flags=(1.0, 1.0)))) > 0.05


def test_negative_stance_threshold_is_refused_by_name():
    """A negative stance force threshold is a scenario error naming the key and the value."""
    with pytest.raises(ScenarioError, match=r"estimator.stance_force_threshold_n .*-5"):
        load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                      "{sensors: {enabled: true}, estimator: {enabled: true, "
                      "stance_force_threshold_n: -5.0}}")
