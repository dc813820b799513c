"""The hqp API at its edges (issue 20, item 9): badly scaled and zero rows, malformed arrays,
unknown OSQP options, and non-finite numbers written into a level after construction."""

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
