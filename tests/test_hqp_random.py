"""The cascade against an independent lexicographic formulation on random problems.

The reference solves each level over the whole y (no null spaces, no shortcuts) with Clarabel
(an interior-point solver, not OSQP), imposing every earlier level's optimal residuals as
constraints: W_j (B_j y + b_j) = w_j* (written B_j y = B_j y_j*) and
V_j (A_j y + a_j) <= v_j* (+ REFERENCE_SLACK), rows with v_j* > 0 as equalities. The per-level optimal objectives
|v_k|^2 + |w_k|^2 must agree; y is not unique and is not compared.
"""

import numpy as np
import pytest
from pydrake.solvers import ClarabelSolver, MathematicalProgram, SolverOptions

from drake_hid.hqp import CascadeOptions, CascadeSolver, Level, solve

NUM_PROBLEMS = 240
# Relaxation of the reference's inherited rows (Clarabel's feasibility is about 1e-8).
REFERENCE_SLACK = 1e-9
# |f_cascade - f_reference| <= OBJECTIVE_TOL * (1 + |f_reference|), per level.
OBJECTIVE_TOL = 1e-5


def random_problem(seed):
    """2-5 levels on n = 4..12 variables, with conflicting inequalities, dependent rows and
    random weights; returns (levels, n)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(4, 13))
    levels = []
    for index in range(int(rng.integers(2, 6))):
        num_eq = int(rng.integers(0, max(1, n // 2) + 1))
        num_ineq = int(rng.integers(0, 7))
        B = rng.normal(size=(num_eq, n))
        b = rng.normal(size=num_eq)
        A = rng.normal(size=(num_ineq, n))
        # Positive offsets are violated at y = 0; the spread makes some of them active.
        a = rng.normal(size=num_ineq) + rng.uniform(-1.0, 1.0)
        if num_ineq and rng.random() < 0.35:
            # A conflicting pair: r y + c1 <= 0 and -r y + c2 <= 0 with c1 + c2 > 0.
            row = rng.normal(size=n)
            c = rng.uniform(0.2, 2.0, size=2)
            A = np.vstack([A, row, -row])
            a = np.concatenate([a, c])
        if num_eq and rng.random() < 0.35:
            # Dependent rows: a duplicate with a different offset and a combination.
            combo = rng.normal(size=num_eq) @ B
            B = np.vstack([B, B[0], combo])
            b = np.concatenate([b, [b[0] + rng.normal()], [rng.normal()]])
        if A.shape[0] and rng.random() < 0.3:
            A = np.vstack([A, 2.0 * A[0]])
            a = np.concatenate([a, [2.0 * a[0] + rng.uniform(0.0, 1.0)]])
        weights_ineq = rng.uniform(0.5, 2.0, size=A.shape[0]) if rng.random() < 0.4 else None
        weights_eq = rng.uniform(0.5, 2.0, size=B.shape[0]) if rng.random() < 0.4 else None
        levels.append(Level(
            A=A if A.shape[0] else None, a=a if A.shape[0] else None,
            B=B if B.shape[0] else None, b=b if B.shape[0] else None,
            name=f"level{index}", weights_ineq=weights_ineq, weights_eq=weights_eq))
    return levels, n


def reference_objectives(levels, n):
    """Per-level optimal objectives of the lexicographic problem, each level solved over all of y
    with Clarabel and the earlier levels' optimal residuals as constraints."""
    solver = ClarabelSolver()
    options = SolverOptions()
    for name in ("tol_feas", "tol_gap_abs", "tol_gap_rel"):
        options.SetOption(ClarabelSolver.id(), name, 1e-9)
    inherited = []
    objectives = []
    for level in levels:
        Aw, aw = level.weighted_inequalities(n)
        Bw, bw = level.weighted_equalities(n)
        m_i = Aw.shape[0]
        prog = MathematicalProgram()
        y = prog.NewContinuousVariables(n, "y")
        v = prog.NewContinuousVariables(m_i, "v")
        hessian = np.zeros((n + m_i, n + m_i))
        hessian[:n, :n] = 2.0 * Bw.T @ Bw
        hessian[n:, n:] = 2.0 * np.eye(m_i)
        gradient = np.concatenate([2.0 * Bw.T @ bw, np.zeros(m_i)])
        prog.AddQuadraticCost(hessian, gradient, float(bw @ bw), np.concatenate([y, v]),
                              is_convex=True)
        if m_i:
            prog.AddLinearConstraint(np.hstack([Aw, -np.eye(m_i)]), np.full(m_i, -np.inf), -aw,
                                     np.concatenate([y, v]))
        for matrix, lower, upper in inherited:
            prog.AddLinearConstraint(matrix, lower, upper, y)
        result = solver.Solve(prog, None, options)
        if not result.is_success():
            # Tight tolerances occasionally stall on thin feasible sets; Clarabel's defaults.
            result = solver.Solve(prog)
        if not result.is_success():
            # Clarabel's static regularisation can fail on exactly dependent equality rows.
            options.SetOption(ClarabelSolver.id(), "static_regularization_constant", 1e-7)
            result = solver.Solve(prog, None, options)
        assert result.is_success(), f"reference failed at {level.name}: {result.get_solution_result()}"
        y_star = result.GetSolution(y)
        v_star = np.maximum(0.0, Aw @ y_star + aw)
        w_star = Bw @ y_star + bw
        objectives.append(float(v_star @ v_star + w_star @ w_star))
        if m_i:
            # Rows with positive optimal slack hold with equality on the optimal set (else the
            # objective would be below its minimum); imposing that keeps Clarabel well posed.
            tight = v_star > 1e-6
            if np.any(tight):
                value = Aw[tight] @ y_star
                inherited.append((Aw[tight], value, value))
            if np.any(~tight):
                inherited.append((Aw[~tight], np.full(int(np.sum(~tight)), -np.inf),
                                  v_star[~tight] - aw[~tight] + REFERENCE_SLACK))
        if Bw.shape[0]:
            # Exactly B_j y = B_j y_j*: consistent even when B_j has dependent rows.
            inherited.append((Bw, Bw @ y_star, Bw @ y_star))
    return np.array(objectives)


