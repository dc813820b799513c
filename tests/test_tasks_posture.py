"""Tier 1: the posture PD on joints and floating base (drake_hid.tasks.posture)."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from drake_hid.control.hierarchy import make_task
from drake_hid.tasks import Posture, VariableLayout

CONFIG = Posture(joint_kp=50.0, joint_kd=14.0, base_kp=40.0, base_kd=10.0)


def desired_qdd(robot, make_inputs, bind, state, nominal_state):
    """The qdd the rows ask for: B y + b = 0 with B = [I on the joints and base] gives qdd = -b."""
    robot.update(np.array(state))
    inputs = make_inputs(robot, nominal_state=nominal_state)
    task = make_task(CONFIG, VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    n = len(robot.actuated_v)
    assert task.active_rows(inputs.in_contact) == (n + 6, 0)
    # B selects each joint's qdd, then the base's [omega_dot; a] (exactly, weight 1).
    expected_B = np.zeros((n + 6, robot.nv + 12))
    expected_B[np.arange(n), robot.actuated_v] = 1.0
    expected_B[n + np.arange(6), np.arange(6)] = 1.0
    np.testing.assert_array_equal(B, expected_B)
    qdd = np.zeros(robot.nv)
    qdd[robot.actuated_v] = -b[:n]
    qdd[:6] = -b[n:]
    return qdd


def test_zero_at_the_nominal_pose(make_robot, make_inputs, bind, standing_state):
    """At the nominal pose with zero velocity, b = 0 (1e-12): no acceleration asked."""
    robot = make_robot(standing_state)
    qdd = desired_qdd(robot, make_inputs, bind, standing_state, standing_state)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-12)


def test_perturbed_joint_is_pulled_back(plant, make_robot, make_inputs, bind, standing_state):
    """A knee 0.1 rad past nominal, moving at +0.5 rad/s, gets qdd = -kp 0.1 - kd 0.5 (1e-12),
    and every other coordinate zero (1e-12)."""
    knee = plant.GetJointByName("L_KFE")
    state = np.array(standing_state)
    state[knee.position_start()] += 0.1
    state[plant.num_positions() + knee.velocity_start()] = 0.5
    robot = make_robot(standing_state)
    qdd = desired_qdd(robot, make_inputs, bind, state, standing_state)
    expected = np.zeros(robot.nv)
    expected[knee.velocity_start()] = -CONFIG.joint_kp * 0.1 - CONFIG.joint_kd * 0.5
    np.testing.assert_allclose(qdd, expected, atol=1e-12)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_perturbed_base_orientation_is_pulled_back(plant, make_robot, make_inputs, bind,
                                                   standing_state, axis):
    """A pelvis rotated by +0.05 rad about World axis e (and spinning at +0.3 rad/s about it)
    gets an angular acceleration -(kp 0.05 + kd 0.3) e (1e-9); a pelvis shifted by +0.02 m
    along e gets a linear acceleration -kp 0.02 e (1e-12)."""
    e = np.eye(3)[axis]
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(standing_state))
    pelvis = plant.GetBodyByName("pelvis")
    X_WB = pelvis.EvalPoseInWorld(context)
    rotation = RotationMatrix.MakeXRotation(0.05) if axis == 0 else (
        RotationMatrix.MakeYRotation(0.05) if axis == 1 else RotationMatrix.MakeZRotation(0.05))
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(rotation @ X_WB.rotation(),
                                                          X_WB.translation()))
    state = plant.GetPositionsAndVelocities(context).copy()
    state[plant.num_positions() + axis] = 0.3
    robot = make_robot(standing_state)
    qdd = desired_qdd(robot, make_inputs, bind, state, standing_state)
    expected = np.zeros(robot.nv)
    expected[:3] = -(CONFIG.base_kp * 0.05 + CONFIG.base_kd * 0.3) * e
    np.testing.assert_allclose(qdd, expected, atol=1e-9)

    plant.SetPositionsAndVelocities(context, np.array(standing_state))
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(X_WB.rotation(),
                                                          X_WB.translation() + 0.02 * e))
    state = plant.GetPositionsAndVelocities(context).copy()
    qdd = desired_qdd(robot, make_inputs, bind, state, standing_state)
    expected = np.zeros(robot.nv)
    expected[3:6] = -CONFIG.base_kp * 0.02 * e
    np.testing.assert_allclose(qdd, expected, atol=1e-12)


def test_large_base_rotation_uses_the_rotation_vector(plant, make_robot, make_inputs, bind,
                                                      standing_state):
    """For a 2.5 rad pelvis rotation about a tilted axis the angular row is -kp * (axis * angle)
    of R_nom R^T from Drake's AngleAxis, to 1e-9: the error is the full rotation vector."""
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(standing_state))
    pelvis = plant.GetBodyByName("pelvis")
    X_WB = pelvis.EvalPoseInWorld(context)
    from pydrake.common.eigen_geometry import AngleAxis
    rotation = RotationMatrix(AngleAxis(2.5, axis))
    plant.SetFreeBodyPose(context, pelvis, RigidTransform(rotation @ X_WB.rotation(),
                                                          X_WB.translation()))
    state = plant.GetPositionsAndVelocities(context).copy()
    robot = make_robot(standing_state)
    qdd = desired_qdd(robot, make_inputs, bind, state, standing_state)
    np.testing.assert_allclose(qdd[:3], -CONFIG.base_kp * 2.5 * axis, atol=1e-9)
