"""Tier 1: the tanh barrier on joint accelerations (drake_hid.tasks.joint_acceleration_limits)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import JointAccelerationLimits, VariableLayout


def build(robot, make_inputs, bind, config):
    layout = VariableLayout(robot.nv, 2)
    task = make_task(config, layout, robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(make_inputs(robot))
    return layout, task, A, a


def bounds(plant, q_joints, gain, padding):
    """The REFERENCE formula: qdd in [-g tanh(q - q_min'), -g tanh(q - q_max')]."""
    lower = plant.GetPositionLowerLimits()[7:] + padding
    upper = plant.GetPositionUpperLimits()[7:] - padding
    return -gain * np.tanh(q_joints - lower), -gain * np.tanh(q_joints - upper)


@pytest.mark.parametrize("gain, padding", [(50.0, 0.02), (20.0, 0.0)])
def test_bounds_follow_the_tanh_formula(plant, make_robot, make_inputs, bind, perturbed_state,
                                        gain, padding):
    """Rows A y + a equal [(qdd - ub) / g; (lb - qdd) / g] with lb, ub the tanh bounds computed
    from the plant's joint limits (documented scale 1/gain), to 1e-12; a qdd just inside both
    bounds satisfies every row, one 1e-6 beyond a bound violates exactly that row."""
    robot = make_robot(perturbed_state)
    layout, task, A, a = build(robot, make_inputs, bind,
                               JointAccelerationLimits(gain=gain, padding_rad=padding))
    assert task.active_rows(None) == (0, 28)
    q_joints = np.array(perturbed_state[7:21])
    lb, ub = bounds(plant, q_joints, gain, padding)
    assert np.all(lb < ub)
    rng = np.random.default_rng(29)
    qdd_joints = lb + rng.uniform(0, 1, 14) * (ub - lb)
    y = np.zeros(layout.num_variables)
    y[6:20] = qdd_joints
    y[:6] = rng.normal(size=6) * 100  # the base is not limited
    rows = A @ y + a
    np.testing.assert_allclose(rows, np.r_[(qdd_joints - ub) / gain, (lb - qdd_joints) / gain],
                               rtol=0, atol=1e-12)
    assert np.all(rows <= 0)
    for j in (0, 9):
        for beyond, row in ((ub[j] + 1e-6, j), (lb[j] - 1e-6, 14 + j)):
            y[6 + j] = beyond
            rows = A @ y + a
            assert rows[row] > 0 and np.sum(rows > 0) == 1
        y[6 + j] = qdd_joints[j]


def test_joint_at_padded_limit_may_not_accelerate_further(plant, make_robot, make_inputs, bind,
                                                          standing_state):
    """With the left knee at its padded upper limit and the right knee at its padded lower limit,
    qdd = 0 is allowed (|row| <= 1e-15), 1e-3 rad/s^2 further towards the limit is not, and
    accelerating away from the limit (up to about the gain) is."""
    padding = 0.02
    q_upper = plant.GetPositionUpperLimits()
    q_lower = plant.GetPositionLowerLimits()
    left_knee = plant.GetJointByName("L_KFE")
    right_knee = plant.GetJointByName("R_KFE")
    state = np.array(standing_state)
    state[left_knee.position_start()] = q_upper[left_knee.position_start()] - padding
    state[right_knee.position_start()] = q_lower[right_knee.position_start()] + padding
    robot = make_robot(state)
    layout, task, A, a = build(robot, make_inputs, bind,
                               JointAccelerationLimits(padding_rad=padding))
    n = 14
    jl = list(robot.actuated_v).index(left_knee.velocity_start())
    jr = list(robot.actuated_v).index(right_knee.velocity_start())
    y = np.zeros(layout.num_variables)
    rows = A @ y + a
    assert abs(rows[jl]) <= 1e-15 and abs(rows[n + jr]) <= 1e-15
    assert np.all(rows <= 1e-15)
    y[left_knee.velocity_start()] = 1e-3
    assert (A @ y + a)[jl] > 0
    y[left_knee.velocity_start()] = -40.0
    y[right_knee.velocity_start()] = 40.0
    assert np.all(A @ y + a <= 0)
    y[right_knee.velocity_start()] = -1e-3
    assert (A @ y + a)[n + jr] > 0


def test_bad_config_raises(make_robot, standing_state):
    """gain <= 0 or padding_rad < 0 is a ScenarioError naming both keys."""
    robot = make_robot(standing_state)
    for config in (JointAccelerationLimits(gain=0.0), JointAccelerationLimits(padding_rad=-0.1)):
        with pytest.raises(ScenarioError, match="padding_rad"):
            make_task(config, VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
