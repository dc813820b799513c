"""A level's QP solved on its active set (`drake_hid.hqp.active_set`) against Clarabel.

The reference solves the same level QP, min |E u + e|^2 + |v|^2 s.t. F u + f <= v, C u <= c, with
Clarabel (an interior-point solver) at tolerances of 1e-11. The active-set solve must either
decline (a negative return) or give a point whose objective is Clarabel's to 1e-8 relative and
that meets every inherited row to 1e-9.
"""

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from drake_hid.hqp import CascadeOptions, CascadeSolver, Level
from drake_hid.hqp.active_set import MAX_GUESSES, solve_on_active_set

OBJECTIVE_TOL = 1e-8
ROW_TOL = 1e-9


def reference(E, e, F, f, C, c):
    """(u, objective) by Clarabel, or None where it finds no solution."""
    r = E.shape[1]
    m = F.shape[0]
    program = MathematicalProgram()
    u = program.NewContinuousVariables(r)
    v = program.NewContinuousVariables(m)
    hessian = np.zeros((r + m, r + m))
    hessian[:r, :r] = 2 * E.T @ E
    hessian[r:, r:] = 2 * np.eye(m)
    program.AddQuadraticCost(hessian, np.r_[2 * E.T @ e, np.zeros(m)], float(e @ e),
                             np.r_[u, v], is_convex=True)
    if m:
        program.AddLinearConstraint(np.hstack([F, -np.eye(m)]), np.full(m, -np.inf), -f,
                                    np.r_[u, v])
    if C.shape[0]:
        program.AddLinearConstraint(C, np.full(C.shape[0], -np.inf), c, u)
    options = SolverOptions()
    for name in ("tol_feas", "tol_gap_abs", "tol_gap_rel", "tol_ktratio"):
        options.SetOption(ClarabelSolver.id(), name, 1e-11)
    result = ClarabelSolver().Solve(program, None, options)
    if not result.is_success():
        return None
    return result.GetSolution(u), result.get_optimal_cost()


def objective(E, e, F, f, u):
    return float(np.sum((E @ u + e) ** 2) + np.sum(np.maximum(0.0, F @ u + f) ** 2))


def random_level(seed):
    """A feasible level: E (m_e x r) possibly rank-deficient, own rows F, inherited rows C met
    by a random point, some of them dependent (a duplicate with a tighter bound, a sum)."""
    rng = np.random.default_rng(seed)
    r = int(rng.integers(2, 15))
    m_e = int(rng.integers(0, r + 3))
    E = rng.normal(size=(m_e, r))
    if m_e > 1 and rng.random() < 0.3:
        E[-1] = E[0]
    e = rng.normal(size=m_e) * 3
    m_i = int(rng.integers(0, 6))
    F = rng.normal(size=(m_i, r))
    f = rng.normal(size=m_i)
    p = int(rng.integers(0, 3 * r))
    C = rng.normal(size=(p, r))
    inside = rng.normal(size=r)
    c = C @ inside + rng.uniform(0.0, 1.0, size=p)
    if p > 2 and rng.random() < 0.5:
        C = np.vstack([C, C[0], C[1] + C[2]])
        c = np.r_[c, c[0] + rng.uniform(0.0, 0.01), c[1] + c[2] + rng.uniform(0.0, 0.01)]
    return E, e, F, f, C, c


@pytest.mark.parametrize("start", ["optimum", "perturbed", "zero"])
def test_active_set_solve_is_optimal_or_declines(start):
    """On 200 random feasible levels, started at Clarabel's optimum, near it, or at zero: every
    answer is optimal (Clarabel's objective to 1e-8 relative, inherited rows met to 1e-9). From
    the optimum (its active set the right guess) every level is solved, nearly all in one guess;
    from farther the guesses run out on some, which OSQP then solves (122 and 91 of 200 were
    solved when this was written)."""
    solved = first_guess = 0
    for seed in range(200):
        E, e, F, f, C, c = random_level(seed)
        found = reference(E, e, F, f, C, c)
        assert found is not None
        u_ref, f_ref = found
        rng = np.random.default_rng(1000 + seed)
        u0 = {"optimum": u_ref, "perturbed": u_ref + 1e-3 * rng.normal(size=u_ref.shape),
              "zero": np.zeros_like(u_ref)}[start]
        u = np.empty_like(u_ref)
        guesses = solve_on_active_set(E, e, F, f, C, c, u0, 1e-9, ROW_TOL, MAX_GUESSES, u)
        if guesses < 0:
            continue
        solved += 1
        first_guess += guesses == 1
        assert abs(objective(E, e, F, f, u) - f_ref) <= OBJECTIVE_TOL * (1 + abs(f_ref))
        if C.shape[0]:
            assert np.max(C @ u - c) <= ROW_TOL
    if start == "optimum":
        assert solved == 200 and first_guess >= 190
    else:
        assert solved >= 50


def test_infeasible_rows_are_declined():
    """Rows no point meets (u0 <= -1 and -u0 <= -1) are never called solved."""
    E, e = np.eye(2), np.ones(2)
    F, f = np.zeros((0, 2)), np.zeros(0)
    C = np.array([[1.0, 0.0], [-1.0, 0.0]])
    c = np.array([-1.0, -1.0])
    u = np.empty(2)
    for u0 in (np.zeros(2), np.array([-1.0, 0.0]), np.array([1.0, 0.0])):
        assert solve_on_active_set(E, e, F, f, C, c, u0, 1e-9, ROW_TOL, MAX_GUESSES, u) < 0


def test_cascade_with_active_sets_matches_osqp_alone():
    """A persistent cascade over 60 drifting ticks (as a control loop sees them) gives the same
    y with the active-set solve as with OSQP alone (to OSQP's accuracy, 1e-5), and solves most
    of its QPs without OSQP."""
    rng = np.random.default_rng(7)
    n = 8
    base = [rng.normal(size=(6, n)), rng.normal(size=6) + 0.5, rng.normal(size=(3, n)),
            rng.normal(size=3), rng.normal(size=(n, n))]
    with_active_set = CascadeSolver(n, CascadeOptions(defer_inequalities=False))
    osqp_alone = CascadeSolver(n, CascadeOptions(defer_inequalities=False, active_set=False,
                                                 eps_abs=1e-9, eps_rel=1e-9))
    for tick in range(60):
        drift = 0.02 * tick
        levels = [Level(A=base[0], a=base[1] + drift, B=base[2], b=base[3] - drift, name="one"),
                  Level(B=base[4], b=np.full(n, drift), name="two")]
        ours = with_active_set.solve(levels)
        theirs = osqp_alone.solve(levels)
        np.testing.assert_allclose(ours.y, theirs.y, atol=1e-5)
    assert with_active_set.num_active_set_solves >= 50
    assert osqp_alone.num_active_set_solves == 0
