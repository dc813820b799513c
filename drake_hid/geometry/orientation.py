"""Small rotation helpers shared by the tasks."""

import math

import numpy as np


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Returns the rotation vector (axis * angle, World) that takes R to R_desired."""
    # Scalar arithmetic on Python floats: a tick calls this for 3 x 3 matrices.
    E = (R_desired @ R.T).tolist()
    sx = 0.5 * (E[2][1] - E[1][2])
    sy = 0.5 * (E[0][2] - E[2][0])
    sz = 0.5 * (E[1][0] - E[0][1])
    sin_angle = math.sqrt(sx * sx + sy * sy + sz * sz)
    if sin_angle < 1e-12:
        return np.array([sx, sy, sz])
    cos_angle = 0.5 * (E[0][0] + E[1][1] + E[2][2] - 1.0)
    scale = math.atan2(sin_angle, cos_angle) / sin_angle
    return np.array([sx * scale, sy * scale, sz * scale])
