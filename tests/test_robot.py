"""Tier 1: drake_hid.robot.quantities.RobotQuantities against Drake's own calls and finite differences."""

import numpy as np
import pytest
from pydrake.math import RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, MultibodyForces

from drake_hid.errors import ModelError, SignalError
from drake_hid.robot.model import add_described_robot, robot_description
from drake_hid.robot.quantities import RobotQuantities, skew
from drake_hid.sim.scenario import RobotConfig

STATES = ["standing_state", "perturbed_state"]


def drake_context(plant, state):
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(state))
    return context


def inverse_dynamics_with_gravity(plant, context, vdot):
    """M vdot + C v - tau_g from plant.CalcInverseDynamics (gravity through the force elements)."""
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vdot, forces)


def rotation_vector(R):
    """Axis * angle of a rotation matrix (Drake's AngleAxis, independent of the tasks' helper)."""
    angle_axis = RotationMatrix(R).ToAngleAxis()
    return angle_axis.axis() * angle_axis.angle()


@pytest.mark.parametrize("state_name", STATES)
def test_mass_matrix_and_bias_match_inverse_dynamics(plant, make_robot, state_name, request):
    """M vdot + h equals CalcInverseDynamics (gravity from CalcForceElementsContribution) for
    vdot = 0, each unit vdot and a random vdot, to 1e-9 relative to the largest entry of M."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)
    context = drake_context(plant, state)
    nv = plant.num_velocities()
    scale = np.max(np.abs(robot.M))
    bias = inverse_dynamics_with_gravity(plant, context, np.zeros(nv))
    np.testing.assert_allclose(robot.h, bias, rtol=0, atol=1e-9 * scale)
    for i in range(nv):
        column = inverse_dynamics_with_gravity(plant, context, np.eye(nv)[i]) - bias
        np.testing.assert_allclose(robot.M[:, i], column, rtol=0, atol=1e-9 * scale)
    vdot = np.random.default_rng(3).normal(size=nv)
    np.testing.assert_allclose(robot.M @ vdot + robot.h,
                               inverse_dynamics_with_gravity(plant, context, vdot),
                               rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(robot.M, robot.M.T, rtol=0, atol=1e-12 * scale)


def test_gravity_from_the_mass_matrix_only_where_it_holds(plant, perturbed_state):
    """h takes tau_g = M[3:6]' g (no second inverse-dynamics pass) on the robot, and Drake's
    CalcGravityGeneralizedForces on a plant where gravity is off for the robot (there M[3:6]'
    g is not tau_g); both give h = CalcInverseDynamics at vdot = 0 to 1e-9 of M's size."""
    robot = RobotQuantities(plant, ("l_sole", "r_sole"))
    assert robot.gravity_from_mass_matrix
    weightless = MultibodyPlant(0.0)
    config = RobotConfig()
    instance = add_described_robot(weightless, robot_description(config),
                                   weld_torso=config.weld_torso)
    weightless.gravity_field().set_enabled(instance, False)
    weightless.Finalize()
    other = RobotQuantities(weightless, ("l_sole", "r_sole"))
    assert not other.gravity_from_mass_matrix
    for quantities, model in ((robot, plant), (other, weightless)):
        quantities.update(np.array(perturbed_state))
        bias = inverse_dynamics_with_gravity(model, drake_context(model, perturbed_state),
                                             np.zeros(model.num_velocities()))
        np.testing.assert_allclose(quantities.h, bias, rtol=0,
                                   atol=1e-9 * np.abs(quantities.M).max())


