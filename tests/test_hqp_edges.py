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
