"""Compiled kernels (numba) that write the tasks' rows each tick.

A task's write is a few copies and products of blocks of a few dozen entries, where numpy's
per-call overhead, not the arithmetic, was the cost. Each kernel does what the task's docstring
says its rows are, in place, into the views the task was bound to. Compiled on first use and
cached (`drake_hid.compiled`).
"""

from __future__ import annotations

import math

from drake_hid.compiled import kernel


@kernel
def newton_euler_rows(M, h, Jc_T, weight, wrench_start, B, b):
    """B[:, :nv] = w M[:6], B[:, wrenches] = -w Jc_T[:6], b = w h[:6]."""
    nv = M.shape[0]
    for r in range(6):
        for j in range(nv):
            B[r, j] = M[r, j] * weight
        for k in range(Jc_T.shape[1]):
            B[r, wrench_start + k] = -Jc_T[r, k] * weight
        b[r] = h[r] * weight


@kernel
def torque_limit_rows(M, h, Jc_T, rows, scale, weight, wrench_start, A, a):
    """Rows (tau - L) w / L <= 0 and (-tau - L) w / L <= 0 with tau = S (M qdd + h - Jc^T
    lambda): row i holds s_i [M_r, -Jc_T_r] (r = rows[i], s_i = w / L_i) and its negation."""
    n = rows.shape[0]
    nv = M.shape[1]
    for i in range(n):
        r = rows[i]
        s = scale[i]
        for j in range(nv):
            value = M[r, j] * s
            A[i, j] = value
            A[n + i, j] = -value
        for k in range(Jc_T.shape[1]):
            value = -Jc_T[r, k] * s
            A[i, wrench_start + k] = value
            A[n + i, wrench_start + k] = -value
        scaled = h[r] * s
        a[i] = scaled - weight
        a[n + i] = -scaled - weight


@kernel
def contact_rows(J, Jdot_v, V, weight, damping, active, B, b):
    """A foot's six rows w (J qdd + Jdot v + d V) = 0 (zero rows when it is not in contact)."""
    nv = J.shape[1]
    for r in range(6):
        for j in range(B.shape[1]):
            B[r, j] = weight * J[r, j] if (active and j < nv) else 0.0
        b[r] = weight * (Jdot_v[r] + damping * V[r]) if active else 0.0


@kernel
def rotated_rows(coefficients, R, out):
    """out = coefficients R^T: rows on a sole-frame vector written on the World vector."""
    for i in range(coefficients.shape[0]):
        for j in range(3):
            total = 0.0
            for k in range(3):
                total += coefficients[i, k] * R[j, k]
            out[i, j] = total


@kernel
def rotated_wrench_rows(torque_coefficients, force_coefficients, R, out):
    """`rotated_rows` of both halves of rows on a sole-frame wrench in one call:
    out[:, :3] = torque_coefficients R^T, out[:, 3:] = force_coefficients R^T."""
    rotated_rows(torque_coefficients, R, out[:, :3])
    rotated_rows(force_coefficients, R, out[:, 3:])


@kernel
def momentum_rows(A_G, Adot_G_v, momentum, p_WCcm, com_position, com_velocity,
                  com_acceleration, integral, kp, kd_linear, kd_angular, ki, integrates, mass,
                  weight, angular_weight, B, b, mdot_ref):
    """The momentum rows w (A_G qdd + Adot_G v - mdot_ref) (angular rows scaled by
    angular_weight), mdot_ref the PD (and integral) on the CoM and the angular damping."""
    nv = A_G.shape[1]
    for r in range(3):
        mdot_ref[r] = -kd_angular[r] * momentum[r]
        linear = (kp[r] * mass * (com_position[r] - p_WCcm[r])
                  + kd_linear[r] * (mass * com_velocity[r] - momentum[3 + r])
                  + mass * com_acceleration[r])
        if integrates:
            linear += ki[r] * mass * integral[r]
        mdot_ref[3 + r] = linear
    for r in range(6):
        for j in range(nv):
            B[r, j] = weight * A_G[r, j]
        for j in range(nv, B.shape[1]):
            B[r, j] = 0.0
        b[r] = weight * (Adot_G_v[r] - mdot_ref[r])
        if r < 3 and angular_weight != 1.0:
            for j in range(nv):
                B[r, j] *= angular_weight
            b[r] *= angular_weight


@kernel
def posture_offsets(q, v, q_index, v_index, nominal, joint_kp, joint_kd, weight, b):
    """b[i] = -w (kp (q_nom_i - q_i) - kd v_i) for the actuated joints."""
    for i in range(q_index.shape[0]):
        b[i] = -weight * (joint_kp * (nominal[i] - q[q_index[i]]) - joint_kd * v[v_index[i]])


@kernel
def base_posture_offsets(angular, v, nominal_position, p_WB, base_kp, base_kd, weight, b):
    """The floating base's six offsets: -w (kp e - kd v) on the orientation error and on the
    pelvis position."""
    for r in range(3):
        b[r] = -weight * (base_kp * angular[r] - base_kd * v[r])
        b[3 + r] = -weight * (base_kp * (nominal_position[r] - p_WB[r]) - base_kd * v[3 + r])


@kernel
def acceleration_limit_offsets(q, q_index, upper, lower, weight, a):
    """a = [w tanh(q - upper); -w tanh(q - lower)]."""
    n = q_index.shape[0]
    for i in range(n):
        position = q[q_index[i]]
        a[i] = weight * math.tanh(position - upper[i])
        a[n + i] = -weight * math.tanh(position - lower[i])


@kernel
def center_of_mass_rows(A_G, Adot_G_v, p_WCcm, v_WCcm, com_position, com_velocity,
                        com_acceleration, kp, kd, mass, weight, B, b, acceleration_ref):
    """The CoM rows w (J_com qdd + Jdot_com v - a_ref), J_com = A_G's linear rows / m, a_ref
    the reference acceleration plus a PD on the CoM."""
    inverse_mass = 1.0 / mass
    scale = weight * inverse_mass
    nv = A_G.shape[1]
    for r in range(3):
        reference = (com_acceleration[r] + kp[r] * (com_position[r] - p_WCcm[r])
                     + kd[r] * (com_velocity[r] - v_WCcm[r]))
        acceleration_ref[r] = reference
        for j in range(nv):
            B[r, j] = scale * A_G[3 + r, j]
        for j in range(nv, B.shape[1]):
            B[r, j] = 0.0
        b[r] = weight * (inverse_mass * Adot_G_v[3 + r] - reference)


@kernel
def force_share_offsets(force_share, in_contact, weight_z, weight_force, b):
    """Each stance foot's normal-force offset -w_z s_i m g in its rows' sixth entry of b (0 for
    a swing foot), s_i its share of the weight: the references' share, >= 0 (as Python's
    max(share, 0.0)), normalised over the stance feet (as given where they sum to 0)."""
    total = 0.0
    for i in range(force_share.shape[0]):
        if in_contact[i]:
            total += 0.0 if 0.0 > force_share[i] else force_share[i]
    for i in range(force_share.shape[0]):
        share = 0.0
        if in_contact[i]:
            share = 0.0 if 0.0 > force_share[i] else force_share[i]
            if total > 0:
                share = share / total
        b[6 * i + 5] = -weight_z * share * weight_force if in_contact[i] else 0.0