@pytest.mark.parametrize("state_name", STATES)
def test_foot_jacobians_match_finite_differences_of_sole_pose(plant, make_robot, state_along,
                                                              state_name, request):
    """Each sole's J v equals the central difference (dt = 1e-6 s) of its pose along
    qdot = N(q) v: angular rows from the rotation vector of R(t + dt) R(t - dt)^T / (2 dt),
    linear rows from the position; to 1e-6 m/s (rad/s). Pose and V_WS are Drake's, to 1e-12."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)
    rng = np.random.default_rng(5)
    context = drake_context(plant, state)
    nq = plant.num_positions()
    for name, foot in zip(robot.foot_names, robot.feet):
        frame = plant.GetFrameByName(name)
        X_WS = frame.CalcPoseInWorld(context)
        np.testing.assert_allclose(foot.p_WS, X_WS.translation(), atol=1e-12)
        np.testing.assert_allclose(foot.R_WS, X_WS.rotation().matrix(), atol=1e-12)
        # The state's own v and a random one, so that every column of J is exercised.
        for v in [np.array(state[nq:]), rng.normal(size=plant.num_velocities())]:
            dt = 1e-6
            poses = []
            for sign in (1.0, -1.0):
                q_t, _ = state_along(plant, np.array(state[:nq]), v, sign * dt)
                c = plant.CreateDefaultContext()
                plant.SetPositions(c, q_t)
                poses.append(frame.CalcPoseInWorld(c))
            omega = rotation_vector(
                poses[0].rotation().matrix() @ poses[1].rotation().matrix().T) / (2 * dt)
            velocity = (poses[0].translation() - poses[1].translation()) / (2 * dt)
            np.testing.assert_allclose(foot.J @ v, np.concatenate([omega, velocity]),
                                       rtol=0, atol=1e-6)
        np.testing.assert_allclose(foot.V_WS, foot.J @ robot.v, atol=1e-12)


@pytest.mark.parametrize("state_name", STATES)
def test_foot_bias_acceleration_matches_finite_differences(plant, make_robot, fd, state_name,
                                                           request):
    """Jdot v equals d/dt (J(q(t)) v) at vdot = 0, central differences over q(t +- 1e-6 s) with
    v fixed, to 1e-5 (m/s^2, rad/s^2)."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)
    v = np.array(state[plant.num_positions():])
    world = plant.world_frame()
    for name, foot in zip(robot.foot_names, robot.feet):
        frame = plant.GetFrameByName(name)

        def jacobian_times_v(context):
            return plant.CalcJacobianSpatialVelocity(
                context, JacobianWrtVariable.kV, frame, np.zeros(3), world, world) @ v

        np.testing.assert_allclose(foot.Jdot_v, fd(plant, state, jacobian_times_v),
                                   rtol=0, atol=1e-5)


@pytest.mark.parametrize("state_name", STATES)
def test_center_of_mass_and_its_velocity(plant, make_robot, state_name, request):
    """p_WCcm and v_WCcm equal CalcCenterOfMassPositionInWorld and
    CalcCenterOfMassTranslationalVelocityInWorld to 1e-12 m (m/s); the mass is the plant's total
    mass to 1e-12 kg."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)
    context = drake_context(plant, state)
    np.testing.assert_allclose(robot.p_WCcm, plant.CalcCenterOfMassPositionInWorld(context),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        robot.v_WCcm, plant.CalcCenterOfMassTranslationalVelocityInWorld(context),
        rtol=0, atol=1e-12)
    assert abs(robot.mass - plant.CalcTotalMass(context)) < 1e-12


@pytest.mark.parametrize("state_name", STATES)
def test_centroidal_momentum_matches_drake(plant, make_robot, state_name, request):
    """A_G v equals CalcSpatialMomentumInWorldAboutPoint(p_WCcm) (rotational first) to 1e-10
    (N m s, N s), for the state's v and for a random v; the linear rows of A_G / m equal
    CalcJacobianCenterOfMassTranslationalVelocity to 1e-12."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)
    context = drake_context(plant, state)
    p_WCcm = plant.CalcCenterOfMassPositionInWorld(context)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(context, p_WCcm)
    np.testing.assert_allclose(
        robot.momentum, np.concatenate([momentum.rotational(), momentum.translational()]),
        rtol=0, atol=1e-10)
    v = np.random.default_rng(11).normal(size=plant.num_velocities())
    plant.SetVelocities(context, v)
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(context, p_WCcm)
    np.testing.assert_allclose(
        robot.A_G @ v, np.concatenate([momentum.rotational(), momentum.translational()]),
        rtol=0, atol=1e-10)
    world = plant.world_frame()
    J_com = plant.CalcJacobianCenterOfMassTranslationalVelocity(
        context, JacobianWrtVariable.kV, world, world)
    np.testing.assert_allclose(robot.A_G[3:6] / robot.mass, J_com, rtol=0, atol=1e-12)


@pytest.mark.parametrize("state_name", STATES)
def test_centroidal_momentum_bias_matches_finite_differences(plant, make_robot, fd, state_name,
                                                             request):
    """Adot_G v equals d/dt (A_G(q(t)) v) at vdot = 0: the central difference (dt = 1e-6 s) of
    Drake's spatial momentum about the moving CoM, to 1e-5 (N m, N). Its linear rows equal
    m * CalcBiasCenterOfMassTranslationalAcceleration to 1e-9 N."""
    state = request.getfixturevalue(state_name)
    robot = make_robot(state)

    def momentum_about_com(context):
        h = plant.CalcSpatialMomentumInWorldAboutPoint(
            context, plant.CalcCenterOfMassPositionInWorld(context))
        return np.concatenate([h.rotational(), h.translational()])

    np.testing.assert_allclose(robot.Adot_G_v, fd(plant, state, momentum_about_com),
                               rtol=0, atol=1e-5)
    context = drake_context(plant, state)
    world = plant.world_frame()
    bias_com = plant.CalcBiasCenterOfMassTranslationalAcceleration(
        context, JacobianWrtVariable.kV, world, world)
    np.testing.assert_allclose(robot.Adot_G_v[3:6], robot.mass * bias_com, rtol=0, atol=1e-9)


