"""The invariant EKF estimator (drake_hid/sensors/ekf_estimator.py): its math, the system, the loop."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_hid.errors import ScenarioError, SignalError
from drake_hid.robot.model import SOLE_FRAMES, set_standing_pose
from drake_hid.robot.quantities import RobotQuantities
from drake_hid.sensors.ekf_estimator import (
    InvariantEkfEstimator, ekf_propagate, error_size, mean_size, so3_exp, so3_log)
from drake_hid.sensors.estimator import EstimatorConfig
from drake_hid.sim.builder import build_diagram, make_controller_plant
from drake_hid.sim.scenario import Scenario, load_scenario
from drake_hid.tasks.base import ReferenceLayout

IDEAL_SENSORS = ("joints: {position_noise_std: 0.0, position_resolution: 0.0, "
                 "velocity_filter_frequency: 0.0}, imu: {orientation_noise_std: 0.0, "
                 "gyro_noise_std: 0.0, gyro_bias: [0, 0, 0], accelerometer_noise_std: 0.0}")
GRAVITY = np.array([0.0, 0.0, -9.81])
NUM_FEET = 2


def params():
    """The kernel's noise parameters of the default EkfConfig at 1 ms."""
    config = EstimatorConfig()
    plant = make_controller_plant(Scenario())
    context = plant.CreateDefaultContext()
    set_standing_pose(plant, context)
    estimator = InvariantEkfEstimator(plant, RobotQuantities(plant, SOLE_FRAMES), config,
                                      plant.GetPositionsAndVelocities(context),
                                      ReferenceLayout(NUM_FEET))
    return estimator._params


def propagate(mean, P, omega, accel, dt=1e-3, parameters=None):
    """(mean, P, Phi) after one `ekf_propagate` step of copies of mean and P."""
    n = error_size(NUM_FEET)
    mean, P, Phi = mean.copy(), P.copy(), np.empty((n, n))
    ekf_propagate(mean, P, omega, accel, dt, GRAVITY, parameters, NUM_FEET, Phi,
                  np.empty((n, n)), np.empty((n, n)))
    return mean, P, Phi


def group_error(mean, reference):
    """xi with X(mean) = exp(xi) X(reference), to first order in the vector parts, and the
    bias differences (mean layout as ekf_estimator lays it out)."""
    R, R_ref = mean[0:9].reshape(3, 3), reference[0:9].reshape(3, 3)
    R_error = R @ R_ref.T
    xi = np.zeros(error_size(NUM_FEET))
    so3_log(R_error, xi[0:3])
    for block in range(2 + NUM_FEET):
        start = 9 + 3 * block
        xi[3 + 3 * block:6 + 3 * block] = mean[start:start + 3] - R_error @ reference[
            start:start + 3]
    xi[9 + 3 * NUM_FEET:] = mean[15 + 3 * NUM_FEET:] - reference[15 + 3 * NUM_FEET:]
    return xi


def perturbed(mean, xi):
    """exp(xi) X(mean) (the vector parts to first order) and the biases plus theirs."""
    out = mean.copy()
    gamma, jacobian = np.empty((3, 3)), np.empty((3, 3))
    so3_exp(xi[0:3], gamma, jacobian)
    out[0:9] = (gamma @ mean[0:9].reshape(3, 3)).ravel()
    for block in range(2 + NUM_FEET):
        start = 9 + 3 * block
        out[start:start + 3] = gamma @ mean[start:start + 3] + xi[3 + 3 * block:6 + 3 * block]
    out[15 + 3 * NUM_FEET:] += xi[9 + 3 * NUM_FEET:]
    return out


def generic_mean(seed=1):
    rng = np.random.default_rng(seed)
    mean = np.zeros(mean_size(NUM_FEET))
    gamma, jacobian = np.empty((3, 3)), np.empty((3, 3))
    so3_exp(rng.normal(0.0, 0.5, 3), gamma, jacobian)
    mean[0:9] = gamma.ravel()
    mean[9:] = rng.normal(0.0, 0.5, mean.size - 9)
    mean[15 + 3 * NUM_FEET:] *= 0.01
    return mean


