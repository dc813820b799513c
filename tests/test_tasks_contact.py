"""Tier 1: contact constraints J qdd + Jdot v (+ damping J v) = 0 (drake_hid.tasks.contact)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import HierarchyAssembly, LevelConfig, make_task
from drake_hid.tasks import Contact, SwingFoot, VariableLayout

SOLES = ("l_sole", "r_sole")


@pytest.mark.parametrize("damping", [0.0, 5.0])
def test_rows_are_the_sole_acceleration(plant, make_robot, make_inputs, bind, fd, sole_velocity,
                                        perturbed_state, damping):
    """For a random qdd, each stance foot's rows B y + b equal the sole's spatial acceleration
    d/dt V_WS along (q, v, vdot = qdd), by central differences (dt = 1e-6 s) of Drake's
    CalcSpatialVelocityInWorld, plus damping * V_WS; to 1e-5 (m/s^2, rad/s^2)."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(Contact(damping=damping), layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    qdd = np.random.default_rng(17).normal(size=robot.nv)
    y = np.r_[qdd, np.random.default_rng(18).normal(size=12)]
    rows = B @ y + b
    for i, name in enumerate(SOLES):
        acceleration = fd(plant, perturbed_state,
                          lambda context: sole_velocity(plant, context, name), vdot=qdd)
        context = plant.CreateDefaultContext()
        plant.SetPositionsAndVelocities(context, np.array(perturbed_state))
        V = sole_velocity(plant, context, name)
        np.testing.assert_allclose(rows[6 * i:6 * i + 6], acceleration + damping * V,
                                   rtol=0, atol=1e-5)
    # Wrenches do not enter the contact rows.
    assert np.all(B[:, robot.nv:] == 0.0)


def test_contact_switch_moves_rows_from_contact_to_swing(make_robot, make_inputs, bind,
                                                         perturbed_state):
    """A foot whose contact flag is 0 loses its 6 contact rows (left zero, exactly) and gains 6
    swing rows; active_rows reports (12, 0) / (6, 0) / (0, 0) for the contact task and
    (0, 0) / (6, 0) / (12, 0) for the swing task, and a level holding both always reports
    12 equality rows."""
    robot = make_robot(perturbed_state)
    layout = VariableLayout(robot.nv, 2)
    level = HierarchyAssembly([LevelConfig("feet", [Contact(), SwingFoot()])], layout, robot,
                              (True, False)).levels[0]
    contact_task, swing_task = level.tasks
    for flags, contact_rows in [((1, 1), 12), ((0, 1), 6), ((1, 0), 6), ((0, 0), 0)]:
        inputs = make_inputs(robot)
        inputs.references.contact[:] = flags
        inputs.update_contacts()
        contact_task.write(inputs)
        swing_task.write(inputs)
        assert contact_task.active_rows(inputs.in_contact) == (contact_rows, 0)
        assert swing_task.active_rows(inputs.in_contact) == (12 - contact_rows, 0)
        assert level.active_rows(inputs.in_contact) == (12, 0)
        for i in range(2):
            contact_block = contact_task.B[6 * i:6 * i + 6]
            swing_block = swing_task.B[6 * i:6 * i + 6]
            if flags[i]:
                assert np.any(contact_block != 0) and np.all(swing_block == 0)
            else:
                assert np.all(contact_block == 0) and np.any(swing_block != 0)
