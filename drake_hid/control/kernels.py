"""Compiled kernels (numba) of the controller's checks of its solution (the Newton-Euler
residual, the torque limits, each contact's friction and CoP).

Each replaces a handful of numpy calls on arrays of a few dozen entries, where the calls'
overhead, not the arithmetic, was the cost. Compiled on first use and cached
(`drake_hid.compiled`).
"""

from __future__ import annotations

import math

from drake_hid.compiled import kernel


@kernel
def newton_euler_residual(M, h, Jc_T, y, nv, wrench_start, out):
    """out = M[:6] y[:nv] + h[:6] - Jc_T[:6] y[wrenches] (the floating base's equations of
    motion at y); returns max |out|."""
    num_wrench = Jc_T.shape[1]
    largest = 0.0
    finite = True
    for r in range(6):
        total = h[r]
        for j in range(nv):
            total += M[r, j] * y[j]
        for k in range(num_wrench):
            total -= Jc_T[r, k] * y[wrench_start + k]
        out[r] = total
        finite = finite and total == total
        largest = max(largest, abs(total))
    # (max() drops a NaN: report it.)
    return largest if finite else math.nan


@kernel
def max_abs_affine(B, b, y):
    """max |B y + b| (0 for no rows)."""
    largest = 0.0
    for r in range(B.shape[0]):
        total = b[r]
        for j in range(B.shape[1]):
            total += B[r, j] * y[j]
        if total != total:
            return total
        largest = max(largest, abs(total))
    return largest


@kernel
def torque_limit_excess(tau, limits, v, weight):
    """The largest excess of the torque-limit rows w (tau_i / L_i - 1) <= v_i (upper rows
    first in v) and w (-tau_i / L_i - 1) <= v_{n+i} over their slacks v."""
    n = tau.shape[0]
    largest = -math.inf
    for i in range(n):
        scaled = weight * tau[i] / limits[i]
        if scaled != scaled:
            return scaled
        largest = max(largest, scaled - weight - v[i], -scaled - weight - v[n + i])
    return largest


@kernel
def contact_checks(wrenches, R_cop, R_friction, p_WS, in_contact, rectangles, mu, cops):
    """Each stance foot's CoP (World, written into cops, the sole's origin where the foot is
    unloaded or in swing) and the largest friction-pyramid and CoP-rectangle violations.

    wrenches: [n; f] per foot in World at the sole, (6 num_feet,). R_cop, R_friction: per foot
    the frame its CoP and friction rows are written in, (num_feet, 3, 3). rectangles: per foot
    [x_min, x_max, y_min, y_max] in the CoP frame. Returns (friction, cop) violations.
    """
    friction_violation = 0.0
    cop_violation = 0.0
    for i in range(p_WS.shape[0]):
        if not in_contact[i]:
            for c in range(3):
                cops[3 * i + c] = p_WS[i, c]
            continue
        # The wrench in the CoP frame (n_C, f_C) and the force in the friction frame (f_F).
        n0 = n1 = f0 = f1 = f2 = g0 = g1 = g2 = 0.0
        for r in range(3):
            n = wrenches[6 * i + r]
            f = wrenches[6 * i + 3 + r]
            n0 += R_cop[i, r, 0] * n
            n1 += R_cop[i, r, 1] * n
            f0 += R_cop[i, r, 0] * f
            f1 += R_cop[i, r, 1] * f
            f2 += R_cop[i, r, 2] * f
            g0 += R_friction[i, r, 0] * f
            g1 += R_friction[i, r, 1] * f
            g2 += R_friction[i, r, 2] * f
        # The friction rows also bound an unloaded foot's tangential force (f_z = 0).
        friction_violation = max(friction_violation, abs(g0) - mu * g2, abs(g1) - mu * g2)
        if f2 <= 1e-9:
            for c in range(3):
                cops[3 * i + c] = p_WS[i, c]
            continue
        x = -n1 / f2
        y = n0 / f2
        cop_violation = max(cop_violation, rectangles[i, 0] - x, x - rectangles[i, 1],
                            rectangles[i, 2] - y, y - rectangles[i, 3])
        for c in range(3):
            cops[3 * i + c] = p_WS[i, c] + R_cop[i, c, 0] * x + R_cop[i, c, 1] * y
    return friction_violation, cop_violation


@kernel
def level_diagnostics(v, w, ineq_starts, ineq_targets, eq_starts, eq_targets, task_slacks, d,
                      base, solve_time_s, code, iterations):
    """One cascade level's part of the diagnostics vector d, at d[base:base + 5] of its
    scenario level (which may hold several cascade levels: the largest slack and residual,
    the summed time and iterations, the status "qp" (1) or "failed" (4) if any was one), and
    each task's largest slack and |residual| (its rows v[starts[j]:starts[j + 1]], written at
    task_slacks[targets[j]])."""
    for kind in range(2):
        values = v if kind == 0 else w
        starts = ineq_starts if kind == 0 else eq_starts
        targets = ineq_targets if kind == 0 else eq_targets
        for j in range(starts.shape[0]):
            end = starts[j + 1] if j + 1 < starts.shape[0] else values.shape[0]
            # (np.maximum.reduceat: a segment's first entry, then the larger of each next, NaN
            # kept; an empty segment is its first entry.)
            largest = abs(values[starts[j]]) if kind else values[starts[j]]
            for i in range(starts[j] + 1, end):
                value = abs(values[i]) if kind else values[i]
                if largest == largest and (value > largest or value != value):
                    largest = value
            task_slacks[targets[j]] = largest
            # (Python's max(d, largest): a NaN dropped.)
            if largest > d[base + kind]:
                d[base + kind] = largest
    d[base + 2] += solve_time_s
    if code in (1, 4) or d[base + 3] not in (1.0, 4.0):
        d[base + 3] = code
    d[base + 4] += iterations


@kernel
def write_common_diagnostics(d, friction_index, cop_index, failures_index, friction_violation,
                             cop_violation, failures, com_start, com, reference_start, reference,
                             momentum_start, momentum):
    """The diagnostics every controller writes alike, in place: the contact checks' violations
    (as Python's max(v, 0.0): negative to 0, NaN kept), the failed-tick count, the CoM (3), its
    reference (3) and the centroidal momentum (6), each at its start in d."""
    d[friction_index] = 0.0 if 0.0 > friction_violation else friction_violation
    d[cop_index] = 0.0 if 0.0 > cop_violation else cop_violation
    d[failures_index] = failures
    for i in range(3):
        d[com_start + i] = com[i]
        d[reference_start + i] = reference[i]
    for i in range(6):
        d[momentum_start + i] = momentum[i]


@kernel
def copy_foot_frame(p_WS, R_WS, i, positions, rotations, other_rotations):
    """positions[i] = p_WS and rotations[i] = other_rotations[i] = R_WS (a foot's pose into
    the stacked arrays the contact checks read), in one call."""
    for r in range(3):
        positions[i, r] = p_WS[r]
        for c in range(3):
            rotations[i, r, c] = R_WS[r, c]
            other_rotations[i, r, c] = R_WS[r, c]


@kernel
def clip_into(values, lower, upper, out):
    """out = max(min(values, upper), lower), entry by entry, in place (numpy's minimum then
    maximum: NaN stays NaN)."""
    for i in range(values.shape[0]):
        value = values[i]
        if value > upper[i]:
            value = upper[i]
        if value < lower[i]:
            value = lower[i]
        out[i] = value