def test_propagation_follows_a_known_motion():
    """With no noise, a body turning at a constant rate about z (0.5 rad/s) and accelerating at
    a constant a_W = (0.1, 0, 0) m/s^2 (the accelerometer reading R^T (a_W - g) each tick), the
    mean after 1000 ticks of 1 ms is v = a_W t, p = a_W t^2 / 2, R = exp(w t) (1e-9)."""
    parameters = params()
    mean = np.zeros(mean_size(NUM_FEET))
    mean[0:9] = np.eye(3).ravel()
    P = np.eye(error_size(NUM_FEET)) * 1e-6
    omega, a_W = np.array([0.0, 0.0, 0.5]), np.array([0.1, 0.0, 0.0])
    for _ in range(1000):
        R = mean[0:9].reshape(3, 3)
        mean, P, _ = propagate(mean, P, omega, R.T @ (a_W - GRAVITY),
                               parameters=parameters)
    gamma, jacobian = np.empty((3, 3)), np.empty((3, 3))
    so3_exp(omega * 1.0, gamma, jacobian)
    np.testing.assert_allclose(mean[9:12], a_W * 1.0, atol=1e-9)
    np.testing.assert_allclose(mean[12:15], 0.5 * a_W, atol=1e-9)
    np.testing.assert_allclose(mean[0:9].reshape(3, 3), gamma, atol=1e-9)


def test_propagation_jacobian_matches_finite_differences():
    """The covariance step's Phi = I + A dt is the Jacobian of one mean step with respect to
    the right-invariant error: central differences (1e-6) of the propagated error of
    exp(xi) X against X agree with Phi to 2e-5 (one step of dt = 1e-3: the O(dt^2) terms;
    measured 4.9e-6, and zeroing the orientation row's gyro-bias block makes it 1e-3)."""
    parameters = params()
    mean = generic_mean()
    omega, accel = np.array([0.3, -0.2, 0.1]), np.array([0.5, -0.3, 9.7])
    n = error_size(NUM_FEET)
    nominal, _, Phi = propagate(mean, np.eye(n), omega, accel, parameters=parameters)
    eps = 1e-6
    jacobian = np.zeros((n, n))
    for i in range(n):
        step = np.zeros(n)
        step[i] = eps
        plus = propagate(perturbed(mean, step), np.eye(n), omega, accel, parameters=parameters)
        minus = propagate(perturbed(mean, -step), np.eye(n), omega, accel, parameters=parameters)
        jacobian[:, i] = (group_error(plus[0], nominal) - group_error(minus[0], nominal)) / (
            2 * eps)
    np.testing.assert_allclose(Phi, jacobian, atol=2e-5)


def simulate(sensors_text, duration, name="momentum_balance", extra="",
             filename="diagrams/scenarios.yaml"):
    """(built, estimator, its context, [(estimate, true state)] every 10 ms) of a run on the
    EKF's estimate."""
    scenario = load_scenario(
        filename, name,
        f"{{duration_s: {duration}, sensors: {{enabled: true, {sensors_text}}}, "
        f"estimator: {{enabled: true, kind: ekf{extra}}}}}")
    built = build_diagram(scenario)
    simulator = Simulator(built.diagram)
    context = simulator.get_mutable_context()
    plant = built.plant
    plant_context = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, built.initial_state)
    estimator = built.extras["estimator"]
    estimator_context = estimator.GetMyContextFromRoot(context)
    samples = []
    simulator.Initialize()
    for k in range(1, int(round(duration / 0.01)) + 1):
        simulator.AdvanceTo(0.01 * k)
        samples.append((estimator.get_output_port().Eval(estimator_context).copy(),
                        plant.GetPositionsAndVelocities(plant_context).copy()))
    return built, estimator, estimator_context, samples


def test_ideal_sensors_give_the_true_state():
    """With noise-free sensors (no velocity filter, no gyro bias) on the standing robot the EKF's
    estimate equals the plant's true state up to the sensors' one-tick delay: quaternion 1e-4,
    pelvis position 1e-3 m, angular velocity 1e-3 rad/s, pelvis velocity 2e-3 m/s, joints 1e-3
    (measured over 0.5 s: 2.3e-8, 8.2e-5, 1.7e-6, 1.9e-4; joints exact)."""
    built, _, _, samples = simulate(IDEAL_SENSORS, 0.5)
    nq = built.plant.num_positions()
    for estimate, true in samples:
        error = np.abs(estimate - true)
        assert error[:4].max() < 1e-4 and error[4:7].max() < 1e-3
        assert error[7:nq].max() < 1e-3
        assert error[nq:nq + 3].max() < 1e-3 and error[nq + 3:nq + 6].max() < 2e-3


@pytest.fixture(scope="module")
def push_run():
    """push_recovery (a 5 Ns push at 1 s for 0.1 s) for 1.5 s on the EKF's estimate, default
    sensor noise."""
    return simulate("", 1.5, name="push_recovery")


def test_push_run_errors_are_small(push_run):
    """In the loop through a 5 Ns push with the default sensor noise, the RMS errors against the
    plant's true state (every 10 ms) stay below: pelvis orientation 1e-3 rad (angle of
    R_est R_true^T), pelvis velocity 4e-3 m/s, CoM position 2e-3 m (CalcCenterOfMass of the
    true and the estimated state); measured 2.7e-4, 8.5e-4, 1.8e-4 (the complementary filter's
    over the whole 4 s push_recovery run, benchmarks/bench_estimators.py: 1.9e-3, 1.45e-2,
    1.3e-3)."""
    built, _, _, samples = push_run
    assert_errors_below(built, samples, 1e-3, 4e-3, 2e-3)