def cascade_objectives(solution):
    return np.array([level.objective for level in solution.levels])


STATISTICS = {"backtracked": 0, "deferred_kept": 0, "nonzero_slack_levels": 0,
              "forced_again": 0}


@pytest.mark.parametrize("seed", range(NUM_PROBLEMS))
def test_cascade_matches_independent_lexicographic_reference(seed):
    """Per-level optimal objectives |v_k|^2 + |w_k|^2 of the cascade, with deferral on and off,
    equal the whole-y Clarabel reference within OBJECTIVE_TOL (relative + absolute); slacks are
    >= 0 and y is finite. So does a second solve by the same solver, which takes at once the
    QPs of the levels whose deferral the first found wrong (remember_refused_deferrals)."""
    levels, n = random_problem(seed)
    expected = reference_objectives(levels, n)
    persistent = CascadeSolver(n)
    persistent.solve(levels)
    forced = persistent.warm_starts.forced_levels
    STATISTICS["forced_again"] += len(forced)
    second = persistent.solve(levels)
    for k in forced:
        assert second.levels[k].status == "qp", f"seed {seed}: level {k} was to be forced"
    for defer, solution in ((True, None), (False, None), ("again", second)):
        if solution is None:
            solution = solve(levels, n, options=CascadeOptions(defer_inequalities=defer))
        assert solution.success
        assert np.all(np.isfinite(solution.y))
        got = cascade_objectives(solution)
        np.testing.assert_array_less(
            np.abs(got - expected), OBJECTIVE_TOL * (1.0 + np.abs(expected)),
            err_msg=f"seed {seed} defer={defer}: cascade {got} vs reference {expected}, "
                    f"statuses {[level.status for level in solution.levels]}")
        for level, level_solution in zip(levels, solution.levels):
            assert np.all(level_solution.v >= 0.0)
            if defer is True and level.num_inequalities:
                if level_solution.status == "qp":
                    STATISTICS["backtracked"] += 1
                elif level_solution.status == "deferred":
                    STATISTICS["deferred_kept"] += 1
        STATISTICS["nonzero_slack_levels"] += int(np.sum(
            [level.v.size and level.v.max() > 1e-3 for level in solution.levels]))


def test_random_set_exercises_every_path():
    """The random set is not trivial: it contains levels with non-zero slacks, deferred levels
    kept, deferred levels proven wrong and re-solved, and levels whose deferral a second solve
    refused at once (counts over the seeds above)."""
    for seed in range(40):
        levels, n = random_problem(seed)
        solution = solve(levels, n, options=CascadeOptions(defer_inequalities=True))
        for level, level_solution in zip(levels, solution.levels):
            if level.num_inequalities and level_solution.status == "qp":
                STATISTICS["backtracked"] += 1
            if level_solution.status == "deferred":
                STATISTICS["deferred_kept"] += 1
            if level_solution.v.size and level_solution.v.max() > 1e-3:
                STATISTICS["nonzero_slack_levels"] += 1
        persistent = CascadeSolver(n)
        persistent.solve(levels)
        STATISTICS["forced_again"] += len(persistent.warm_starts.forced_levels)
    assert STATISTICS["backtracked"] > 0
    assert STATISTICS["deferred_kept"] > 0
    assert STATISTICS["nonzero_slack_levels"] > 0
    assert STATISTICS["forced_again"] > 0
