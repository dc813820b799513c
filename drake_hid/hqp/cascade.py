"""The strict cascade of QPs (de Lasa 2010, Kanoun / Mansard), with exact shortcuts.

Level k minimises ``|v_k|^2 + |W_k (B_k y + b_k)|^2`` s.t. ``V_k (A_k y + a_k) <= v_k`` over
``y = y*_{k-1} + Z_{k-1} u``, keeping every earlier level's inequalities at their optimal slacks
(``V_j (A_j y + a_j) <= v_j* + feasibility_tolerance``). ``Z_k = Z_{k-1} N(W_k B_k Z_{k-1})`` is an
orthonormal basis from an SVD.

Shortcuts, each exact:

- Empty null space: the level cannot change y ("skipped").
- Equalities only: the least-squares step ``u = -pinv(W B Z) W (B y + b)`` is optimal when it
  satisfies every inherited inequality (it is the unconstrained optimum), "closed_form";
  otherwise a QP.
- Deferral: a level with inequalities is assumed to reach zero slack together with its own
  least-squares equality optimum. It is passed down with its equalities taken in closed form and
  its inequalities as hard rows (slack 0). The assumption holds iff the set
  {least-squares optima} ∩ {its rows at slack 0} ∩ {inherited rows} is not empty; then that set
  is exactly the level's optimal set (its objective sits at its lower bound). Any later y that meets
  all rows proves the set non-empty ("deferred" confirmed). A later QP that OSQP finds infeasible
  (or fails, or whose result violates the rows), or a final y that violates them, means some
  unconfirmed deferred level was wrong: the cascade returns to the latest one, solves it as a QP
  and continues from there. Each return forces one more QP, so at most one per level. A level
  whose forced QP's optimum lies clearly above its least-squares bound (its deferral was
  wrong) is solved as a QP at once in the next call too, until it no longer does
  (`remember_refused_deferrals`; the flags live in the warm-start table, so in the Context).
- Equality deferral: an equality-only level whose least-squares step breaks an inherited row is
  deferred the same way, its least-squares set (the step plus the null space of its rows)
  passed down in place of its constrained optimum. The assumption holds iff that set meets the
  inherited rows; then the level's constrained optimum is its unconstrained one and the two
  optimal sets coincide. It is proven, or sent back to a QP, exactly as above. (On single
  support this took the motion level's QP from every tick to 6 % of them.)

All of these run, over all levels at once, in one compiled kernel (`closed_form.py`) that makes
the same decisions with the same rounding, and solves on their active sets the QPs of
equality-only levels and of levels whose deferral was refused; where a tick needs OSQP or a
backtrack, `CascadeSolver.solve` solves it by the Python path below from the start.
"""

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Union

import numpy as np
from pydrake.solvers import ClarabelSolver, OsqpSolver, SolutionResult, SolverOptions

from drake_hid.errors import HqpError, ScenarioError
from drake_hid.hqp.active_set import MAX_GUESSES, solve_on_active_set
from drake_hid.hqp.closed_form import (KERNEL_LEVELS, QP, SOLVED, STATUS_NAMES,
                                       closed_form_cascade, kernel_width)
from drake_hid.hqp.factor import NormalEquations, full_row_rank, well_conditioned_normal_equations
from drake_hid.hqp.kernels import max_excess
from drake_hid.hqp.level import HqpSolution, Level, LevelSolution
from drake_hid.hqp.program import LevelProgram
from drake_hid.hqp.warm_starts import FORCED_LEVELS, WarmStartTable
from drake_hid.validation import check_integer, check_number


# Every check of a QP solved on its active set (rows of unit scale): far inside OSQP's eps.
ACTIVE_SET_TOLERANCE = 1e-9

# The OSQP 1.x setting names Drake 1.51's OsqpSolver recognises (it rejects any other name, at
# the first Solve, with a RuntimeError); integer settings must be Python ints.
OSQP_OPTION_NAMES = (
    "adaptive_rho", "adaptive_rho_fraction", "adaptive_rho_interval", "adaptive_rho_tolerance",
    "allocate_solution", "alpha", "cg_max_iter", "cg_tol_fraction", "cg_tol_reduction",
    "check_dualgap", "check_termination", "delta", "device", "eps_abs", "eps_dual_inf",
    "eps_prim_inf", "eps_rel", "max_iter", "polish_refine_iter", "polishing", "profiler_level",
    "rho", "rho_is_vec", "scaled_termination", "scaling", "sigma", "time_limit", "verbose",
    "warm_starting",
)


