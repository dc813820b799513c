"""A level's QP as a persistent MathematicalProgram, updated in place and solved with OSQP."""

from __future__ import annotations

import numpy as np
from pydrake.solvers import ClarabelSolver, MathematicalProgram, OsqpSolver, SolutionResult


class LevelProgram:
    """The QP of one level for one problem shape, built once and updated in place.

    Decision variables x = [u (r); v (m_i)]. With E = W B Z (m_e, r), e = W (B y0 + b),
    F = D V A Z (m_i, r), f = D V (A y0 + a) (D = diag(slack_factors), the rows' rescaling,
    identity unless given), and the inherited rows G y <= h (p rows)::
        min_x  |v|^2 + |E u + e|^2  =  0.5 x' [[2 E'E, 0], [0, 2 I]] x + [2 E'e; 0]' x + |e|^2
        s.t.   [[F, -D], [G Z, 0]] x <= [-f; h - G y0]

    Attributes:
        num_null_space: r, the dimension of u.
        num_inequalities: m_i, the dimension of v.
        num_inherited: p, the number of inherited rows.
    """

    def __init__(self, num_null_space: int, num_inequalities: int, num_inherited: int):
        self.num_null_space = num_null_space
        self.num_inequalities = num_inequalities
        self.num_inherited = num_inherited
        num_x = num_null_space + num_inequalities
        self.prog = MathematicalProgram()
        self.x = self.prog.NewContinuousVariables(num_x, "x")
        self._hessian = np.zeros((num_x, num_x))
        self._hessian[num_null_space:, num_null_space:] = 2.0 * np.eye(num_inequalities)
        self._gradient = np.zeros(num_x)
        self.cost = self.prog.AddQuadraticCost(
            self._hessian, self._gradient, 0.0, self.x, is_convex=True)
        num_rows = num_inequalities + num_inherited
        self._matrix = np.zeros((num_rows, num_x))
        # Where the slacks' coefficients -D sit in the constraint matrix.
        self._slack_entries = (np.arange(num_inequalities),
                               num_null_space + np.arange(num_inequalities))
        self._slacks_rescaled = False
        if num_inequalities:
            self._matrix[self._slack_entries] = -1.0
        self._lower = np.full(num_rows, -np.inf)
        self._upper = np.zeros(num_rows)
        self.constraint = None
        if num_rows:
            self.constraint = self.prog.AddLinearConstraint(
                self._matrix, self._lower, self._upper, self.x)
        # Solves that OSQP left without a verdict and the fallback solver finished.
        self.num_fallbacks = 0

    def update(self, E, e, F, f, GZ, h_minus_Gy0, slack_factors=None):
        """Writes this call's coefficients into the program (shapes must match the build);
        slack_factors (m_i,) is D, None for the identity."""
        r = self.num_null_space
        m_i = self.num_inequalities
        self._hessian[:r, :r] = 2.0 * (E.T @ E)
        self._gradient[:r] = 2.0 * (E.T @ e)
        self.cost.evaluator().UpdateCoefficients(
            self._hessian, self._gradient, 0.0, is_convex=True)
        if self.constraint is not None:
            if m_i:
                self._matrix[:m_i, :r] = F
                self._upper[:m_i] = -f
                if slack_factors is not None:
                    self._matrix[self._slack_entries] = -slack_factors
                    self._slacks_rescaled = True
                elif self._slacks_rescaled:
                    self._matrix[self._slack_entries] = -1.0
                    self._slacks_rescaled = False
            if self.num_inherited:
                self._matrix[m_i:, :r] = GZ
                self._upper[m_i:] = h_minus_Gy0
            self.constraint.evaluator().UpdateCoefficients(
                self._matrix, self._lower, self._upper)

    def solve(self, solver: OsqpSolver, solver_options, initial_guess, fallback=None):
        """Solves with OSQP; if OSQP stops without a verdict (iteration limit, inaccurate) and a
        fallback solver is given, solves the same program with it.

        Returns:
            (x or None, status text, iterations, primal_infeasible): x is None unless solved.
        """
        result = solver.Solve(self.prog, initial_guess, solver_options)
        details = result.get_solver_details()
        iterations = int(details.iter)
        solution_result = result.get_solution_result()
        status = f"{solution_result.name} (osqp status_val {details.status_val})"
        # OSQP_SOLVED_INACCURATE (2) counts as success in Drake; it is not accurate enough here.
        undecided = not result.is_success() or int(details.status_val) == 2
        if (undecided and fallback is not None
                and solution_result != SolutionResult.kInfeasibleConstraints):
            self.num_fallbacks += 1
            result = fallback.Solve(self.prog)
            solution_result = result.get_solution_result()
            status += f"; fallback {fallback.solver_id().name()}: {solution_result.name}"
        if not result.is_success():
            infeasible = solution_result == SolutionResult.kInfeasibleConstraints
            return None, status, iterations, infeasible
        x = result.get_x_val()
        if not np.all(np.isfinite(x)):
            return None, status + " non-finite solution", iterations, False
        return x, status, iterations, False
