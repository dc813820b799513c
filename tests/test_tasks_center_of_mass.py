"""Tier 1: the CoM PD (drake_hid.tasks.center_of_mass)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import CenterOfMass, VariableLayout
from drake_hid.tasks.base import ReferenceLayout


def test_rows_are_com_acceleration_minus_the_pd_law(plant, make_robot, make_inputs, bind, fd,
                                                    perturbed_state):
    """For a random qdd, B y + b = xdd - (xdd_des + Kp (x_des - x) + Kd (xd_des - xd)), where xdd
    is the central difference (dt = 1e-6 s) of Drake's CalcCenterOfMassTranslationalVelocityInWorld
    along (q, v, vdot = qdd) and x, xd are Drake's; to 1e-6 m/s^2."""
    robot = make_robot(perturbed_state)
    lay = ReferenceLayout(2)
    refs = np.zeros(lay.size)
    refs[lay.contact] = 1.0
    refs[lay.com_position] = robot.p_WCcm + [-0.01, 0.02, -0.03]
    refs[lay.com_velocity] = [0.05, -0.1, 0.02]
    refs[lay.com_acceleration] = [-0.4, 0.1, 0.2]
    inputs = make_inputs(robot, refs)
    layout = VariableLayout(robot.nv, 2)
    config = CenterOfMass(kp=[30.0, 40.0, 50.0], kd=[10.0, 11.0, 12.0])
    task = make_task(config, layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (3, 0)

    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, np.array(perturbed_state))
    x = plant.CalcCenterOfMassPositionInWorld(context)
    xd = plant.CalcCenterOfMassTranslationalVelocityInWorld(context)
    desired = (refs[lay.com_acceleration] + np.array(config.kp) * (refs[lay.com_position] - x)
               + np.array(config.kd) * (refs[lay.com_velocity] - xd))
    qdd = np.random.default_rng(37).normal(size=robot.nv)
    y = np.r_[qdd, np.random.default_rng(38).normal(size=12)]
    xdd = fd(plant, perturbed_state,
             lambda c: plant.CalcCenterOfMassTranslationalVelocityInWorld(c), vdot=qdd)
    np.testing.assert_allclose(B @ y + b, xdd - desired, rtol=0, atol=1e-6)
    assert np.all(B[:, robot.nv:] == 0.0)


def test_scalar_gain_is_broadcast(make_robot, standing_state):
    """A scalar gain applies to all three axes; a negative one is a ScenarioError naming kd."""
    robot = make_robot(standing_state)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(CenterOfMass(kp=[25.0], kd=[5.0]), layout, robot, (True, False), 9.81)
    np.testing.assert_array_equal(task.kp, [25.0] * 3)
    with pytest.raises(ScenarioError, match="kd"):
        make_task(CenterOfMass(kd=[-1.0]), layout, robot, (True, False), 9.81)