@dataclass
class CascadeOptions:
    """Options of the cascade.

    Attributes:
        defer_inequalities: Pass levels with inequalities down unsolved (slack 0) and solve them
            only when a later level proves the assumption wrong. Exact either way.
        use_closed_form: Use least-squares steps where they are provably optimal. False forces a
            QP at every level with a non-empty null space (for benchmarks and checks).
        precondition: Change a level's QP variables so that its equality rows' Hessian is the
            identity (singular values below 1e-3 of the largest are scaled as that floor).
        row_norm_range: (lower, upper). The tolerances below are absolute, in the units of the
            (weighted) rows, so they mean something only for rows of ordinary scale. Rows whose
            2-norm lies in [lower, upper] are used exactly as given. Outside it (a row scaled by
            1e-12, say, which the tolerances would let through unenforced): a level whose
            longest row is outside is first multiplied by a power of two that brings that row to
            a norm in [0.5, 1) (exact, and the level's optimal set is unchanged); a row still
            outside is then divided by its norm wherever the cascade tests or enforces it (its
            tolerances, its rank, its inherited bounds, its QP constraint), while the level's
            objective keeps its weight. Reported slacks and residuals (LevelSolution v, w) are
            in the units given. Zero rows are left as they are: one with a > 0 keeps the slack
            a, one with a <= 0 is met. (1, 1) normalises every row.
        rank_tolerance: A singular value s of W B Z (its rows rescaled as above) counts as
            nonzero when s > rank_tolerance * max(1, s_max).
        feasibility_tolerance: Added to every inherited bound: later levels keep
            V_j (A_j y + a_j) <= v_j* + feasibility_tolerance (weighted row units, rows rescaled
            as above).
        saturation_tolerance: After a QP, an inequality row with slack v_i* above this holds with
            equality on the level's optimal set; it is added to the null-space rows (exact, and
            much better conditioned than an inequality kept at v_i*).
        violation_tolerance: A QP result (or the final y) may exceed an inherited bound by this
            much before it counts as violating it (covers OSQP's eps). None (the default):
            max(1e-6, 10 eps_abs), since an OSQP answer meets its rows (of unit scale) to about
            eps_abs and only a violation well beyond that means it is wrong
            (`violation_bound`).
        eps_abs: OSQP absolute tolerance.
        eps_rel: OSQP relative tolerance.
        max_iter: OSQP iteration limit.
        polishing: OSQP solution polishing.
        warm_start: Start OSQP from the previous call's solution of the same level, projected onto
            this call's affine set.
        active_set: Solve a level's QP first on the active set of that start, exactly, with its
            optimality conditions checked (`active_set.py`); OSQP where they fail.
        remember_refused_deferrals: Where a solve found a level's deferral wrong (its QP's
            optimal objective above the least-squares bound the deferral assumes, by more than
            saturation_tolerance times max(1, that bound)), the next solve takes that level's
            QP at once instead of deferring it first (single support's deferrals fail in runs
            of consecutive ticks, each failure costing a QP that proves the deferred rows
            infeasible). Exact either way.
        raise_on_failure: Raise HqpError when a level cannot be solved; if False, return
            success=False with y from the levels above the failed one.
    """

    defer_inequalities: bool = True
    # An equality-only level whose least-squares step breaks an inherited inequality is passed
    # down as if that step were its optimum (its least-squares set as the null space), a
    # deferral like the one above: a later y that meets every row proves it; otherwise the
    # cascade returns and solves the level's QP. Exact either way.
    defer_equalities: bool = True
    use_closed_form: bool = True
    precondition: bool = False
    row_norm_range: List[float] = field(default_factory=lambda: [1e-5, 1e5])
    rank_tolerance: float = 1e-9
    feasibility_tolerance: float = 1e-7
    violation_tolerance: Optional[float] = None
    saturation_tolerance: float = 1e-6
    eps_abs: float = 1e-7
    eps_rel: float = 1e-7
    max_iter: int = 4000
    polishing: bool = True
    warm_start: bool = True
    active_set: bool = True
    remember_refused_deferrals: bool = True
    raise_on_failure: bool = True
    # When OSQP stops without a verdict (iteration limit or "solved inaccurate", typical of thin
    # feasible strips between nearly opposite rows), re-solve that level's program with Clarabel.
    fallback_to_clarabel: bool = True
    # Extra OSQP options by OSQP 1.x name (one of OSQP_OPTION_NAMES; ints must be Python ints).
    osqp_options: Dict[str, Union[int, float, str]] = field(default_factory=dict)

    def __post_init__(self):
        try:
            self.validate()
        except ScenarioError as error:
            raise HqpError(str(error), status="invalid") from None

    def validate(self, key: str = "CascadeOptions") -> None:
        """Raises ScenarioError naming `key` and the field, the value and what is valid (the one
        check of these options: a scenario's `controller.solver` and direct
        construction, where it is an HqpError with status "invalid")."""
        for name in ("rank_tolerance", "feasibility_tolerance", "saturation_tolerance",
                     "eps_rel"):
            check_number(f"{key}.{name}", getattr(self, name), 0.0)
        check_number(f"{key}.eps_abs", self.eps_abs, 0.0, strict=True)
        if self.violation_tolerance is not None:
            check_number(f"{key}.violation_tolerance", self.violation_tolerance, 0.0)
        check_integer(f"{key}.max_iter", self.max_iter)
        bounds = list(self.row_norm_range) if isinstance(self.row_norm_range,
                                                         (list, tuple)) else []
        if not (len(bounds) == 2 and all(isinstance(b, (int, float)) for b in bounds)
                and 0.0 < bounds[0] <= bounds[1] < np.inf):
            raise ScenarioError(f"{key}.row_norm_range must be [lower, upper] with "
                                f"0 < lower <= upper < inf, got {self.row_norm_range}")
        if not isinstance(self.osqp_options, dict):
            raise ScenarioError(f"{key}.osqp_options must be a mapping of OSQP settings, got "
                                f"{type(self.osqp_options).__name__} {self.osqp_options!r}")
        unknown = [name for name in self.osqp_options if name not in OSQP_OPTION_NAMES]
        if unknown:
            raise ScenarioError(
                f"{key}.osqp_options: unknown OSQP setting(s) "
                f"{', '.join(repr(name) for name in unknown)}; valid names (OSQP 1.x, as "
                f"Drake's OsqpSolver takes them): {', '.join(OSQP_OPTION_NAMES)}")

    def violation_bound(self) -> float:
        """The violation tolerance in use: `violation_tolerance`, or max(1e-6, 10 eps_abs)."""
        if self.violation_tolerance is not None:
            return float(self.violation_tolerance)
        return max(1e-6, 10.0 * self.eps_abs)


