"""Tier 1: the swing-foot PD (drake_hid.tasks.swing_foot)."""

import numpy as np
from pydrake.math import RotationMatrix

from drake_hid.control.hierarchy import make_task
from drake_hid.tasks import SwingFoot, VariableLayout
from drake_hid.tasks.base import ReferenceLayout

SOLES = ("l_sole", "r_sole")


def test_rows_are_sole_acceleration_minus_the_pd_law(plant, make_robot, make_inputs, bind, fd,
                                                     sole_velocity, standing_state,
                                                     perturbed_state):
    """With the left foot in swing at the perturbed state and the standing pose as nominal,
    its 6 rows B y + b equal A_S - a_des for a random qdd: A_S the central difference
    (dt = 1e-6 s) of Drake's sole spatial velocity along (q, v, vdot = qdd) and
    a_des = [kp rotvec(R_nom R^T) - kd omega; a_ref + kp (p_nom + offset - p) + kd (v_ref - v)]
    from Drake's pose, velocity and AngleAxis; to 1e-5. The stance foot's rows are zero and
    active_rows is (6, 0)."""
    robot = make_robot(perturbed_state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = [0.0, 1.0]
    refs[lay.force_share] = [0.0, 1.0]
    offset, velocity, acceleration = [0.03, 0.01, 0.05], [0.1, 0.0, 0.2], [0.5, -0.3, 1.0]
    refs[lay.foot_offset[0]] = offset
    refs[lay.foot_velocity[0]] = velocity
    refs[lay.foot_acceleration[0]] = acceleration
    inputs = make_inputs(robot, refs, nominal_state=standing_state)
    layout = VariableLayout(robot.nv, 2)
    config = SwingFoot(kp=90.0, kd=15.0)
    task = make_task(config, layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (6, 0)
    assert np.all(B[6:] == 0.0) and np.all(b[6:] == 0.0)

    nominal = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(nominal, np.array(standing_state))
    X_nom = plant.GetFrameByName("l_sole").CalcPoseInWorld(nominal)
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(perturbed_state))
    X_WS = plant.GetFrameByName("l_sole").CalcPoseInWorld(context)
    V = sole_velocity(plant, context, "l_sole")
    angle_axis = RotationMatrix(X_nom.rotation().matrix()
                                @ X_WS.rotation().matrix().T).ToAngleAxis()
    a_des = np.r_[
        config.kp * angle_axis.axis() * angle_axis.angle() - config.kd * V[:3],
        np.array(acceleration) + config.kp * (X_nom.translation() + offset - X_WS.translation())
        + config.kd * (np.array(velocity) - V[3:])]
    qdd = np.random.default_rng(41).normal(size=robot.nv)
    y = np.r_[qdd, np.zeros(12)]
    A_S = fd(plant, perturbed_state, lambda c: sole_velocity(plant, c, "l_sole"), vdot=qdd)
    np.testing.assert_allclose((B @ y + b)[:6], A_S - a_des, rtol=0, atol=1e-5)


def test_swing_foot_at_its_reference_at_rest_asks_for_nothing(make_robot, make_inputs, bind,
                                                              standing_state):
    """At the nominal pose, at rest, zero offsets: the swing rows ask for J qdd = -Jdot v = 0
    (b = 0 to 1e-12)."""
    robot = make_robot(standing_state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = [1.0, 0.0]
    inputs = make_inputs(robot, refs)
    task = make_task(SwingFoot(), VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
    _, b, _, _ = bind(task)
    task.write(inputs)
    np.testing.assert_allclose(b, 0.0, atol=1e-12)
