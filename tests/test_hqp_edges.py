"""The hqp API at its edges (issue 20, item 9): badly scaled and zero rows, malformed arrays,
unknown OSQP options, and non-finite numbers written into a level after construction."""

import warnings

import numpy as np
import pytest

from drake_hid.errors import DrakeHidError, HqpError
from drake_hid.hqp import CascadeOptions, CascadeSolver, Level, solve


@pytest.mark.parametrize("array_name, kwargs, lengths", [
    ("B", dict(B=[[1.0, 2.0], [3.0]], b=[0.0, 0.0]), "[2, 1]"),
    ("A", dict(A=[[1.0], [2.0, 3.0]], a=[0.0, 0.0]), "[1, 2]"),
    ("a", dict(A=[[1.0, 2.0]], a=[[1.0], [2.0, 3.0]]), "[1, 2]"),
])
def test_ragged_arrays_raise_hqp_error_naming_level_array_and_shapes(array_name, kwargs,
                                                                     lengths):
    """A ragged nested list (B = [[1, 2], [3]]) raises HqpError, not numpy's ValueError, and the
    message names the level, the array, the valid shape and the row lengths received."""
    with pytest.raises(HqpError) as info:
        Level(name="ragged", **kwargs)
    message = str(info.value)
    assert "level 'ragged'" in message and f": {array_name} must be" in message
    assert f"lengths {lengths}" in message and "shape (" in message
    assert info.value.level_name == "ragged" and info.value.status == "invalid"
    assert isinstance(info.value, DrakeHidError)


def test_unknown_osqp_option_raises_hqp_error_at_construction():
    """An OSQP setting name Drake does not know (the OSQP 0.6 spelling 'polish') raises HqpError
    when the CascadeOptions are built, before anything solves (it used to be a RuntimeError from
    the first Solve); the message names the option and lists the valid names. A known name with a
    value OSQP rejects (a float for the integer max_iter) raises HqpError when the CascadeSolver
    is built."""
    with pytest.raises(HqpError) as info:
        CascadeOptions(osqp_options={"polish": 1})
    message = str(info.value)
    assert "'polish'" in message
    assert "valid names" in message and "polishing" in message and "warm_starting" in message
    assert info.value.status == "invalid"
    with pytest.raises(HqpError, match="max_iter=50.0"):
        CascadeSolver(2, CascadeOptions(osqp_options={"max_iter": 50.0}))
    # A valid setting still goes through, and the cascade solves with it.
    solver = CascadeSolver(2, CascadeOptions(osqp_options={"rho": 0.2, "max_iter": 200},
                                             use_closed_form=False))
    solution = solver.solve([Level(B=np.eye(2), b=-np.ones(2), name="target")])
    np.testing.assert_allclose(solution.y, [1.0, 1.0], atol=1e-5)


# Every option combination must treat a badly scaled row as its unit-scale twin.
MODES = {
    "defer": dict(),
    "no_defer": dict(defer_inequalities=False),
    "force_qp": dict(defer_inequalities=False, use_closed_form=False),
}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("scale", [1e-12, 1e-200, 1e12, 1e200])
def test_badly_scaled_inequality_row_is_enforced_like_its_unit_twin(mode, scale):
    """A row scaled by 1e-12 (A = [[1e-12, 0, 0]], a = [-0.2e-12]: y0 <= 0.2) above a level
    asking y = (1, 1, 1) gives y = (0.2, 1, 1) to 1e-6, as the unit row does; it used to be
    ignored (y0 = 1, success), the tolerances being absolute. Likewise 1e-200, 1e12 and 1e200
    (whose squared norm overflows). The reported slack stays in the units given:
    max(0, A y + a), to 1e-6 * scale."""
    levels = [Level(A=[[scale, 0.0, 0.0]], a=[-0.2 * scale], name="limit"),
              Level(B=np.eye(3), b=-np.ones(3), name="target")]
    with warnings.catch_warnings():
        # numpy may warn of the overflow of 1e200 squared.
        warnings.simplefilter("ignore", RuntimeWarning)
        solution = solve(levels, 3, options=CascadeOptions(**MODES[mode]))
    assert solution.success
    np.testing.assert_allclose(solution.y, [0.2, 1.0, 1.0], atol=1e-6)
    expected_slack = max(0.0, scale * solution.y[0] - 0.2 * scale)
    assert abs(solution.levels[0].v[0] - expected_slack) <= 1e-6 * scale
    assert solution.levels[0].v[0] <= 1e-6 * scale


