"""Compiled kernels (numba) of the geometry helpers a control tick calls: the same arithmetic as
their numpy versions (the product by the BLAS routine numpy calls, the rest scalar in the same
order), without the calls' overhead. Compiled on first use and cached (`drake_hid.compiled`).
"""

from __future__ import annotations

import math

import numpy as np

from drake_hid.compiled import kernel


@kernel
def rotation_error_into(R_desired, R, out):
    """orientation.rotation_error(R_desired, R) written into out (3,): the rotation vector
    (axis * angle, World) that takes R to R_desired. R_desired C-ordered, R any layout."""
    # numpy's R_desired @ R.T: R.T of R's memory in C order (what BLAS reads) is R' itself.
    E = np.dot(R_desired, np.ascontiguousarray(R).T.copy())
    sx = 0.5 * (E[2, 1] - E[1, 2])
    sy = 0.5 * (E[0, 2] - E[2, 0])
    sz = 0.5 * (E[1, 0] - E[0, 1])
    sin_angle = math.sqrt(sx * sx + sy * sy + sz * sz)
    if sin_angle < 1e-12:
        out[0], out[1], out[2] = sx, sy, sz
        return
    cos_angle = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    scale = math.atan2(sin_angle, cos_angle) / sin_angle
    out[0], out[1], out[2] = sx * scale, sy * scale, sz * scale


@kernel
def all_finite(vector):
    """Whether every entry of vector is finite."""
    for i in range(vector.shape[0]):
        if not math.isfinite(vector[i]):
            return False
    return True