def assert_errors_below(built, samples, orientation_rad, velocity_m_s, com_m):
    plant = built.plant
    nq = plant.num_positions()
    context = plant.CreateDefaultContext()
    angles, velocities, coms = [], [], []
    for estimate, true in samples:
        q_e = estimate[:4] / np.linalg.norm(estimate[:4])
        angles.append(2 * math.acos(min(1.0, abs(float(q_e @ true[:4])))))
        velocities.append(np.linalg.norm(estimate[nq + 3:nq + 6] - true[nq + 3:nq + 6]))
        plant.SetPositionsAndVelocities(context, true)
        com = plant.CalcCenterOfMassPositionInWorld(context, [built.robot_instance])
        plant.SetPositionsAndVelocities(context, estimate)
        coms.append(np.linalg.norm(
            plant.CalcCenterOfMassPositionInWorld(context, [built.robot_instance]) - com))
    rms = lambda values: np.sqrt(np.mean(np.square(values)))  # noqa: E731
    assert rms(angles) < orientation_rad
    assert rms(velocities) < velocity_m_s
    assert rms(coms) < com_m


def test_covariance_stays_symmetric_positive_definite(push_run):
    """After the push run the covariance is symmetric (1e-15 relative) and positive definite
    (smallest eigenvalue > 0), and the gyro bias estimate is within 5e-4 rad/s of the IMU's
    (2, -1, 1.5) mrad/s."""
    _, estimator, context, _ = push_run
    P = estimator.covariance(context)
    assert np.max(np.abs(P - P.T)) <= 1e-15 * np.max(np.abs(P))
    assert np.linalg.eigvalsh(P).min() > 0
    gyro_bias = estimator.mean(context)[15 + 3 * NUM_FEET:18 + 3 * NUM_FEET]
    np.testing.assert_allclose(gyro_bias, [0.002, -0.001, 0.0015], atol=5e-4)


def standalone(contact=(1.0, 1.0), output="direct"):
    """An EKF estimator on the standing pose with fixed inputs (the robot at rest)."""
    plant = make_controller_plant(Scenario())
    plant_context = plant.CreateDefaultContext()
    set_standing_pose(plant, plant_context)
    x0 = plant.GetPositionsAndVelocities(plant_context)
    robot = RobotQuantities(plant, SOLE_FRAMES)
    layout = ReferenceLayout(NUM_FEET)
    estimator = InvariantEkfEstimator(
        plant, robot, EstimatorConfig(enabled=True, kind="ekf", output=output), x0, layout)
    context = estimator.CreateDefaultContext()
    nq = plant.num_positions()
    joints = np.concatenate([x0[:nq][robot.actuated_q], np.zeros(len(robot.actuated_v))])
    estimator.GetInputPort("joint_state").FixValue(context, joints)
    estimator.GetInputPort("imu_orientation").FixValue(context, x0[:4])
    estimator.GetInputPort("imu_angular_velocity").FixValue(context, np.zeros(3))
    estimator.GetInputPort("imu_linear_acceleration").FixValue(context, -GRAVITY)
    refs = np.zeros(layout.size)
    refs[layout.contact] = contact
    estimator.GetInputPort("references").FixValue(context, refs)
    estimator.GetInputPort("foot_wrenches").FixValue(context, np.tile([0, 0, 0, 0, 0, 200.0],
                                                                      NUM_FEET))
    return estimator, context, plant, x0


def advance(estimator, context, ticks):
    for _ in range(ticks):
        context.SetTime(context.get_time() + 1e-3)
        context.SetDiscreteState(estimator.EvalUniquePeriodicDiscreteUpdate(context))


def test_a_swinging_foot_sits_where_the_leg_puts_it():
    """A foot not in stance is reset to the leg kinematics every tick: after 50 ticks with the
    right foot unflagged, its mean is the right sole's World position of the estimated state
    (CalcPoseInWorld, 1e-12), and the covariance stays symmetric positive definite."""
    estimator, context, plant, _ = standalone(contact=(1.0, 0.0))
    advance(estimator, context, 50)
    x = estimator.get_output_port().Eval(context)
    plant_context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(plant_context, x)
    p_right = plant.GetFrameByName(SOLE_FRAMES[1]).CalcPoseInWorld(plant_context).translation()
    # the output is computed from this tick's inputs, the mean is the last update's
    advance(estimator, context, 1)
    np.testing.assert_allclose(estimator.mean(context)[18:21], p_right, atol=1e-12)
    P = estimator.covariance(context)
    assert np.linalg.eigvalsh(0.5 * (P + P.T)).min() > 0


