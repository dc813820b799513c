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
def surface_rotation_into(R_WS, z, out):
    """surface.surface_rotation_of(R_WS, z) written into out (3, 3): the same arithmetic in
    the same order (its 3-vector products summed left to right, as BLAS sums them)."""
    c0, c1, c2 = R_WS[0, 0], R_WS[1, 0], R_WS[2, 0]
    d = c0 * z[0] + c1 * z[1] + c2 * z[2]
    x0, x1, x2 = c0 - d * z[0], c1 - d * z[1], c2 - d * z[2]
    norm = math.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
    if norm < 1e-6:
        out[:, :] = R_WS
        return
    x0, x1, x2 = x0 / norm, x1 / norm, x2 / norm
    out[0, 0], out[1, 0], out[2, 0] = x0, x1, x2
    out[0, 1] = z[1] * x2 - z[2] * x1
    out[1, 1] = z[2] * x0 - z[0] * x2
    out[2, 1] = z[0] * x1 - z[1] * x0
    out[0, 2], out[1, 2], out[2, 2] = z[0], z[1], z[2]


@kernel
def all_finite(vector):
    """Whether every entry of vector is finite."""
    for i in range(vector.shape[0]):
        if not math.isfinite(vector[i]):
            return False
    return True
