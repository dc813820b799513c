"""Small rotation helpers shared by the tasks."""

import numpy as np


def rotation_error(R_desired: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Returns the rotation vector (axis * angle, World) that takes R to R_desired."""
    E = R_desired @ R.T
    s = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
    sin_angle = np.linalg.norm(s)
    cos_angle = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    angle = np.arctan2(sin_angle, cos_angle)
    if sin_angle < 1e-12:
        return s
    return s * (angle / sin_angle)
