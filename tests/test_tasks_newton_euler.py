"""Tier 1: the Newton-Euler rows of the floating base (drake_hid.tasks.newton_euler)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.tasks import NewtonEuler, VariableLayout


@pytest.mark.parametrize("contact", [(1.0, 1.0), (0.0, 1.0), (1.0, 0.0)])
def test_rows_are_the_unactuated_rows_of_the_equations_of_motion(
        plant, make_robot, make_inputs, bind, inverse_dynamics, perturbed_state, contact):
    """For random y = [qdd; lambda], B y + b equals the first six rows of
    M qdd + h - Jc^T lambda from plant.CalcInverseDynamics (gravity and the stance feet's wrenches
    applied as forces on the sole bodies; swing feet's wrenches ignored), to 1e-8 (N, N m)."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    inputs.references.contact[:] = contact
    inputs.update_contacts()
    layout = VariableLayout(robot.nv, 2)
    task = make_task(NewtonEuler(), layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (6, 0)
    rng = np.random.default_rng(7)
    for _ in range(3):
        y = rng.normal(size=layout.num_variables) * np.r_[np.ones(robot.nv), 100 * np.ones(12)]
        wrenches = [y[layout.wrench(i)] if contact[i] else None for i in range(2)]
        expected = inverse_dynamics(plant, perturbed_state, y[:robot.nv], wrenches)[:6]
        np.testing.assert_allclose(B @ y + b, expected, rtol=0, atol=1e-8)


def test_weight_scales_the_rows(make_robot, make_inputs, bind, perturbed_state):
    """With weight w the rows are w times the unweighted rows (1e-12 relative)."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    rows = []
    for weight in (1.0, 1000.0):
        task = make_task(NewtonEuler(weight=weight), layout, robot, (True, False), 9.81)
        B, b, _, _ = bind(task)
        task.write(inputs)
        rows.append((B.copy(), b.copy()))
    np.testing.assert_allclose(rows[1][0], 1000.0 * rows[0][0], rtol=1e-12)
    np.testing.assert_allclose(rows[1][1], 1000.0 * rows[0][1], rtol=1e-12)


def test_static_standing_needs_the_weight_on_the_feet(make_robot, make_inputs, bind,
                                                     standing_state):
    """Standing still (qdd = 0), the rows vanish only if the feet carry the weight: with
    lambda = 0 the vertical row is -m g (the base must be held up), to 1e-9 N."""
    robot = make_robot(standing_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(NewtonEuler(), layout, robot, (True, False), 9.81)
    B, b, _, _ = bind(task)
    task.write(inputs)
    # Row 5 is the vertical force on the base: h_5 = -(tau_g)_5 = m g.
    assert abs(b[5] - robot.mass * 9.81) < 1e-9