@dataclass
class _Block:
    """Inherited rows G y <= h of one earlier level."""

    G: np.ndarray
    h: np.ndarray
    level_index: int
    deferred: bool


class _Failure(Exception):
    """A level's QP could not be solved (internal; becomes a backtrack or an HqpError)."""

    def __init__(self, status, iterations, infeasible, max_violation=None):
        super().__init__(status)
        self.status = status
        self.iterations = iterations
        self.infeasible = infeasible
        self.max_violation = max_violation


class _LevelRecord:
    """One level's part of a solve: what the cascade found for it and the factorisation of its
    rows on the current null space. The solver keeps one per level and resets it each call.

    Attributes:
        status: "", "closed_form", "deferred", "qp", "skipped" or "failed" (LevelSolution).
        time_s: Wall time spent on the level [s], summed over the passes a backtrack makes.
        iterations: OSQP iterations, summed likewise.
        null_space_dim: Dimension of the null space the level leaves.
        force_qp: A later level proved the level's deferral wrong, or the previous call did
            (`remember_refused_deferrals`): solve its QP.
        refused: It was forced, and its QP's optimum lies above its least-squares bound
            (`_refuses_deferral`): its deferral would have been wrong.
        entry: (y, Z, blocks, inherited, pending) as the level found them, where a backtrack
            resumes.
        inequalities: The level's inequality CascadeRows of this call.
        equalities: Its equality CascadeRows.
        residual: Bw y + bw at the entry y, shape (m_e,).
        E: Bw Z, shape (m_e, r) (Bw itself when Z is the identity).
        E_rank: E with its rows rescaled where the rank is found on rescaled rows, else E.
        rank: The rank of E_rank.
        Z_next: The null space left for later levels, before any saturated rows join it.
        normal: NormalEquations of E (the last level's shortcut), or None.
        row_space: factor.RowSpace of E (certified full row rank), or None.
        svd: (U, s, Vt) of E_rank where neither shortcut applies, else None.
    """

    __slots__ = ("status", "time_s", "iterations", "null_space_dim", "force_qp", "refused",
                 "entry", "inequalities", "equalities", "residual", "E", "E_rank", "rank", "Z_next",
                 "normal", "row_space", "svd")

    def reset(self, rows):
        self.status = ""
        self.time_s = 0.0
        self.iterations = 0
        self.null_space_dim = 0
        self.force_qp = False
        self.refused = False
        self.entry = None
        self.inequalities, self.equalities = rows


def _stack(blocks, num_variables):
    if not blocks:
        return np.zeros((0, num_variables)), np.zeros(0)
    if len(blocks) == 1:
        return blocks[0].G, blocks[0].h
    return (np.vstack([block.G for block in blocks]),
            np.concatenate([block.h for block in blocks]))


def _null_space(M, Z, rank_tolerance):
    """Z N(M), N(M) an orthonormal basis of the null space of M (shape (rows, r)) by SVD."""
    if M.shape[0] == 0:
        return Z
    _, s, Vt = np.linalg.svd(M, full_matrices=True)
    rank = int(np.sum(s > rank_tolerance * max(1.0, s[0] if s.size else 0.0)))
    return Z @ Vt[rank:].T


def _full_rank_normal_matrix(E, condition_limit=1e-4):
    """Returns E'E if E has full column rank with singular values within a factor
    1/condition_limit of each other, else None.

    The singular values come from E'E's eigenvalues (s^2): their rounding errors are about
    eps s_max^2, far below the limit's condition_limit^2 s_max^2, so the decision is reliable.
    Solving through E'E then costs a relative error of about eps / condition_limit^2 (1e-8).
    """
    if E.shape[0] < E.shape[1] or E.shape[1] == 0:
        return None
    normal = E.T @ E
    if not np.all(np.isfinite(normal)):
        return None
    try:
        eigenvalues = np.linalg.eigvalsh(normal)
    except np.linalg.LinAlgError:
        return None
    if not eigenvalues[0] > condition_limit ** 2 * eigenvalues[-1]:
        return None
    return normal


def _normal_equations(E, condition_limit=1e-4):
    """The normal equations of E (their Cholesky factor) where `_full_rank_normal_matrix`
    accepts E, else None. A conservative bound from the Cholesky factor decides most cases
    without the eigenvalues (`factor.well_conditioned_normal_equations`)."""
    certified = well_conditioned_normal_equations(E, condition_limit)
    if certified is not None:
        return certified
    normal = _full_rank_normal_matrix(E, condition_limit)
    if normal is None:
        return None
    return NormalEquations.factor(normal)


def _backtrack(records, level_index):
    """Returns to level_index: its QP is forced, its status and those below it cleared."""
    records[level_index].force_qp = True
    for record in records[level_index:]:
        record.status = ""
    return level_index


def _level_solutions(levels, records, y):
    """Each level's LevelSolution at the final y, in the units its rows were given in."""
    solutions = []
    for level, record in zip(levels, records):
        inequalities, equalities = record.inequalities, record.equalities
        # (A kind without rows needs no products: its array is empty.)
        solutions.append(LevelSolution(
            name=level.name,
            v=np.maximum(0.0, inequalities.user_matrix @ y + inequalities.user_offset)
            if inequalities.user_offset.shape[0] else np.zeros(0),
            w=equalities.user_matrix @ y + equalities.user_offset
            if equalities.user_offset.shape[0] else np.zeros(0),
            status=record.status,
            solve_time_s=record.time_s,
            iterations=record.iterations,
            null_space_dim=record.null_space_dim,
        ))
    return solutions