def test_the_filter_lives_in_the_context():
    """Two Contexts of one estimator do not interfere, and a cloned Context continues exactly
    as the original: after 20 ticks of one, a fresh Context still outputs the initial state
    (1e-12), and a clone stepped 10 more ticks equals the original stepped alike (bitwise)."""
    estimator, context, _, x0 = standalone()
    fresh = context.Clone()
    advance(estimator, context, 20)
    clone = context.Clone()
    advance(estimator, context, 10)
    advance(estimator, clone, 10)
    np.testing.assert_array_equal(estimator.mean(clone), estimator.mean(context))
    np.testing.assert_array_equal(estimator.covariance(clone), estimator.covariance(context))
    # the fresh context's discrete state is untouched: its held estimate is the initial state
    np.testing.assert_allclose(fresh.get_discrete_state(0).value(), x0, atol=1e-12)


def test_held_output_is_the_last_updates_estimate():
    """With `output: held` the output between ticks is what the direct output computed at the
    last tick (bitwise, 5 ticks, the gyro turning at 0.1 rad/s about x): one tick later."""
    direct, direct_context, _, _ = standalone()
    held, held_context, _, _ = standalone(output="held")
    for estimator, context in ((direct, direct_context), (held, held_context)):
        estimator.GetInputPort("imu_angular_velocity").FixValue(context, [0.1, 0.0, 0.0])
    for _ in range(5):
        direct_context.SetTime(direct_context.get_time() + 1e-3)
        at_tick = np.array(direct.get_output_port().Eval(direct_context))
        direct_context.SetDiscreteState(direct.EvalUniquePeriodicDiscreteUpdate(direct_context))
        advance(held, held_context, 1)
        np.testing.assert_array_equal(held.get_output_port().Eval(held_context), at_tick)


def test_a_non_finite_accelerometer_reading_names_the_port():
    """A NaN on the accelerometer input raises SignalError naming imu_linear_acceleration."""
    estimator, context, _, _ = standalone()
    advance(estimator, context, 1)
    estimator.GetInputPort("imu_linear_acceleration").FixValue(context, [0.0, np.nan, 9.81])
    context.SetTime(0.5)
    with pytest.raises(SignalError, match="imu_linear_acceleration"):
        estimator.get_output_port().Eval(context)


def test_unknown_estimator_kind_is_refused_by_name():
    """An unknown estimator kind is a scenario error naming the key, the value and the valid
    kinds; a negative EKF noise figure names its key and value."""
    with pytest.raises(ScenarioError, match=r"estimator\.kind .*'complementary', 'ekf'.*'kalman'"):
        load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                      "{sensors: {enabled: true}, estimator: {enabled: true, kind: kalman}}")
    with pytest.raises(ScenarioError, match=r"estimator\.ekf\.kinematics_noise_m .*-0\.1"):
        load_scenario("diagrams/scenarios.yaml", "momentum_balance",
                      "{sensors: {enabled: true}, estimator: {enabled: true, kind: ekf, "
                      "ekf: {kinematics_noise_m: -0.1}}}")


@pytest.mark.experiment
def test_single_support_on_the_ekf():
    """single_support in full (17 s: weight shift, lift-off, 5 Ns push on one foot, touch-down)
    on the EKF's estimate with the default sensor noise: the robot does not fall, and the RMS
    errors stay below orientation 5e-4 rad, pelvis velocity 4e-3 m/s, CoM 3e-3 m (measured by
    benchmarks/bench_estimators.py: 1.2e-4, 1.2e-3, 7.8e-4; the complementary filter's 9.5e-4,
    1.9e-2, 8.9e-4)."""
    built, _, _, samples = simulate("", 17.0, name="single_support",
                                    filename="diagrams/experiments.yaml")
    # did not fall: the pelvis ends within 10 cm of its initial height
    assert abs(samples[-1][1][6] - built.initial_state[6]) < 0.1
    assert_errors_below(built, samples, 5e-4, 4e-3, 3e-3)


def test_finite_readings_too_large_to_sum_are_refused():
    """Accelerometer readings each finite but whose sum overflows (1e308 on every axis: the
    filter's tick tests its inputs by one sum) raise SignalError naming the magnitude rather
    than leaving the filter's state unchanged and unreported."""
    estimator, context, _, _ = standalone()
    advance(estimator, context, 1)
    estimator.GetInputPort("imu_linear_acceleration").FixValue(context, np.full(3, 1e308))
    context.SetTime(0.5)
    with pytest.raises(SignalError, match=r"too large to sum .*1e\+308"):
        estimator.get_output_port().Eval(context)