@pytest.mark.parametrize("mode", MODES)
def test_badly_scaled_equality_row_and_conflicting_pair(mode):
    """An equality row scaled by 1e-12 (y0 = 0.2) holds against the lower level to 1e-6; a
    conflicting pair of 1e-12 rows (y0 <= 0.2, y0 >= 0.5) splits the conflict as its unit twin
    does (y0 = 0.35 to 1e-5, both slacks 0.15e-12 to 1e-5 relative), since scaling a whole level
    leaves its optimum as it is."""
    options = CascadeOptions(**MODES[mode])
    target = Level(B=np.eye(3), b=-np.ones(3), name="target")
    solution = solve([Level(B=[[1e-12, 0.0, 0.0]], b=[-0.2e-12], name="pin"), target], 3,
                     options=options)
    np.testing.assert_allclose(solution.y, [0.2, 1.0, 1.0], atol=1e-6)
    assert abs(solution.levels[0].w[0]) <= 1e-18
    pair = Level(A=[[1e-12, 0.0, 0.0], [-1e-12, 0.0, 0.0]], a=[-0.2e-12, 0.5e-12], name="pair")
    solution = solve([pair, target], 3, options=options)
    np.testing.assert_allclose(solution.y, [0.35, 1.0, 1.0], atol=1e-5)
    np.testing.assert_allclose(solution.levels[0].v, [0.15e-12, 0.15e-12], rtol=1e-5)


@pytest.mark.parametrize("mode", MODES)
def test_zero_rows_positive_constant_is_slack_nonpositive_is_satisfied(mode):
    """A zero inequality row with a > 0 (0 y + 0.5 <= 0) cannot be met: it keeps the slack 0.5
    (to 1e-9) and does not move y; one with a <= 0 is met with slack 0. The level below reaches
    its target (1, 1, 1) to 1e-6 either way."""
    options = CascadeOptions(**MODES[mode])
    for constant, slack in ((0.5, 0.5), (0.0, 0.0), (-1.0, 0.0)):
        levels = [Level(A=np.zeros((1, 3)), a=[constant], name="zero row"),
                  Level(B=np.eye(3), b=-np.ones(3), name="target")]
        solution = solve(levels, 3, options=options)
        assert solution.success
        assert abs(solution.levels[0].v[0] - slack) <= 1e-9
        np.testing.assert_allclose(solution.y, np.ones(3), atol=1e-6)


def test_rows_of_ordinary_scale_reach_the_cascade_as_given():
    """Rows whose norms lie in row_norm_range (the controller's: 1e-3 to 60) are handed to the
    cascade as the very arrays given, not copies, so that its results stay bit for bit, also
    beside zero rows (a foot out of contact); a row of 1e-12 among them is rescaled to unit norm
    (to 1e-15) while the others keep theirs."""
    A = np.array([[3e-3, 0.0, 0.0], [0.0, 60.0, 0.0], [0.0, 0.0, 0.0]])
    level = Level(A=A, a=np.zeros(3), B=np.eye(3), b=np.zeros(3), name="ordinary")
    inequalities, equalities = level.cascade_rows(3, CascadeOptions().row_norm_range)
    assert inequalities.scaled_matrix is level.A and inequalities.factors is None
    assert equalities.scaled_matrix is level.B and equalities.matrix is level.B
    level.A[0, 0] = 1e-12
    inequalities, _ = level.cascade_rows(3, CascadeOptions().row_norm_range)
    np.testing.assert_allclose(np.linalg.norm(inequalities.scaled_matrix, axis=1),
                               [1.0, 60.0, 0.0], rtol=1e-15)
    assert inequalities.user_matrix is level.A


@pytest.mark.parametrize("array_name, index", [
    ("A", (1, 0)), ("a", (1,)), ("B", (2, 1)), ("b", (2,)),
])
@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_entry_written_after_construction_is_reported(array_name, index, value):
    """A NaN or inf written into a level's array after construction (as the controller writes
    its rows in place each tick) raises HqpError 'non-finite input' naming the level, the array
    and the row, before any solver sees it (it used to be a solver status, or Drake aborting
    the process in UpdateCoefficients); the same solver solves again once the entry is finite
    (y to 1e-6)."""
    limits = Level(A=np.eye(3), a=-2.0 * np.ones(3), name="limits")
    target = Level(B=np.eye(3), b=-np.ones(3), name="target")
    level = limits if array_name in "Aa" else target
    solver = CascadeSolver(3)
    getattr(level, array_name)[index] = value
    with pytest.raises(HqpError) as info:
        solver.solve([limits, target])
    message = str(info.value)
    assert "non-finite input" in message and f"level '{level.name}'" in message
    assert f"{array_name} has NaN or inf in row(s) [{index[0]}]" in message
    assert info.value.level_name == level.name and info.value.status == "non-finite input"
    assert info.value.details == {"array": array_name, "rows": [index[0]]}
    getattr(level, array_name)[index] = -2.0 if array_name == "a" else (
        -1.0 if array_name == "b" else 0.0)
    np.testing.assert_allclose(solver.solve([limits, target]).y, np.ones(3), atol=1e-6)
