"""Tier 1: the CoP inside each foot's support rectangle (drake_hid.tasks.center_of_pressure)."""

import numpy as np
import pytest

from drake_hid.control.hierarchy import make_task
from drake_hid.errors import ScenarioError
from drake_hid.tasks import CenterOfPressure, VariableLayout, support_rectangle

# The default rectangle shrunk by 0.8 about its centre, by hand: x in [-0.065, 0.08] has centre
# 0.0075 and half-length 0.0725 -> 0.058; left y in [-0.04, 0.06] has centre 0.01 and half-width
# 0.05 -> 0.04; the right foot mirrors it.
LEFT = (-0.0505, 0.0655, -0.03, 0.05)
RIGHT = (-0.0505, 0.0655, -0.05, 0.03)


def wrench_with_cop(R_WS, cop_S, normal_force, rng):
    """A World wrench at the sole origin whose CoP in the sole frame is cop_S: a normal force at
    the CoP plus a tangential force and a torque about the sole normal (which move no CoP)."""
    f_S = np.array([rng.normal() * 20, rng.normal() * 20, normal_force])
    point = np.array([cop_S[0], cop_S[1], 0.0])
    n_S = np.cross(point, f_S) + np.array([0.0, 0.0, rng.normal() * 5])
    return np.r_[R_WS @ n_S, R_WS @ f_S]


def test_support_rectangle_by_hand():
    """support_rectangle equals the hand-computed shrunk rectangles (1e-12 m)."""
    np.testing.assert_allclose(support_rectangle(CenterOfPressure(), True), LEFT, atol=1e-12)
    np.testing.assert_allclose(support_rectangle(CenterOfPressure(), False), RIGHT, atol=1e-12)


def test_rows_sign_the_cop_position_at_tilted_soles(make_robot, make_inputs, bind,
                                                    perturbed_state):
    """At the perturbed state (soles tilted by up to about 0.3 rad), a wrench whose CoP is placed
    in the sole frame gives rows A y + a that are all < 0 for a CoP inside the rectangle and
    exactly one > 0 (the side crossed) for a CoP 5 mm outside each side; the rows equal
    f_z [x - x_max, x_min - x, y - y_max, y_min - y] / (0.1 m g) (documented scale), to 1e-10."""
    robot = make_robot(perturbed_state)
    for foot in robot.feet:
        assert np.degrees(np.arccos(foot.R_WS[2, 2])) > 3.0  # genuinely tilted
    inputs = make_inputs(robot)
    layout = VariableLayout(robot.nv, 2)
    task = make_task(CenterOfPressure(), layout, robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(inputs)
    assert task.active_rows(inputs.in_contact) == (0, 8)
    rng = np.random.default_rng(23)
    scale = 0.1 * robot.mass * 9.81
    for i, (x_min, x_max, y_min, y_max) in enumerate((LEFT, RIGHT)):
        cx, cy = 0.5 * (x_min + x_max), 0.5 * (y_min + y_max)
        cases = [((cx, cy), None), ((x_max + 0.005, cy), 0), ((x_min - 0.005, cy), 1),
                 ((cx, y_max + 0.005), 2), ((cx, y_min - 0.005), 3),
                 ((x_max - 0.002, y_min + 0.002), None)]
        for cop, violated in cases:
            fz = 200.0
            y = np.zeros(layout.num_variables)
            y[layout.wrench(i)] = wrench_with_cop(robot.feet[i].R_WS, cop, fz, rng)
            # The other foot carries a wrench too; it must not affect this foot's rows.
            y[layout.wrench(1 - i)] = wrench_with_cop(robot.feet[1 - i].R_WS, (0.0, 0.0), fz,
                                                      rng)
            rows = (A @ y + a)[4 * i:4 * i + 4]
            expected = fz * np.array(
                [cop[0] - x_max, x_min - cop[0], cop[1] - y_max, y_min - cop[1]]) / scale
            np.testing.assert_allclose(rows, expected, rtol=0, atol=1e-10)
            if violated is None:
                assert np.all(rows < 0)
            else:
                assert rows[violated] > 0 and np.sum(rows > 0) == 1


def test_zero_normal_force_puts_no_bound_on_a_zero_wrench(make_robot, make_inputs, bind,
                                                         standing_state):
    """A zero wrench satisfies the rows (a = 0 exactly): the rows are homogeneous."""
    robot = make_robot(standing_state)
    task = make_task(CenterOfPressure(), VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
    _, _, A, a = bind(task)
    task.write(make_inputs(robot))
    assert np.all(a == 0.0)


@pytest.mark.parametrize("config, key", [
    (CenterOfPressure(x_range_m=[0.1, -0.1]), "x_range_m"),
    (CenterOfPressure(shrink=0.0), "shrink"),
    (CenterOfPressure(shrink=1.5), "shrink"),
])
def test_bad_config_raises(make_robot, standing_state, config, key):
    """A reversed x range or a shrink outside (0, 1] is a ScenarioError naming the key."""
    robot = make_robot(standing_state)
    with pytest.raises(ScenarioError, match=key):
        make_task(config, VariableLayout(robot.nv, 2), robot, (True, False), 9.81)
