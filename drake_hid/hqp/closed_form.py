"""The cascade's closed-form path, all levels in one compiled kernel.

Most control ticks need no QP: each level is taken in closed form (its least-squares step) or
deferred (`cascade.py` says when each is exact), and the last level's step is proven by the
inherited rows. `closed_form_cascade` runs exactly that path of `CascadeSolver.solve` level by
level, with the same factorisations and the same decisions: the rank by a certified QR
(`factor.full_row_rank`) or else an SVD, the last level by a certified Cholesky factor
(`factor.well_conditioned_normal_equations`) or the eigenvalue test, the deferrals and their
proof. It also solves on its warm start's active set (`active_set.py`) the QPs of an
equality-only level whose least-squares step breaks an inherited row and cannot be deferred,
and of the levels whose deferral the previous solve refused (`forced_bits`), a refused level's
saturated rows joining the null space by SVD as `cascade._pass_down` does. Every product and
factorisation is the routine numpy or SciPy calls on the same operand layout (BLAS dgemm,
dsyrk; LAPACK dgeqrf, dormqr, dtrtri, dtrtrs, dpotrf, dpotrs, dgesdd, dsyevd), so its results
equal the Python path's bit for bit but for an ulp where numpy's and SciPy's builds round the
SVD path's products differently (tests/test_hqp_closed_form.py).

Where the path ends (a QP its active set does not solve, a deferral not proven, a row outside
the cascade's row-norm range or not finite), the kernel stops and says so; the caller then
solves the cascade by its Python path from the start, which raises, rescales or solves the QPs
with OSQP.
"""

from __future__ import annotations

import ctypes
import math
import time

import llvmlite.binding as llvm
import numpy as np
from numba import types

from drake_hid.compiled import kernel
from drake_hid.hqp.active_set import solve_on_active_set
from drake_hid.hqp.factor import CONDITION_LIMIT
from drake_hid.hqp.kernels import max_excess, squared_norm, squared_row_norm_range
from drake_hid.hqp.lapack import (address, geqrf, gram, ormqr, ormqr_work_size, potrf_lower,
                                  potrs_lower, trtri_upper, trtrs_upper_transposed)
from drake_hid.hqp.warm_starts import find_slot, store_slot

# Level status codes (the controller's LEVEL_STATUS_CODES).
CLOSED_FORM, QP, DEFERRED, SKIPPED = 0, 1, 2, 3
STATUS_NAMES = {CLOSED_FORM: "closed_form", QP: "qp", DEFERRED: "deferred", SKIPPED: "skipped"}
# What the kernel returns: solved, or where the Python path must take over.
SOLVED, ROWS_NEED_PYTHON, NEEDS_QP, DEFERRAL_UNPROVEN = 0, 1, 2, 3

# The levels the kernel takes: its four tuples of rows have as many entries as the first of
# these widths that holds the levels (the levels, then levels without rows), so that it is
# compiled once per width, not per count; the narrow one is for the hierarchies of a few levels
# every scenario here has (passing a tuple costs numba about 0.2 us an entry per call).
KERNEL_WIDTHS = (8, 16)
KERNEL_LEVELS = KERNEL_WIDTHS[-1]


def kernel_width(num_levels: int) -> int:
    """The tuples' width for `num_levels` levels (1 <= num_levels <= KERNEL_LEVELS)."""
    return next(width for width in KERNEL_WIDTHS if num_levels <= width)

# The last level's shortcut (cascade._normal_equations): its singular values within a factor
# 1 / NORMAL_CONDITION_LIMIT of each other.
NORMAL_CONDITION_LIMIT = 1e-4
_NORMAL_CONDITION_LIMIT_SQUARED = NORMAL_CONDITION_LIMIT ** 2

llvm.add_symbol("drake_hid_clock_gettime",
                ctypes.cast(ctypes.CDLL(None).clock_gettime, ctypes.c_void_p).value)
_clock_gettime = types.ExternalFunction("drake_hid_clock_gettime",
                                        types.int32(types.int32, types.voidptr))