_SOLVERS_WARM = False


def _tiny_program():
    """min |x - (2, 2)|^2 s.t. -1 <= x0 + x1 <= 1: its row is active (so that OSQP's polishing,
    if on, has an active set and prints nothing)."""
    from pydrake.solvers import MathematicalProgram

    program = MathematicalProgram()
    x = program.NewContinuousVariables(2)
    program.AddQuadraticCost(2.0 * np.eye(2), -4.0 * np.ones(2), x, is_convex=True)
    program.AddLinearConstraint(np.ones((1, 2)), [-1.0], [1.0], x)
    return program


def _warm_up_solvers() -> None:
    """Builds and solves one tiny program, once per process.

    The first MathematicalProgram of a process costs about 0.1 s (pydrake's lazy set-up); paying
    it when a solver is constructed keeps it out of the first control tick that needs a QP.
    """
    global _SOLVERS_WARM
    if _SOLVERS_WARM:
        return
    options = SolverOptions()
    options.SetOption(OsqpSolver.id(), "polishing", 0)
    OsqpSolver().Solve(_tiny_program(), None, options)
    _SOLVERS_WARM = True


def _check_osqp_settings(solver_options, settings) -> None:
    """Solves a tiny program with the cascade's OSQP settings, so that a value OSQP rejects
    (a float for an integer setting, a time_limit <= 0) raises HqpError at construction instead
    of a RuntimeError, or an invalid-input status, at the first QP of a control loop."""
    try:
        result = OsqpSolver().Solve(_tiny_program(), None, solver_options)
    except RuntimeError as error:
        raise HqpError(f"CascadeOptions.osqp_options: OSQP rejected the settings {settings}: "
                       f"{error}", status="invalid") from None
    if result.get_solution_result() == SolutionResult.kInvalidInput:
        raise HqpError(f"CascadeOptions.osqp_options: OSQP rejected the settings {settings} "
                       f"as invalid input (a value out of its range, e.g. time_limit <= 0)",
                       status="invalid")


