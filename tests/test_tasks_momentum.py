"""Tier 1: the centroidal momentum PD (drake_hid.tasks.momentum)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import Momentum, VariableLayout
from drake_hid.tasks.base import ReferenceLayout


def momentum_about_com(plant, context):
    """[k_G; l] from Drake: CalcSpatialMomentumInWorldAboutPoint at the CoM."""
    h = plant.CalcSpatialMomentumInWorldAboutPoint(
        context, plant.CalcCenterOfMassPositionInWorld(context))
    return np.concatenate([h.rotational(), h.translational()])


def test_rows_are_momentum_rate_minus_the_pd_law(plant, make_robot, make_inputs, bind, fd,
                                                 perturbed_state):
    """For a random qdd, B y + b = d/dt [k_G; l] - mdot_ref, where the momentum rate is the
    central difference (dt = 1e-6 s) of Drake's spatial momentum about the CoM along
    (q, v, vdot = qdd) and mdot_ref = [-D_k k; P m (x_des - x) + D_l (m xd_des - l) + m xdd_des]
    with k, l, x from Drake; to 1e-5 (N m, N)."""
    robot = make_robot(perturbed_state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = 1.0
    refs[lay.force_share] = 0.5
    refs[lay.com_position] = robot.p_WCcm + [0.02, -0.01, 0.03]
    refs[lay.com_velocity] = [0.1, 0.05, -0.02]
    refs[lay.com_acceleration] = [0.3, -0.2, 0.1]
    inputs = make_inputs(robot, refs)
    layout = VariableLayout(robot.nv, 2)
    config = Momentum(position_gain=[20.0, 25.0, 40.0], linear_damping=[8.0, 9.0, 12.0],
                      angular_damping=[6.0, 7.0, 8.0])
    task = make_task(config, layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (6, 0)

    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(perturbed_state))
    m = plant.CalcTotalMass(context)
    x = plant.CalcCenterOfMassPositionInWorld(context)
    k_l = momentum_about_com(plant, context)
    mdot_ref = np.r_[
        -np.array(config.angular_damping) * k_l[:3],
        np.array(config.position_gain) * m * (refs[lay.com_position] - x)
        + np.array(config.linear_damping) * (m * refs[lay.com_velocity] - k_l[3:])
        + m * refs[lay.com_acceleration]]
    qdd = np.random.default_rng(31).normal(size=robot.nv)
    y = np.r_[qdd, np.random.default_rng(32).normal(size=12)]
    rate = fd(plant, perturbed_state, lambda c: momentum_about_com(plant, c), vdot=qdd)
    np.testing.assert_allclose(B @ y + b, rate - mdot_ref, rtol=0, atol=1e-5)
    assert np.all(B[:, robot.nv:] == 0.0)


def test_at_rest_on_target_the_rows_ask_for_no_momentum_change(make_robot, make_inputs, bind,
                                                               standing_state):
    """Standing still with the CoM reference at the CoM and zero reference rates, b = 0 (1e-9):
    the task asks for A_G qdd = 0."""
    robot = make_robot(standing_state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = 1.0
    refs[lay.com_position] = robot.p_WCcm
    task = make_task(Momentum(), VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
    _, b, _, _ = bind(task)
    task.write(make_inputs(robot, refs))
    np.testing.assert_allclose(b, 0.0, atol=1e-9)


def test_bad_gains_raise(make_robot, standing_state):
    """A gain list of the wrong length or a negative gain is a ScenarioError naming the key."""
    robot = make_robot(standing_state)
    layout = VariableLayout(robot.nv, 2)
    with pytest.raises(ScenarioError, match="position_gain"):
        make_task(Momentum(position_gain=[1.0, 2.0]), layout, robot, (True, False), 9.81)
    with pytest.raises(ScenarioError, match="angular_damping"):
        make_task(Momentum(angular_damping=[-1.0, 0, 0]), layout, robot, (True, False), 9.81)