# The platform's monotonic clock (what time.perf_counter reads on Linux).
_CLOCK_MONOTONIC = time.CLOCK_MONOTONIC


@kernel
def _now(timespec):
    """Seconds on the monotonic clock (time.perf_counter's)."""
    _clock_gettime(_CLOCK_MONOTONIC, address(timespec))
    return timespec[0] + 1e-9 * timespec[1]


@kernel
def _matvec(A, x):
    """A @ x as numpy computes it for a 2-D A (the same BLAS product as a one-column matrix)."""
    return np.dot(A, x.reshape((x.shape[0], 1))).reshape(A.shape[0])


@kernel
def _fortran_copy(A):
    """A copy of A in Fortran order (what SciPy's LAPACK wrappers pass on)."""
    out = np.empty((A.shape[1], A.shape[0])).T
    out[:, :] = A
    return out


@kernel
def _upper_inverse_frobenius(T):
    """factor._inverse_frobenius of the upper triangle of the Fortran-ordered T (a copy is
    inverted; inf if singular)."""
    k = T.shape[0]
    inverse = _fortran_copy(T)
    if trtri_upper(inverse) != 0:
        return math.inf
    entries = np.empty(k * (k + 1) // 2)
    index = 0
    for i in range(k):
        for j in range(i, k):
            entries[index] = inverse[i, j]
            index += 1
    return math.sqrt(np.dot(entries, entries))


@kernel
def _row_space(E, rank_tolerance):
    """factor.full_row_rank(E): (certified, reflectors, tau, upper) with E' = Q [T; 0] as
    dgeqrf leaves it (reflectors r x m and tau, Fortran order) and upper T's Fortran-ordered
    m x m block."""
    m, r = E.shape
    upper = np.zeros((m, m)).T
    tau = np.zeros(m)
    if m == 0 or r < m or not rank_tolerance < CONDITION_LIMIT:
        return False, np.zeros((m, r)).T, tau, upper
    qr = _fortran_copy(E.T)
    if geqrf(qr, tau, np.empty(max(1, 3 * m))) != 0:
        return False, qr, tau, upper
    upper[:, :] = qr[:m, :]
    bound = _upper_inverse_frobenius(upper)
    squared = np.dot(E.ravel(), E.ravel())
    if not (math.isfinite(squared)
            and bound * CONDITION_LIMIT * max(1.0, math.sqrt(squared)) < 1.0):
        return False, qr, tau, upper
    return True, qr, tau, upper


@kernel
def _times_q(reflectors, tau, c):
    """factor.RowSpace._times_q: Q c in place of the Fortran-ordered c (info != 0 raises, as
    the Python path does)."""
    if c.shape[1] == 0:
        return c
    if ormqr(reflectors, tau, c, np.empty(ormqr_work_size(c.shape[1]))) != 0:
        raise np.linalg.LinAlgError("dormqr failed")
    return c


@kernel
def _normal_equations(E):
    """cascade._normal_equations(E): (certified, L) with L E'E's Cholesky factor in the lower
    triangle of a Fortran-ordered r x r array."""
    m, r = E.shape
    factor = np.zeros((r, r)).T
    if r == 0 or m < r:
        return False, factor
    normal = gram(E)
    factor[:, :] = normal
    if potrf_lower(factor) == 0:
        # factor.well_conditioned_normal_equations: the bound from L' (L' E's singular values).
        bound = _upper_inverse_frobenius(factor.T)
        if bound * NORMAL_CONDITION_LIMIT * math.sqrt(np.dot(E.ravel(), E.ravel())) < 1.0:
            return True, factor
    # cascade._full_rank_normal_matrix: the eigenvalue test, then the factor.
    for value in normal.ravel():
        if not math.isfinite(value):
            return False, factor
    eigenvalues = np.linalg.eigvalsh(normal)
    if not eigenvalues[0] > _NORMAL_CONDITION_LIMIT_SQUARED * eigenvalues[-1]:
        return False, factor
    factor[:, :] = normal
    return potrf_lower(factor) == 0, factor


@kernel
def _rows_as_given(A, a, B, b, lower, upper):
    """Level.cascade_rows' test: every row finite and of a norm in [lower, upper] (or none)."""
    shortest, longest = math.inf, 0.0
    if A.shape[0]:
        a_shortest, a_longest = squared_row_norm_range(A)
        if not (math.isfinite(a_longest) and math.isfinite(squared_norm(a))):
            return False
        shortest, longest = a_shortest, a_longest
    if B.shape[0]:
        b_shortest, b_longest = squared_row_norm_range(B)
        if not (math.isfinite(b_longest) and math.isfinite(squared_norm(b))):
            return False
        shortest = min(shortest, b_shortest)
        longest = max(longest, b_longest)
    return (lower * lower <= shortest and longest <= upper * upper
            or A.shape[0] + B.shape[0] == 0)


@kernel
def _svd_rank(s, rank_tolerance):
    """The rank the cascade reads from singular values s (descending): how many exceed
    rank_tolerance * max(1, s_max)."""
    scale = rank_tolerance * max(1.0, s[0] if s.size else 0.0)
    rank = 0
    for value in s:
        if value > scale:
            rank += 1
    return rank


@kernel
def _trailing_rows_transposed(Vt, rank):
    """Vt[rank:].T as a Fortran-ordered copy (the null space's basis, laid out as numpy's
    strided view of an SVD's factor is passed to BLAS)."""
    rest = np.empty((Vt.shape[0] - rank, Vt.shape[1])).T
    rest[:, :] = np.ascontiguousarray(Vt)[rank:].T
    return rest


@kernel
def _times_z(Z, Z_transposed, fortran, B):
    """Z @ B, Z held as the C-ordered Z or (fortran) as Z_transposed' (Fortran order)."""
    if fortran:
        return np.dot(Z_transposed.T, B)
    return np.dot(Z, B)


@kernel
def _z_times_vector(Z, Z_transposed, fortran, x):
    if fortran:
        return _matvec(Z_transposed.T, x)
    return _matvec(Z, x)


@kernel
def _level_qp(k, E, residual, A, a, Z, Z_transposed, fortran, identity, y, G, h,
              violation_tolerance, rank_tolerance, active_set_tolerance, max_guesses,
              use_warm_start, slots, cursor):
    """cascade._solve_qp of a level (its own inequality rows A, a, none for an equality-only
    level) on its warm start's active set: y_next, or an empty array where the active set's
    checks fail or the result breaks an inherited row (the Python path then solves the
    cascade, with OSQP where it must). The caller stores y_next as the level's warm start once
    the whole cascade is solved."""
    n = y.shape[0]
    # The Python path's Z_T = Z @ I: Z's values, C-ordered.
    if identity:
        Z_c = np.eye(n)
    elif fortran:
        Z_c = np.ascontiguousarray(Z_transposed.T)
    else:
        Z_c = np.ascontiguousarray(Z)
    r = Z_c.shape[1]
    GZ = np.dot(G, Z_c)
    Gy = _matvec(G, y)
    known_feasible = G.shape[0] == 0 or np.max(Gy - h) <= violation_tolerance
    c = (np.maximum(h, Gy) if known_feasible else h) - Gy
    F = np.dot(A, Z_c)
    f = _matvec(A, y) + a
    z0 = np.zeros(r)
    if use_warm_start:
        slot = find_slot(slots, k, r, A.shape[0], G.shape[0])
        if slot >= 0:
            z0 = _matvec(np.ascontiguousarray(Z_c.T), slots[slot, 5:] - y)
    u = np.empty(r)
    guesses = solve_on_active_set(np.ascontiguousarray(E), residual, F, f, GZ, c, z0,
                                  rank_tolerance, active_set_tolerance, max_guesses, u)
    if guesses <= 0:
        return np.zeros(0)
    y_next = y + _matvec(Z_c, u)
    if max_excess(G, h, y_next) > violation_tolerance:
        return np.zeros(0)
    return y_next


@kernel
def _refuses_deferral(A, a, B, b, y_least_squares, y_next, saturation_tolerance):
    """cascade.CascadeSolver._refuses_deferral: whether the level's QP optimum y_next lies
    above the least-squares bound its deferral assumes, by more than saturation_tolerance
    times max(1, that bound)."""
    bound = 0.0
    objective = 0.0
    if B.shape[0]:
        w = _matvec(B, y_least_squares) + b
        bound = np.dot(w, w)
        w = _matvec(B, y_next) + b
        objective = np.dot(w, w)
    if A.shape[0]:
        v = np.maximum(0.0, _matvec(A, y_next) + a)
        objective += np.dot(v, v)
    return objective - bound > saturation_tolerance * max(1.0, bound)


@kernel
def closed_form_cascade(As, a_s, Bs, bs, num_levels, num_variables, lower, upper, rank_tolerance,
                        feasibility_tolerance, violation_tolerance, defer_equalities,
                        statuses, null_space_dims, times, active_set, active_set_tolerance,
                        max_guesses, use_warm_start, slots, cursor, forced_bits,
                        saturation_tolerance, refused):
    """The cascade's closed-form path (module docstring), over the levels' weighted rows.

    Args:
        As, a_s, Bs, bs: Per level, its inequality rows V A (C order), V a, its equality rows
            W B, W b (tuples of kernel_width(num_levels) entries, the first num_levels the
            levels').
        num_levels: The number of levels.
        num_variables: n.
        lower, upper: CascadeOptions.row_norm_range.
        rank_tolerance, feasibility_tolerance, violation_tolerance: CascadeOptions'.
        defer_equalities: CascadeOptions.defer_equalities.
        statuses: Out: each level's status code (CLOSED_FORM, QP, DEFERRED, SKIPPED).
        null_space_dims: Out: the null space each level leaves.
        times: Out: the wall time each level took [s].
        active_set: Solve an equality-only level's QP on its warm start's active set
            (`active_set.py`), as the Python path does first, instead of declining.
        active_set_tolerance, max_guesses: The active-set solve's.
        use_warm_start: CascadeOptions.warm_start.
        slots, cursor: The warm-start table's slots and round-robin cursor
            (`warm_starts.WarmStartTable`), read and written as the Python path does.
        forced_bits: Bit k set where level k's QP is taken at once, not deferred
            (`CascadeOptions.remember_refused_deferrals`); solved on its active set (with
            `active_set`), else declined.
        saturation_tolerance: CascadeOptions'.
        refused: Out, (1,): the bits of the forced levels whose QP optimum refuses their
            deferral (the next solve's forced_bits), where SOLVED.

    Returns:
        (code, values): code SOLVED, or why the Python path must solve the cascade instead
        (values then meaningless); values [y; v_0; w_0; v_1; w_1; ...] with each level's
        slacks max(0, V (A y + a)) and residuals W (B y + b) at the final y.
    """
    n = num_variables
    timespec = np.zeros(2, dtype=np.int64)
    size = n
    num_inequalities = 0
    for k in range(num_levels):
        if not _rows_as_given(As[k], a_s[k], Bs[k], bs[k], lower, upper):
            return ROWS_NEED_PYTHON, np.zeros(0)
        size += As[k].shape[0] + Bs[k].shape[0]
        num_inequalities += As[k].shape[0]
    # The inherited rows G y <= h, stacked level by level.
    G = np.empty((num_inequalities, n))
    h = np.empty(num_inequalities)
    num_inherited = 0
    y = np.zeros(n)
    # Z (n x r) as Z, or as Z_transposed' where the cascade's Z is Fortran-ordered (a QR's null
    # space); identity while Z is the first level's identity.
    Z = np.eye(n)
    Z_transposed = np.zeros((0, n))
    fortran = False
    identity = True
    num_pending = 0
    # The QPs solved, whose warm starts are stored once the cascade is solved (so that a
    # cascade the kernel declines leaves the table as the Python path finds it).
    num_qps = 0
    qp_levels = np.zeros(num_levels, dtype=np.int64)
    qp_null_space_dims = np.zeros(num_levels, dtype=np.int64)
    qp_inequalities = np.zeros(num_levels, dtype=np.int64)
    qp_inherited = np.zeros(num_levels, dtype=np.int64)
    qp_solutions = np.zeros((num_levels, n))
    refused_bits = 0
    for k in range(num_levels):
        start = _now(timespec)
        A, a, B, b = As[k], a_s[k], Bs[k], bs[k]
        r = Z_transposed.shape[0] if fortran else Z.shape[1]
        if r == 0:
            statuses[k] = SKIPPED
            null_space_dims[k] = 0
            times[k] = _now(timespec) - start
            continue
        num_ineq, num_eq = A.shape[0], B.shape[0]
        forced = (forced_bits >> k) & 1
        y_next = y
        status = CLOSED_FORM
        # The null space the level starts from (its QP's, if it needs one).
        Z_entry, Z_transposed_entry, fortran_entry, identity_entry = (
            Z, Z_transposed, fortran, identity)
        E = np.zeros((num_eq, r))
        residual = np.zeros(num_eq)
        meets_inherited = False
        r_next = r
        if num_eq:
            residual = _matvec(B, y) + b
            # (Z is the identity at the first level: E is then B itself, only read.)
            if identity:
                E = B
            elif fortran:
                E = np.dot(B, Z_transposed.T)
            else:
                E = np.dot(B, Z)
            normal_ok = False
            if k == num_levels - 1 and num_ineq == 0:
                normal_ok, factor = _normal_equations(E)
            if normal_ok:
                # A well-conditioned E of full column rank: no null space left.
                step = _matvec(E.T, residual)
                potrs_lower(factor, step)
                y_next = y - _z_times_vector(Z, Z_transposed, fortran, step)
                r_next = 0
                Z = np.zeros((n, 0))
                fortran = False
            else:
                certified, reflectors, tau, T = _row_space(E, rank_tolerance)
                if certified:
                    m = num_eq
                    # factor.RowSpace: Q's last r - m columns, then Q [T'^-1 residual; 0]
                    null_space = np.zeros((r - m, r)).T
                    for i in range(r - m):
                        null_space[m + i, i] = 1.0
                    null_space = _times_q(reflectors, tau, null_space)
                    coefficients = _fortran_copy(T)
                    c = residual.copy()
                    trtrs_upper_transposed(coefficients, c)
                    padded = np.zeros((1, r)).T
                    padded[:m, 0] = c
                    step = _times_q(reflectors, tau, padded)[:, 0].copy()
                    if identity:
                        y_next = y - step
                        Z_transposed = null_space.T.copy()
                        fortran = True
                    else:
                        y_next = y - _z_times_vector(Z, Z_transposed, fortran, step)
                        Z = _times_z(Z, Z_transposed, fortran, null_space)
                        fortran = False
                    r_next = r - m
                else:
                    U, s, Vt = np.linalg.svd(E, full_matrices=True)
                    rank = _svd_rank(s, rank_tolerance)
                    Vt_rows = np.ascontiguousarray(Vt)
                    if rank:
                        left = np.empty((U.shape[0], rank)).T
                        left[:, :] = np.ascontiguousarray(U)[:, :rank].T
                        coefficients = _matvec(left, residual) / s[:rank]
                        right = np.empty((rank, r)).T
                        right[:, :] = Vt_rows[:rank].T
                        y_next = y - _z_times_vector(Z, Z_transposed, fortran,
                                                     _matvec(right, coefficients))
                    Z = _times_z(Z, Z_transposed, fortran,
                                 _trailing_rows_transposed(Vt_rows, rank))
                    fortran = False
                    r_next = r - rank
            identity = False
        # The level's QP (cascade._solve_qp on its active set): where its least-squares
        # step breaks an inherited row and it cannot be deferred, or where it is forced.
        solve_qp = False
        if num_ineq:
            if forced:
                solve_qp = True
            else:
                # cascade._closed_form: deferred, at slack 0 (defer_inequalities).
                status = DEFERRED
        elif num_eq:
            if forced:
                solve_qp = True
            elif max_excess(G[:num_inherited], h[:num_inherited], y_next) <= 0.0:
                meets_inherited = True
            elif defer_equalities and r_next > 0 and k + 1 < num_levels:
                status = DEFERRED
            else:
                solve_qp = True
        if solve_qp:
            if not active_set:
                return NEEDS_QP, np.zeros(0)
            y_least_squares = y_next
            y_next = _level_qp(
                k, E, residual, A, a, Z_entry, Z_transposed_entry, fortran_entry,
                identity_entry, y, G[:num_inherited], h[:num_inherited],
                violation_tolerance, rank_tolerance, active_set_tolerance, max_guesses,
                use_warm_start, slots, cursor)
            if y_next.shape[0] == 0:
                return NEEDS_QP, np.zeros(0)
            status = QP
            if forced and _refuses_deferral(A, a, B, b, y_least_squares, y_next,
                                            saturation_tolerance):
                refused_bits |= 1 << k
            qp_levels[num_qps] = k
            qp_null_space_dims[num_qps] = r
            qp_inequalities[num_qps] = num_ineq
            qp_inherited[num_qps] = num_inherited
            qp_solutions[num_qps] = y_next
            num_qps += 1
        if num_ineq and status == DEFERRED:
            for i in range(num_ineq):
                G[num_inherited + i] = A[i]
                h[num_inherited + i] = -a[i] + feasibility_tolerance
            num_inherited += num_ineq
        elif num_ineq:
            # cascade._pass_down after a QP: a row at a positive slack joins the null space's
            # rows, the others are inherited at their optimal slacks.
            slack = np.maximum(0.0, _matvec(A, y_next) + a)
            num_saturated = 0
            for i in range(num_ineq):
                if slack[i] > saturation_tolerance:
                    num_saturated += 1
            if num_saturated:
                M = np.empty((E.shape[0] + num_saturated, r))
                M[:E.shape[0]] = E
                saturated_rows = np.empty((num_saturated, n))
                row = 0
                for i in range(num_ineq):
                    if slack[i] > saturation_tolerance:
                        saturated_rows[row] = A[i]
                        row += 1
                if identity_entry:
                    M[E.shape[0]:] = np.dot(saturated_rows, np.eye(n))
                elif fortran_entry:
                    M[E.shape[0]:] = np.dot(saturated_rows, Z_transposed_entry.T)
                else:
                    M[E.shape[0]:] = np.dot(saturated_rows, Z_entry)
                _, s_m, Vt_m = np.linalg.svd(M, full_matrices=True)
                rank = _svd_rank(s_m, rank_tolerance)
                Z = _times_z(Z_entry, Z_transposed_entry, fortran_entry,
                             _trailing_rows_transposed(Vt_m, rank))
                fortran = False
                identity = False
                r_next = r - rank
            for i in range(num_ineq):
                if slack[i] <= saturation_tolerance:
                    G[num_inherited] = A[i]
                    h[num_inherited] = slack[i] - a[i] + feasibility_tolerance
                    num_inherited += 1
        if status == DEFERRED:
            num_pending += 1
        if num_pending:
            if (meets_inherited and num_ineq == 0) or max_excess(
                    G[:num_inherited], h[:num_inherited], y_next) <= violation_tolerance:
                num_pending = 0
        y = y_next
        statuses[k] = status
        null_space_dims[k] = r_next
        times[k] = _now(timespec) - start
    if num_pending:
        return DEFERRAL_UNPROVEN, np.zeros(0)
    for index in range(num_qps):
        store_slot(slots, cursor, qp_levels[index], qp_null_space_dims[index],
                   qp_inequalities[index], qp_inherited[index], qp_solutions[index])
    refused[0] = refused_bits
    values = np.empty(size)
    values[:n] = y
    offset = n
    for k in range(num_levels):
        A, a, B, b = As[k], a_s[k], Bs[k], bs[k]
        if A.shape[0]:
            values[offset:offset + A.shape[0]] = np.maximum(0.0, _matvec(A, y) + a)
        offset += A.shape[0]
        if B.shape[0]:
            values[offset:offset + B.shape[0]] = _matvec(B, y) + b
        offset += B.shape[0]
    return SOLVED, values
