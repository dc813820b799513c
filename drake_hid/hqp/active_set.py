"""A level's QP solved exactly on a guessed active set, with its optimality conditions checked.

A level's QP (`program.LevelProgram`), with its slacks eliminated, is::

    min_u  |E u + e|^2 + |max(0, F u + f)|^2   s.t.  C u <= c

(F, f the level's inequality rows divided by their slack factors; C, c the inherited rows). It is
convex, so a point that meets its KKT conditions is optimal. On a guess of which own rows have a
positive slack (P) and which inherited rows hold with equality (Q), the problem becomes the
least-squares problem ``min |E u + e|^2 + |F_P u + f_P|^2 s.t. C_Q u = c_Q``. Of Q only rows
independent of the ones before them are kept, the most violated first (rows such as a foot's
normal-force bound and its CoP bounds can be dependent, and then their bounds are inconsistent
as equalities; a dropped row is still checked as an inequality). The guess is right, and the
point optimal, when

- every own row is on its guessed side: F_i u + f_i >= 0 in P, <= 0 outside it (then the
  least-squares objective is the level's objective and its gradient the level's gradient);
- every inherited row holds: C u <= c;
- the multipliers of Q are >= 0 and the Lagrangian is stationary.

Each is checked to `tolerance` (rows of unit scale: the cascade rescales them). A wrong guess is
mended a few times as a primal-dual active-set method does (violated rows join Q, rows with a
negative multiplier leave it, own rows take the side they are on); where the checks still fail
the caller solves the QP with OSQP.

The guess comes from the level's warm start (its previous solution, projected onto this call's
affine set): a control loop's consecutive ticks mostly keep their active set. Among the optimal
points (where the objective leaves directions free) the one nearest that start is taken; the
cascade's lower levels choose along those directions in either case.
"""

import math

import numpy as np

from drake_hid.compiled import kernel

# Guesses before the caller's OSQP takes over.
MAX_GUESSES = 8


@kernel
def _select_rows(C, violation, candidates, rank_tolerance, basis, triangle, selected):
    """Greedy Gram-Schmidt over the candidate rows of C, most violated first: fills `basis`
    (orthonormal rows spanning the chosen rows), `triangle` (lower triangular, C_S = L basis)
    and `selected` (their row indices); returns how many were chosen."""
    order = np.argsort(-violation[candidates])
    count = 0
    r = C.shape[1]
    for position in range(order.shape[0]):
        i = candidates[order[position]]
        if count == r:
            break
        row = C[i].copy()
        norm0 = math.sqrt(np.dot(row, row))
        if norm0 == 0.0:
            continue
        coefficients = np.zeros(count)
        for _ in range(2):  # twice is enough (Kahan, Parlett)
            for j in range(count):
                projection = np.dot(basis[j], row)
                coefficients[j] += projection
                row -= projection * basis[j]
        norm = math.sqrt(np.dot(row, row))
        if norm <= rank_tolerance * max(1.0, norm0):
            continue
        basis[count] = row / norm
        triangle[count, :count] = coefficients
        triangle[count, count] = norm
        selected[count] = i
        count += 1
    return count


@kernel
def solve_on_active_set(E, e, F, f, C, c, u0, rank_tolerance, tolerance, max_guesses, u):
    """Solves min |E u + e|^2 + |max(0, F u + f)|^2 s.t. C u <= c from the start u0.

    Args:
        E, e: The level's equality rows on its null space, shapes (m_e, r), (m_e,).
        F, f: Its inequality rows (divided by their slack factors), (m_i, r), (m_i,).
        C, c: The inherited rows, (p, r), (p,).
        u0: The start, whose active sets are the first guess, (r,).
        rank_tolerance: Relative threshold of the row selection and the least squares.
        tolerance: Of every check (rows of unit scale).
        max_guesses: Guesses before giving up.
        u: Output, (r,): the optimum where the return value is > 0.

    Returns:
        The number of guesses it took, or its negative where none passed its checks.
    """
    r = u0.shape[0]
    m_e = E.shape[0]
    m_i = F.shape[0]
    p = C.shape[0]
    own = F @ u0 + f
    positive = own > 0.0
    inherited = C @ u0 - c
    active = inherited > -tolerance
    basis = np.zeros((r, r))
    triangle = np.zeros((r, r))
    selected = np.zeros(r, dtype=np.int64)
    for guess in range(1, max_guesses + 1):
        # The chosen rows of Q: u_c, the point of {C_S u = c_S} nearest u0.
        count = 0
        if p:
            count = _select_rows(C, inherited, np.flatnonzero(active), rank_tolerance,
                                 basis, triangle, selected)
        u_c = u0.copy()
        if count:
            residual = np.empty(count)
            for j in range(count):
                residual[j] = c[selected[j]] - np.dot(C[selected[j]], u0)
            # C_S = L B (B orthonormal rows): the least-norm step is B' L^-1 residual.
            coefficients = np.linalg.solve(triangle[:count, :count], residual)
            u_c += basis[:count].T @ coefficients
        # The least-squares rows, projected onto the null space of C_S: A (I - B'B).
        num_positive = int(np.sum(positive))
        A = np.empty((m_e + num_positive, r))
        b = np.empty(m_e + num_positive)
        A[:m_e] = E
        b[:m_e] = e
        row = m_e
        for i in range(m_i):
            if positive[i]:
                A[row] = F[i]
                b[row] = f[i]
                row += 1
        AP = A.copy()
        if count:
            AP -= (A @ basis[:count].T) @ basis[:count]
        u[:] = u_c
        if A.shape[0] and count < r:
            # The least-norm least-squares step, its rank decided against A's own scale (A P
            # may be all rounding where the rows leave nothing free).
            U, s, Vt = np.linalg.svd(AP, full_matrices=False)
            threshold = rank_tolerance * max(1.0, math.sqrt(np.sum(A * A)))
            rank = 0
            for value in s:
                if value > threshold:
                    rank += 1
            if rank:
                step = Vt[:rank].T @ ((U[:, :rank].T @ -(A @ u_c + b)) / s[:rank])
                if count:
                    step -= basis[:count].T @ (basis[:count] @ step)
                u += step
        # Stationarity: the gradient of the least-squares objective lies in the rows' span.
        gradient = 2.0 * (A.T @ (A @ u + b))
        scale = max(1.0, np.max(np.abs(gradient)) if r else 0.0)
        mu = np.zeros(count)
        if count:
            projected = basis[:count] @ gradient
            # C_S' mu = -gradient: L' mu = -B gradient.
            mu = np.linalg.solve(triangle[:count, :count].T, -projected)
            gradient = gradient - basis[:count].T @ projected
        if r and np.max(np.abs(gradient)) > tolerance * scale:
            return -guess
        # The checks.
        own = F @ u + f
        inherited = C @ u - c
        passed = True
        for i in range(m_i):
            if (positive[i] and own[i] < -tolerance) or (not positive[i] and own[i] > tolerance):
                passed = False
        for i in range(p):
            if inherited[i] > tolerance:
                passed = False
        mu_scale = max(1.0, np.max(np.abs(mu)) if count else 0.0)
        for j in range(count):
            if mu[j] < -tolerance * mu_scale:
                passed = False
        if passed:
            return guess
        # The next guess: own rows on the side they are on; violated inherited rows join Q,
        # rows with a negative multiplier leave it.
        positive = own > 0.0
        for i in range(p):
            if inherited[i] > tolerance:
                active[i] = True
        for j in range(count):
            if mu[j] < -tolerance * mu_scale:
                active[selected[j]] = False
    return -max_guesses
