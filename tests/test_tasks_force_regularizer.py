"""Tier 1: the contact-force regulariser (drake_hid.tasks.force_regularizer)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.tasks import ForceRegularizer, VariableLayout

G = 9.81


def targets(plant, make_robot, make_inputs, bind, state, contact, shares, torque_weight=1.0):
    robot = make_robot(state)
    inputs = make_inputs(robot)
    inputs.references.contact[:] = contact
    inputs.references.force_share[:] = shares
    inputs.update_contacts()
    layout = VariableLayout(robot.nv, 2)
    config = ForceRegularizer(torque_weight=torque_weight, weight=1e-2)
    task = make_task(config, layout, robot, (True, False), G)
    B, b, _, _ = bind(task)
    task.write(inputs)
    # B is diagonal on each stance foot's wrench; the target is the wrench with B y + b = 0.
    wrenches = np.zeros((2, 6))
    for i in range(2):
        rows, cols = slice(6 * i, 6 * i + 6), layout.wrench(i)
        block = B[rows, cols]
        assert np.all(B[rows, :robot.nv] == 0.0)
        if contact[i]:
            np.testing.assert_allclose(
                block, 1e-2 * np.diag([torque_weight] * 3 + [1.0] * 3), rtol=1e-15)
            wrenches[i] = -b[rows] / np.diag(block)
        else:
            assert np.all(B[rows] == 0.0) and np.all(b[rows] == 0.0)
    return task.active_rows(inputs.in_contact), wrenches, plant.CalcTotalMass(
        plant.CreateDefaultContext())


@pytest.mark.parametrize("contact, shares, expected", [
    ((1, 1), (0.5, 0.5), (0.5, 0.5)),
    ((1, 1), (0.7, 0.3), (0.7, 0.3)),
    ((1, 1), (1.0, 3.0), (0.25, 0.75)),
    ((1, 0), (0.5, 0.5), (1.0, 0.0)),
    ((0, 1), (0.2, 0.4), (0.0, 1.0)),
])
def test_targets_sum_to_the_weight_and_follow_the_shares(plant, make_robot, make_inputs, bind,
                                                         standing_state, contact, shares,
                                                         expected):
    """Each stance foot's target is a vertical force share_i m g (shares normalised over the
    stance feet; m from plant.CalcTotalMass) and no torque; the targets sum to m g; swing feet
    get no rows (active_rows 6 per stance foot). Tolerance 1e-9 N."""
    rows, wrenches, mass = targets(plant, make_robot, make_inputs, bind, standing_state,
                                   contact, shares)
    assert rows == (6 * sum(contact), 0)
    np.testing.assert_allclose(wrenches[:, :5], 0.0, atol=1e-12)
    np.testing.assert_allclose(wrenches[:, 5], np.array(expected) * mass * G, rtol=0, atol=1e-9)
    assert abs(wrenches[:, 5].sum() - mass * G) < 1e-9


def test_stance_foot_with_zero_share_is_unloaded(plant, make_robot, make_inputs, bind,
                                                 standing_state):
    """A stance foot whose share is 0 (before lift-off) has a zero target (1e-12) while the
    other carries m g (1e-9 N); torque_weight scales only the torque rows."""
    rows, wrenches, mass = targets(plant, make_robot, make_inputs, bind, standing_state,
                                   (1, 1), (0.0, 1.0), torque_weight=3.0)
    assert rows == (12, 0)
    np.testing.assert_allclose(wrenches[0], 0.0, atol=1e-12)
    assert abs(wrenches[1, 5] - mass * G) < 1e-9