class CascadeSolver:
    """Persistent cascade solver for a control loop.

    Keeps one LevelProgram per (level index, null-space dim, inequality rows, inherited rows) and
    updates its coefficients in place each call; a shape change builds a new one (kept, so
    alternating shapes do not rebuild). Not thread-safe; one instance per controller.

    Args:
        num_variables: n, the size of y.
        options: CascadeOptions; defaults if None.
    """

    def __init__(self, num_variables: int, options: CascadeOptions | None = None):
        if int(num_variables) != num_variables or num_variables < 1:
            raise HqpError(f"num_variables must be a positive integer, got {num_variables}",
                           status="invalid")
        self.num_variables = int(num_variables)
        self.options = options if options is not None else CascadeOptions()
        # (The options are read once, here: the OSQP settings below too.)
        self._violation_bound = self.options.violation_bound()
        _warm_up_solvers()
        self._solver = OsqpSolver()
        self._solver_options = SolverOptions()
        osqp_id = OsqpSolver.id()
        settings = {
            "eps_abs": float(self.options.eps_abs),
            "eps_rel": float(self.options.eps_rel),
            "max_iter": int(self.options.max_iter),
            "polishing": int(bool(self.options.polishing)),
            "verbose": 0,
        }
        settings.update(self.options.osqp_options)
        for name, value in settings.items():
            try:
                self._solver_options.SetOption(osqp_id, name, value)
            except TypeError:
                raise HqpError(f"CascadeOptions.osqp_options[{name!r}] must be an int, float or "
                               f"str, got {type(value).__name__} {value!r}",
                               status="invalid") from None
        if self.options.osqp_options:
            _check_osqp_settings(self._solver_options, settings)
        self._fallback = ClarabelSolver() if self.options.fallback_to_clarabel else None
        self._programs: dict[tuple, LevelProgram] = {}
        # The warm starts: per program key, y of its last solve. A system simulating this
        # solver binds the table to its Context's discrete state (the controller does), so
        # that each Context warm-starts from its own previous tick.
        self.warm_starts = WarmStartTable(self.num_variables)
        # Number of programs built so far (a rebuild counter for tests and benchmarks).
        self.num_programs_built = 0
        # Number of QPs solved on their active set (`active_set.py`), without OSQP.
        self.num_active_set_solves = 0
        # The first level's null-space basis; no Z is ever written in place.
        self._identity = np.eye(self.num_variables)
        self._identity.flags.writeable = False
        # No inherited rows (G, h), where every solve starts; never written in place.
        self._no_rows = _stack([], self.num_variables)
        # One _LevelRecord per level, kept from call to call.
        self._records: list[_LevelRecord] = []
        # The compiled closed-form path takes every solve first where the options let each
        # level be taken in closed form or deferred (its decisions are those of the Python
        # path, which takes over where it ends).
        self._use_kernel = self.options.use_closed_form and self.options.defer_inequalities
        self._remember_refused = (self.options.remember_refused_deferrals
                                  and self.options.defer_inequalities)
        # The kernel also solves an equality-only level's QP on its active set, where the
        # Python path would first do the same (its QP unpreconditioned).
        self._kernel_qps = self.options.active_set and not self.options.precondition
        # The last levels' arrays and the kernel's arguments made of them (_kernel_arguments).
        self._kernel_kept = None
        # How many solves in a row the kernel could not take (a timing hint: see solve), and
        # whether the current one is such (OSQP, a backtrack or a failure; any QP where the
        # kernel takes none).
        self._qp_run = 0
        self._beyond_kernel = False
        # The kernel's output: the forced levels whose QP refused their deferral.
        self._refused_out = np.zeros(1, dtype=np.int64)

    def forget_warm_starts(self) -> None:
        """Drops every level's previous solution, so that the next call starts cold (a new
        simulation of the same controller then repeats the first exactly)."""
        self.warm_starts.clear()

    @property
    def num_fallbacks(self) -> int:
        """How many QPs OSQP left without a verdict and the fallback solver finished."""
        return sum(program.num_fallbacks for program in self._programs.values())

    def solve(self, levels: Sequence[Level]) -> HqpSolution:
        """Solves the cascade.

        Args:
            levels: Levels in priority order (highest first).

        Returns:
            HqpSolution with finite y.

        Raises:
            HqpError: a level has the wrong number of columns, or a level could not be solved
                (unless options.raise_on_failure is False).
        """
        start = time.perf_counter()
        # The levels whose deferral the previous solve found wrong (in the bound table).
        refused = self._remember_refused and self.warm_starts.forced_bits
        # (After two solves in a row that the kernel could not take, the next ones skip it
        # until one it could: such ticks come in runs, and the kernel's attempt before each is
        # lost time. Either path gives the same solution.)
        if self._use_kernel and self._qp_run < 2:
            solution = self._solve_closed_form(levels, start, refused or 0)
            if solution is not None:
                self._qp_run = 0
                return solution
        # Counted as a solve beyond the kernel from here (also if a level's failure raises);
        # undone at the end if it was not.
        self._qp_run += 1
        self._beyond_kernel = False
        records = self._start(levels)
        num_levels = len(records)
        if refused:
            for k, record in enumerate(records[:FORCED_LEVELS]):
                if refused >> k & 1:
                    record.force_qp = True
        tolerance = self._violation_bound
        # The cascade's state as a level finds it: y, its null space Z, the inherited rows
        # (blocks, and stacked as G y <= h), the unconfirmed deferred levels.
        y, Z, blocks, inherited, pending = (np.zeros(self.num_variables), self._identity, [],
                                            self._no_rows, ())
        success = True
        k = 0
        while True:
            if k == num_levels:
                if not pending:
                    break
                # Nothing below the unconfirmed deferred levels proved them: the final y does
                # not meet their rows, so re-solve the latest one.
                k = _backtrack(records, pending[-1])
                self._beyond_kernel = True
                y, Z, blocks, inherited, pending = records[k].entry
            record = records[k]
            level_start = time.perf_counter()
            # (blocks is never changed in place: each level that adds rows makes a new list.)
            record.entry = (y, Z, blocks, inherited, pending)
            if Z.shape[1] == 0:
                record.status = "skipped"
                record.null_space_dim = 0
                record.time_s += time.perf_counter() - level_start
                k += 1
                continue
            self._factor(record, y, Z, k == num_levels - 1)
            y_next, status, meets_inherited = self._closed_form(
                record, y, Z, inherited, k + 1 < num_levels)
            if y_next is None:
                try:
                    y_next = self._solve_qp(k, record, y, Z, inherited)
                    if self._remember_refused and record.force_qp:
                        record.refused = self._refuses_deferral(record, y, Z, y_next)
                except _Failure as failure:
                    record.iterations += failure.iterations
                    record.time_s += time.perf_counter() - level_start
                    if pending:
                        k = _backtrack(records, pending[-1])
                        self._beyond_kernel = True
                        y, Z, blocks, inherited, pending = records[k].entry
                        continue
                    success = False
                    self._fail(levels, records, k, failure, Z.shape[1], inherited[0].shape[0])
                    break
            Z_next, blocks, inherited = self._pass_down(record, k, status, y_next, Z, blocks,
                                                        inherited)
            if status == "deferred":
                pending = pending + (k,)
            if pending:
                # (A level without inequalities adds no rows: then the check just made holds.)
                if (meets_inherited and not record.inequalities.scaled_matrix.shape[0]) or \
                        max_excess(*inherited, y_next) <= tolerance:
                    # y_next meets every row: each deferred assumption is proven.
                    pending = ()
            y = y_next
            Z = Z_next
            record.status = status
            record.null_space_dim = Z.shape[1]
            record.time_s += time.perf_counter() - level_start
            k += 1
        if not (self._beyond_kernel or not success or (
                not self._kernel_qps and any(record.status == "qp" for record in records))):
            self._qp_run = 0
        if self._remember_refused:
            bits = 0
            for k, record in enumerate(records[:FORCED_LEVELS]):
                if record.refused and record.status == "qp":
                    bits |= 1 << k
            self.warm_starts.forced_bits = bits
        return HqpSolution(y=y, levels=_level_solutions(levels, records, y), success=success,
                           solve_time_s=time.perf_counter() - start)

    def _solve_closed_form(self, levels, start, forced_bits=0):
        """The cascade by the compiled closed-form path (`closed_form.py`), or None where it
        ends before the last level (a QP, an unproven deferral, rows the Python path must
        check or rescale, arrays the kernel does not take): then `solve` goes on by its Python
        path, from the start. `forced_bits`: the levels whose QP it takes at once (bit k for
        level k), on their active sets."""
        arguments = self._kernel_arguments(levels)
        if arguments is None:
            return None
        rows, statuses, null_space_dims, times = arguments
        num_levels = len(levels)
        options = self.options
        try:
            table = self.warm_starts
            code, values = closed_form_cascade(
                *rows, num_levels, self.num_variables, *options.row_norm_range,
                options.rank_tolerance, options.feasibility_tolerance,
                self._violation_bound, options.defer_equalities, statuses,
                null_space_dims, times, self._kernel_qps, ACTIVE_SET_TOLERANCE, MAX_GUESSES,
                options.warm_start, table.slots, table.cursor, forced_bits,
                options.saturation_tolerance, self._refused_out)
        except np.linalg.LinAlgError:
            return None  # (an eigenvalue or SVD iteration that did not converge)
        if code != SOLVED:
            return None
        if self._remember_refused:
            table.forced_bits = int(self._refused_out[0])
        codes = statuses.tolist()
        if self._kernel_qps:
            self.num_active_set_solves += codes.count(QP)
        solutions = []
        n = offset = self.num_variables
        for level, A, B, status, dim, time_s in zip(levels, rows[0], rows[2], codes,
                                                     null_space_dims.tolist(), times.tolist()):
            v_end = offset + A.shape[0]
            w_end = v_end + B.shape[0]
            # (positional: half the cost of keywords, once per level and tick)
            solutions.append(LevelSolution(level.name, values[offset:v_end],
                                           values[v_end:w_end], STATUS_NAMES[status], time_s,
                                           0, dim))
            offset = w_end
        return HqpSolution(values[:n], solutions, True, time.perf_counter() - start)

    def _kernel_arguments(self, levels):
        """The kernel's rows (four tuples of kernel_width entries: V A, V a, W B, W b per
        level, then empty levels) and its output arrays, or None if the levels are more than
        it takes or an array is not a writeable C-ordered float array. Kept while the same
        levels hold the same arrays without weights (a controller rewrites them in place)."""
        kept = self._kernel_kept
        if kept is not None and len(levels) == len(kept[0]):
            for level, old, arrays in zip(levels, kept[0], kept[1]):
                if not (level is old and level.A is arrays[0] and level.a is arrays[1]
                        and level.B is arrays[2] and level.b is arrays[3]
                        and level.weights_ineq is None and level.weights_eq is None):
                    break
            else:
                return kept[2]
        n = self.num_variables
        num_levels = len(levels)
        if not 0 < num_levels <= KERNEL_LEVELS:
            return None
        rows = []
        for level in levels:
            if level.num_columns not in (None, n):
                return None  # (the Python path raises)
            rows.append(level.weighted_inequalities(n) + level.weighted_equalities(n))
        for arrays in rows:
            for array in arrays:
                flags = array.flags
                if not (flags.c_contiguous and flags.writeable and array.dtype == np.float64):
                    return None
        padding = kernel_width(num_levels) - num_levels
        arguments = (tuple(tuple(arrays[kind] for arrays in rows)
                           + (self._no_rows[kind % 2],) * padding for kind in range(4)),
                     np.zeros(num_levels, dtype=np.int64),
                     np.zeros(num_levels, dtype=np.int64), np.zeros(num_levels))
        sources = [(level.A, level.a, level.B, level.b) for level in levels]
        self._kernel_kept = (list(levels), sources, arguments)
        return arguments

    def _start(self, levels):
        """The levels' records, reset, with this call's rows (checked: the columns, NaN or inf
        written into a level's arrays since it was built; HqpError otherwise)."""
        n = self.num_variables
        row_norm_range = self.options.row_norm_range
        for index, level in enumerate(levels):
            columns = level.num_columns
            if columns is not None and columns != n:
                raise HqpError(
                    f"level '{level.name}' (index {index}) has {columns} columns, "
                    f"expected num_variables={n}",
                    level_name=level.name, status="invalid")
        records = self._records
        if len(records) != len(levels):
            records = self._records = [_LevelRecord() for _ in levels]
        for record, level in zip(records, levels):
            record.reset(level.cascade_rows(n, row_norm_range))
        return records

    def _factor(self, record, y, Z, last):
        """The level's equality rows on the null space Z: residual, E, rank, the null space
        they leave, and the factorisation its least-squares step uses (on the record)."""
        options = self.options
        equalities = record.equalities
        Bw, bw = equalities.matrix, equalities.offset
        r = Z.shape[1]
        record.normal = record.row_space = record.svd = None
        if not Bw.shape[0]:
            record.residual = np.zeros(0)
            record.E = record.E_rank = np.zeros((0, r))
            record.rank = 0
            record.Z_next = Z
            return
        record.residual = Bw @ y + bw
        identity = Z is self._identity
        # (Z is the identity at the first level: E is then Bw itself, only read.)
        E = Bw if identity else Bw @ Z
        record.E = record.E_rank = E
        if last and not record.inequalities.scaled_matrix.shape[0]:
            record.normal = _normal_equations(E)
            if record.normal is not None:
                # The last level needs no null space: a well-conditioned E of full column rank
                # leaves none, and its least-squares step is the normal equations'.
                record.rank = r
                record.Z_next = Z[:, :0]
                return
        # The rank (which rows are independent, what is left for later levels) is found on the
        # rescaled rows: by QR where full row rank can be certified, else by SVD.
        row_space = None
        if equalities.factors is None:
            row_space = full_row_rank(E, options.rank_tolerance)
        else:
            record.E_rank = equalities.factors[:, None] * E
        if row_space is not None:
            record.row_space = row_space
            record.rank = row_space.rank
            record.Z_next = row_space.null_space if identity else Z @ row_space.null_space
            return
        U, s, Vt = record.svd = np.linalg.svd(record.E_rank, full_matrices=True)
        rank = record.rank = int(np.sum(
            s > options.rank_tolerance * max(1.0, s[0] if s.size else 0.0)))
        record.Z_next = Z @ Vt[rank:].T

    def _least_squares_y(self, record, y, Z):
        """y plus the level's least-squares step in Z (from _factor's factorisation)."""
        rank = record.rank
        if rank == 0:
            return y
        residual = record.residual
        if record.normal is not None:
            return y - Z @ record.normal.solve(record.E.T @ residual)
        if record.row_space is not None:
            # Full row rank: the least-squares step solves E u = -residual exactly, with the
            # least norm (pinv(E) residual).
            step = record.row_space.minimum_norm_solution(residual)
            return y - (step if Z is self._identity else Z @ step)
        U, s, Vt = record.svd
        if record.equalities.factors is None:
            coefficients = (U[:, :rank].T @ residual) / s[:rank]
            return y - Z @ (Vt[:rank].T @ coefficients)
        # Rescaled rows: the step minimises the level's own |E u + e| (the user's units) over
        # the row space their rank found.
        basis = Vt[:rank].T
        coefficients = np.linalg.lstsq(record.E @ basis, -residual, rcond=None)[0]
        return y + Z @ (basis @ coefficients)

    def _closed_form(self, record, y, Z, inherited, levels_below):
        """The level's step without a QP where one is exact: (y_next, status, meets_inherited),
        meets_inherited True where y_next was just found to meet every inherited row; y_next
        None (status "qp") where the level needs its QP."""
        options = self.options
        inequalities = record.inequalities
        num_ineq = inequalities.scaled_matrix.shape[0]
        if num_ineq == 0 and record.equalities.matrix.shape[0] == 0:
            return y, "closed_form", False
        if not record.force_qp and num_ineq and options.defer_inequalities:
            # (Without closed forms too: the equalities are still taken in closed form, since
            # deferral is defined by it.)
            return self._least_squares_y(record, y, Z), "deferred", False
        if options.use_closed_form and not record.force_qp:
            candidate = self._least_squares_y(record, y, Z)
            own_ok = num_ineq == 0 or np.max(
                inequalities.scaled_matrix @ candidate + inequalities.scaled_offset
            ) <= options.feasibility_tolerance
            if own_ok and max_excess(*inherited, candidate) <= 0.0:
                return candidate, "closed_form", True
            if (num_ineq == 0 and options.defer_equalities and record.Z_next.shape[1] > 0
                    and levels_below):
                # Its least-squares set may still meet the inherited rows elsewhere.
                return candidate, "deferred", False
        return None, "qp", False

    def _refuses_deferral(self, record, y, Z, y_next):
        """Whether level's QP optimum y_next (from y over Z) lies above the least-squares bound
        its deferral assumes (the equalities' least-squares residual at zero slack), by more than
        saturation_tolerance times max(1, that bound)."""
        equalities, inequalities = record.equalities, record.inequalities
        bound = 0.0
        objective = 0.0
        if equalities.matrix.shape[0]:
            w = equalities.matrix @ self._least_squares_y(record, y, Z) + equalities.offset
            bound = float(w @ w)
            w = equalities.matrix @ y_next + equalities.offset
            objective = float(w @ w)
        if inequalities.matrix.shape[0]:
            v = np.maximum(0.0, inequalities.matrix @ y_next + inequalities.offset)
            objective += float(v @ v)
        return objective - bound > self.options.saturation_tolerance * max(1.0, bound)

    def _pass_down(self, record, k, status, y_next, Z, blocks, inherited):
        """What the level leaves the levels below: (Z_next, blocks, inherited), its
        inequalities added to the inherited rows (at slack 0 if deferred, else at their
        optimal slacks, the saturated ones moved into the null space's rows)."""
        options = self.options
        Z_next = record.Z_next
        Aw, aw = record.inequalities.scaled_matrix, record.inequalities.scaled_offset
        if not Aw.shape[0]:
            return Z_next, blocks, inherited
        if status == "deferred":
            bound = -aw + options.feasibility_tolerance
            blocks = blocks + [_Block(Aw, bound, k, True)]
            return Z_next, blocks, _stack(blocks, self.num_variables)
        slack = np.maximum(0.0, Aw @ y_next + aw)
        saturated = slack > options.saturation_tolerance
        if np.any(saturated):
            # At the optimum a row with positive slack holds with equality (the objective is at
            # its minimum only if every row reaches its bound v_i*), so it joins the null space
            # instead of staying a thin inequality.
            Z_next = _null_space(np.vstack([record.E_rank, Aw[saturated] @ Z]), Z,
                                 options.rank_tolerance)
            keep = ~saturated
            Aw, aw, slack = Aw[keep], aw[keep], slack[keep]
        if Aw.shape[0]:
            bound = slack - aw + options.feasibility_tolerance
            blocks = blocks + [_Block(Aw, bound, k, False)]
            inherited = _stack(blocks, self.num_variables)
        return Z_next, blocks, inherited

    def _fail(self, levels, records, k, failure, r, num_inherited):
        """Level k's QP failed with nothing to backtrack to: raises HqpError, or (if the
        options ask not to) marks it failed and the levels below it skipped."""
        options = self.options
        level = levels[k]
        num_ineq = records[k].inequalities.scaled_matrix.shape[0]
        num_eq = records[k].equalities.matrix.shape[0]
        records[k].status = "failed"
        details = {
            "level_index": k, "num_inequalities": num_ineq,
            "num_equalities": num_eq, "null_space_dim": r,
            "num_inherited_rows": num_inherited, "A": level.A, "a": level.a,
            "B": level.B, "b": level.b,
            "max_violation": failure.max_violation,
        }
        if options.raise_on_failure:
            raise HqpError(
                f"level '{level.name}' (index {k}; {num_ineq} inequality rows, "
                f"{num_eq} equality rows, null space {r}, {num_inherited} inherited "
                f"rows) could not be solved: {failure.status}",
                level_name=level.name, status=failure.status, details=details)
        for record in records[k + 1:]:
            record.status = "skipped"
            record.null_space_dim = r
        records[k].null_space_dim = r

    def _preconditioner(self, E, r):
        """Returns T (r, r) with E T of unit singular values where E has rank, else identity."""
        if not self.options.precondition or E.shape[0] == 0 or r == 0:
            return np.eye(r)
        _, singular, Vt = np.linalg.svd(E, full_matrices=True)
        scales = np.zeros(r)
        scales[:len(singular)] = singular
        largest = scales.max()
        if largest <= 0:
            return np.eye(r)
        return Vt.T * (1.0 / np.maximum(scales, 1e-3 * largest))

    def _solve_qp(self, k, record, y, Z, inherited):
        """Solves level k's QP over y + Z u (its rows and factorisation on record, the rows
        G y <= h inherited); returns y_next, the iterations added to record, or raises _Failure.

        The inequality rows Aw, aw are rescaled where their factors (or None) say so; the
        slacks v stay in the units of the level's objective (CascadeRows.matrix): row i reads
        Aw_i (y + Z u) + aw_i <= factor_i v_i.
        """
        G, h = inherited
        inequalities = record.inequalities
        Aw, aw = inequalities.scaled_matrix, inequalities.scaled_offset
        slack_factors = inequalities.factors
        E, residual = record.E, record.residual
        options = self.options
        r = Z.shape[1]
        num_ineq = Aw.shape[0]
        num_inherited = G.shape[0]
        key = (k, r, num_ineq, num_inherited)
        # Precondition: with E = U S V', u = T z and T = V diag(1 / max(s, floor)) make the
        # Hessian of |E u + e|^2 (nearly) the identity, which a first-order solver such as OSQP
        # needs when the level's rows span several orders of magnitude.
        T = self._preconditioner(E, r)
        Z_T = Z @ T
        E_T = E @ T
        F = Aw @ Z_T
        f = Aw @ y + aw
        GZ = G @ Z_T
        # u = 0 meets the level's own rows (their slacks are free) and, unless an unproven
        # deferral put y outside them, the inherited ones to within violation_tolerance (an
        # earlier QP's accuracy). Where it exceeds a bound by that little, the bound is moved to
        # y, so that the program is feasible as it should be: kept at the bound, a set thinned
        # by rows held at their optimal slacks can be empty by 1e-9 (both OSQP and Clarabel
        # then call it infeasible, and the tick failed; single support, 2.3-2.8 s).
        Gy = G @ y
        known_feasible = G.shape[0] == 0 or np.max(Gy - h) <= self._violation_bound
        h_minus_Gy = (np.maximum(h, Gy) if known_feasible else h) - Gy
        # y + Z 0 meets every inherited row, so u = 0 is a feasible start; the previous call's
        # solution projected onto this call's affine set is usually closer.
        z0 = np.zeros(r)
        last_y = self.warm_starts.get(key) if options.warm_start else None
        if last_y is not None:
            z0 = np.linalg.solve(T, Z.T @ (last_y - y))
        x = None
        if options.active_set:
            if slack_factors is None:
                F_v, f_v = F, f
            else:
                F_v, f_v = F / slack_factors[:, None], f / slack_factors
            x = np.empty(r)
            guesses = solve_on_active_set(E_T, residual, F_v, f_v, GZ, h_minus_Gy, z0,
                                          options.rank_tolerance, ACTIVE_SET_TOLERANCE,
                                          MAX_GUESSES, x)
            iterations = 0
            if guesses > 0:
                self.num_active_set_solves += 1
            else:
                x = None
        if x is None:
            self._beyond_kernel = True
            program = self._programs.get(key)
            if program is None:
                program = LevelProgram(r, num_ineq, num_inherited)
                self._programs[key] = program
                self.num_programs_built += 1
            program.update(E_T, residual, F, f, GZ, h_minus_Gy, slack_factors)
            v0 = np.maximum(0.0, F @ z0 + f)
            if slack_factors is not None:
                v0 /= slack_factors
            x, status, iterations, infeasible = program.solve(
                self._solver, self._solver_options, np.concatenate([z0, v0]), self._fallback)
            if x is None:
                raise _Failure(status, iterations, infeasible)
        else:
            status = "solved on its active set"
        y_next = y + Z_T @ x[:r]
        excess = max_excess(G, h, y_next)
        if excess > self._violation_bound:
            raise _Failure(f"{status}, but inherited rows violated by {excess:.3g}",
                           iterations, False, max_violation=excess)
        self.warm_starts[key] = y_next
        record.iterations += iterations
        return y_next


def solve(levels: Sequence[Level], num_variables: int, *,
          options: CascadeOptions | None = None) -> HqpSolution:
    """Solves a cascade once (builds a CascadeSolver and calls it).

    Args:
        levels: Levels in priority order (highest first).
        num_variables: n, the size of y.
        options: CascadeOptions; defaults if None.
    """
    return CascadeSolver(num_variables, options).solve(levels)