def test_centroidal_momentum_matches_pinocchio(plant, make_robot, perturbed_state):
    """Pinocchio's computeCentroidalMap (URDF with the torso joints locked at 0), applied to the
    same motion, gives Drake's A_G v to 1e-9: an independent rigid-body library on the same URDF."""
    pin = pytest.importorskip("pinocchio")
    from drake_hid.robot import model

    full = pin.buildModelFromUrdf(str(model.model_path("lower_body")), pin.JointModelFreeFlyer())
    locked = [full.getJointId(name) for name in model.TORSO_JOINTS]
    reduced = pin.buildReducedModel(full, locked, pin.neutral(full))
    data = reduced.createData()
    robot = make_robot(perturbed_state)
    # Pinocchio: q = [p_WB; quaternion x y z w; joints], v = [v_B in B; omega_B in B; joints].
    q_pin = np.zeros(reduced.nq)
    v_pin = np.zeros(reduced.nv)
    q_pin[0:3] = robot.p_WB
    w, x, y, z = robot.q[0:4]
    q_pin[3:7] = [x, y, z, w]
    R_BW = robot.R_WB.T
    omega_W, v_WBo_W = robot.v[0:3], robot.v[3:6]
    v_pin[0:3] = R_BW @ v_WBo_W
    v_pin[3:6] = R_BW @ omega_W
    for name, qi, vi in zip(robot.actuator_names, robot.actuated_q, robot.actuated_v):
        joint = reduced.joints[reduced.getJointId(name)]
        q_pin[joint.idx_q] = robot.q[qi]
        v_pin[joint.idx_v] = robot.v[vi]
    A_pin = pin.computeCentroidalMap(reduced, data, q_pin)
    h_pin = A_pin @ v_pin  # [linear; angular], in World, about the CoM.
    np.testing.assert_allclose(data.com[0], robot.p_WCcm, rtol=0, atol=1e-9)
    np.testing.assert_allclose(robot.momentum, np.concatenate([h_pin[3:6], h_pin[0:3]]),
                               rtol=0, atol=1e-9)


def test_actuated_torques_are_the_substituted_torques(plant, make_robot, perturbed_state):
    """actuated_torques(y, Jc^T) equals the actuated rows of M qdd + h - Jc^T lambda built by
    hand from the robot's own matrices (1e-12 relative), in actuator order."""
    robot = make_robot(perturbed_state)
    rng = np.random.default_rng(2)
    nv = robot.nv
    y = rng.normal(size=nv + 12)
    Jc_T = np.hstack([foot.J.T for foot in robot.feet])
    full = robot.M @ y[:nv] + robot.h - Jc_T @ y[nv:]
    expected = np.array([full[plant.get_joint_actuator(index).joint().velocity_start()]
                         for index in plant.GetJointActuatorIndices()])
    np.testing.assert_allclose(robot.actuated_torques(y, Jc_T), expected, rtol=1e-12, atol=1e-9)


def test_limits_and_indices_follow_the_actuators(plant, make_robot, standing_state):
    """Torque limits, position limits and q/v indices equal the plant's actuators' joints exactly."""
    robot = make_robot(standing_state)
    for k, index in enumerate(plant.GetJointActuatorIndices()):
        actuator = plant.get_joint_actuator(index)
        joint = actuator.joint()
        assert robot.actuated_q[k] == joint.position_start()
        assert robot.actuated_v[k] == joint.velocity_start()
        assert robot.torque_limits[k] == actuator.effort_limit()
        assert robot.position_lower[k] == joint.position_lower_limits()[0]
        assert robot.position_upper[k] == joint.position_upper_limits()[0]
    assert len(robot.actuated_v) == 14 and robot.nv == 20 and robot.nq == 21


def test_bad_states_and_models_raise(plant, standing_state):
    """A non-finite or wrongly sized state raises SignalError; an unfinalized plant, a missing
    sole frame or base body raises ModelError."""
    from pydrake.multibody.plant import MultibodyPlant

    robot = RobotQuantities(plant, ("l_sole", "r_sole"))
    bad = np.array(standing_state)
    bad[8] = np.nan
    with pytest.raises(SignalError):
        robot.update(bad)
    with pytest.raises(SignalError):
        robot.update(np.zeros(plant.num_positions()))
    with pytest.raises(ModelError):
        RobotQuantities(MultibodyPlant(0.0), ("l_sole", "r_sole"))
    with pytest.raises(ModelError, match="no_such_sole"):
        RobotQuantities(plant, foot_frames=("l_sole", "no_such_sole"))
    with pytest.raises(ModelError, match="l_foot"):
        RobotQuantities(plant, ("l_sole", "r_sole"), base_body="l_foot")


def test_skew_is_the_cross_product():
    """skew(r) p equals np.cross(r, p) to 1e-15."""
    rng = np.random.default_rng(0)
    r, p = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(skew(r) @ p, np.cross(r, p), atol=1e-15)
