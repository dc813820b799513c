"""Tier 1: torque limits on the substituted torques (drake_hid.tasks.torque_limits)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import TorqueLimits, VariableLayout


def actuated(plant, generalized):
    return np.array([generalized[plant.get_joint_actuator(i).joint().velocity_start()]
                     for i in plant.GetJointActuatorIndices()])


def limits(plant):
    return np.array([plant.get_joint_actuator(i).effort_limit()
                     for i in plant.GetJointActuatorIndices()])


@pytest.mark.parametrize("fraction", [1.0, 0.5])
def test_rows_are_nonpositive_exactly_when_torques_are_within_limits(
        plant, make_robot, make_inputs, bind, inverse_dynamics, perturbed_state, fraction):
    """A y + a equals [(tau - t) / t; (-tau - t) / t] with t = f tau_max (rows of unit scale, as
    documented) and tau the actuated rows of plant.CalcInverseDynamics (gravity, both feet's
    wrenches on the sole bodies), to 1e-10; so a row is <= 0 exactly when its torque is within
    the (scaled) limit, for y that put some torques inside and some outside."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(TorqueLimits(fraction=fraction), layout, robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (0, 28)
    tau_max = fraction * limits(plant)
    rng = np.random.default_rng(13)
    inside = outside = 0
    for scale in (1.0, 30.0, 100.0):
        y = rng.normal(size=layout.num_variables) * scale
        tau = actuated(plant, inverse_dynamics(
            plant, perturbed_state, y[:robot.nv], [y[layout.wrench(0)], y[layout.wrench(1)]]))
        rows = A @ y + a
        np.testing.assert_allclose(rows, np.r_[(tau - tau_max) / tau_max, (-tau - tau_max) / tau_max],
                                   rtol=0, atol=1e-10)
        within = np.abs(tau) <= tau_max
        np.testing.assert_array_equal((rows[:14] <= 0) & (rows[14:] <= 0), within)
        inside += within.sum()
        outside += (~within).sum()
    assert inside > 0 and outside > 0


def test_swing_foot_wrench_does_not_enter(plant, make_robot, make_inputs, bind, perturbed_state):
    """With the right foot out of contact, its wrench columns are zero (exactly)."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    inputs.references.contact[:] = (1.0, 0.0)
    inputs.update_contacts()
    layout = VariableLayout(robot.nv, 2)
    task = make_task(TorqueLimits(), layout, robot, (True, False), 9.81)
    _, _, A, _ = bind(task)
    task.write(inputs)
    assert np.all(A[:, layout.wrench(1)] == 0.0)
    assert np.any(A[:, layout.wrench(0)] != 0.0)


@pytest.mark.parametrize("fraction", [0.0, 1.5, -0.2])
def test_bad_fraction_raises(make_robot, standing_state, fraction):
    """A fraction outside (0, 1] is a ScenarioError naming `fraction`."""
    robot = make_robot(standing_state)
    with pytest.raises(ScenarioError, match="fraction"):
        make_task(TorqueLimits(fraction=fraction), VariableLayout(robot.nv, 2), robot,
                  (True, False), 9.81)
