"""Compiled kernel (numba) of the robot's centroidal quantities, from rows of the mass matrix and
of C v. It replaces a handful of numpy calls on arrays of a few dozen entries, where the calls'
overhead, not the arithmetic, was the cost. Compiled on first use and cached
(`drake_hid.compiled`).
"""

from __future__ import annotations

import numpy as np

from drake_hid.compiled import kernel


@kernel
def centroidal_momentum(M, Cv, v, p_WB, p_WCcm, mass, A_G, Adot_G_v, momentum, v_WCcm):
    """A_G = X M[:6], Adot_G v = X (C v)[:6], the momentum A_G v and the CoM velocity, with
    X = [[I, [r]x], [0, I]], r = p_WBo - p_WCcm (rows angular about the CoM, then linear)."""
    rx = p_WB[0] - p_WCcm[0]
    ry = p_WB[1] - p_WCcm[1]
    rz = p_WB[2] - p_WCcm[2]
    nv = M.shape[1]
    for j in range(nv):
        fx, fy, fz = M[3, j], M[4, j], M[5, j]
        A_G[0, j] = M[0, j] + (ry * fz - rz * fy)
        A_G[1, j] = M[1, j] + (rz * fx - rx * fz)
        A_G[2, j] = M[2, j] + (rx * fy - ry * fx)
        A_G[3, j] = fx
        A_G[4, j] = fy
        A_G[5, j] = fz
    fx, fy, fz = Cv[3], Cv[4], Cv[5]
    Adot_G_v[0] = Cv[0] + (ry * fz - rz * fy)
    Adot_G_v[1] = Cv[1] + (rz * fx - rx * fz)
    Adot_G_v[2] = Cv[2] + (rx * fy - ry * fx)
    Adot_G_v[3] = fx
    Adot_G_v[4] = fy
    Adot_G_v[5] = fz
    for r in range(6):
        total = 0.0
        for j in range(nv):
            total += A_G[r, j] * v[j]
        momentum[r] = total
    for r in range(3):
        v_WCcm[r] = momentum[3 + r] * (1.0 / mass)


@kernel
def matvec_into(A, x, out):
    """out = A @ x as numpy rounds it for a 2-D A (the same BLAS product as a one-column
    matrix), in place."""
    out[:] = np.dot(A, x.reshape((x.shape[0], 1))).reshape(A.shape[0])


@kernel
def subtract_gravity(Cv, M, gravity, h):
    """h = C v - tau_g with tau_g = M[3:6]' g (`RobotQuantities`), in place."""
    for j in range(Cv.shape[0]):
        h[j] = Cv[j] - (M[3, j] * gravity[0] + M[4, j] * gravity[1] + M[5, j] * gravity[2])


@kernel
def actuated_torques_into(M, h, Jc_T, y, nv, actuated_v, out):
    """out = (M y[:nv] + h - Jc_T y[nv:])[actuated_v], the products by the BLAS routine numpy
    calls for `M @ y[:nv]` (a one-column product), so that the torques round as numpy's."""
    qdd = y[:nv].copy()
    wrenches = y[nv:].copy()
    generalized = (np.dot(M, qdd.reshape((nv, 1))).reshape(nv) + h
                   - np.dot(Jc_T, wrenches.reshape((wrenches.shape[0], 1))).reshape(nv))
    for i in range(actuated_v.shape[0]):
        out[i] = generalized[actuated_v[i]]
