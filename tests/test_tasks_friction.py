"""Tier 1: friction pyramids at the soles (drake_hid.tasks.friction)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import Friction, VariableLayout


@pytest.mark.parametrize("inner", [False, True])
def test_rows_sign_forces_inside_and_outside_the_pyramid(make_robot, make_inputs, bind,
                                                         perturbed_state, inner):
    """At tilted soles, a force given in the sole frame is inside the pyramid
    (|f_x|, |f_y| <= mu' f_z, mu' = mu or mu / sqrt(2) if inner) exactly when all four rows are
    <= 0; the rows equal [f_x - mu' f_z, -f_x - mu' f_z, f_y - mu' f_z, -f_y - mu' f_z] / (m g)
    (documented scale) to 1e-12, and torques do not enter (exactly)."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    mu = 0.8
    task = make_task(Friction(coefficient=mu, inner=inner), layout, robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (0, 8)
    assert np.all(a == 0.0)
    mu_rows = mu / np.sqrt(2.0) if inner else mu
    weight_force = robot.mass * 9.81
    for i in range(2):
        assert np.all(A[:, layout.wrench(i)][:, :3] == 0.0)
    cases = [(0.0, 0.0, 100.0, True), (0.7, -0.5, 100.0, not inner), (-0.55, 0.55, 100.0, True),
             (0.85, 0.0, 100.0, False), (0.0, -0.9, 100.0, False), (0.0, 0.0, -10.0, False),
             (0.3, 0.3, 300.0, True)]
    for i in range(2):
        R_WS = robot.feet[i].R_WS
        for ratio_x, ratio_y, fz, inside in cases:
            f_S = np.array([ratio_x * abs(fz), ratio_y * abs(fz), fz])
            y = np.zeros(layout.num_variables)
            y[layout.wrench(i)] = np.r_[np.random.default_rng(i).normal(size=3) * 10, R_WS @ f_S]
            rows = (A @ y + a)[4 * i:4 * i + 4]
            expected = np.array([f_S[0] - mu_rows * fz, -f_S[0] - mu_rows * fz,
                                 f_S[1] - mu_rows * fz, -f_S[1] - mu_rows * fz]) / weight_force
            np.testing.assert_allclose(rows, expected, rtol=0, atol=1e-12)
            assert bool(np.all(rows <= 0)) == (inside and abs(ratio_x) <= mu_rows
                                               and abs(ratio_y) <= mu_rows)
            # The other foot's rows see nothing of this wrench.
            assert np.all((A @ y + a)[4 * (1 - i):4 * (1 - i) + 4] == 0.0)


def test_pyramid_follows_the_sole_not_the_world(make_robot, make_inputs, bind, perturbed_state):
    """A force of 100 N along a tilted sole's normal (tangential in World, none in the sole
    frame) gives four equal rows -mu 100 N / (m g), to 1e-12: the pyramid is the sole's."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(Friction(coefficient=0.8), layout, robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(inputs)
    y = np.zeros(layout.num_variables)
    y[layout.wrench(0)][3:] = robot.feet[0].R_WS[:, 2] * 100.0
    rows = (A @ y + a)[:4]
    np.testing.assert_allclose(rows, -0.8 * 100.0 / (robot.mass * 9.81), rtol=0, atol=1e-12)


@pytest.mark.parametrize("coefficient", [0.0, -0.3, float("nan")])
def test_bad_coefficient_raises(make_robot, standing_state, coefficient):
    """A friction coefficient that is not a finite number > 0 is a ScenarioError naming it."""
    robot = make_robot(standing_state)
    with pytest.raises(ScenarioError, match="coefficient"):
        make_task(Friction(coefficient=coefficient), VariableLayout(robot.nv, 2), robot,
                  (True, False), 9.81)


def test_torsion_rows_bound_the_yaw_moment(make_robot, make_inputs, bind, perturbed_state):
    """With torsion_lever_m = r, each foot gets 6 rows: the pyramid's 4 and
    [n_z / r - mu f_z, -n_z / r - mu f_z] / (m g) on its sole-frame wrench (1e-12), so a yaw
    moment within mu r f_z passes and one beyond it does not; without the option the task keeps
    the seed's 4 rows per foot. A negative lever is an error naming the key."""
    robot = make_robot(perturbed_state)
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    mu, lever = 0.8, 0.04
    assert make_task(Friction(coefficient=mu), layout, robot, (True, False), 9.81).num_ineq == 8
    task = make_task(Friction(coefficient=mu, torsion_lever_m=lever), layout, robot,
                     (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (0, 12)
    weight_force = robot.mass * 9.81
    fz = 200.0
    capacity = mu * lever * fz
    for i in range(2):
        R_WS = robot.feet[i].R_WS
        for n_z, inside in ((0.0, True), (0.9 * capacity, True), (-0.9 * capacity, True),
                            (1.1 * capacity, False), (-1.1 * capacity, False)):
            y = np.zeros(layout.num_variables)
            y[layout.wrench(i)] = np.r_[R_WS @ np.array([0.0, 0.0, n_z]),
                                        R_WS @ np.array([0.0, 0.0, fz])]
            rows = (A @ y + a)[6 * i:6 * i + 6]
            expected = np.array([n_z / lever - mu * fz, -n_z / lever - mu * fz]) / weight_force
            np.testing.assert_allclose(rows[4:], expected, rtol=0, atol=1e-12)
            np.testing.assert_allclose(rows[:4], -mu * fz / weight_force, rtol=0, atol=1e-12)
            assert bool(np.all(rows <= 0)) == inside
            assert np.all((A @ y + a)[6 * (1 - i):6 * (1 - i) + 6] == 0.0)
    with pytest.raises(ScenarioError, match=r"torsion_lever_m must be a finite number >= 0, "
                                            r"got -0.1"):
        make_task(Friction(torsion_lever_m=-0.1), layout, robot, (True, False), 9.81)
