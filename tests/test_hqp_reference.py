"""The cascade against hand-solved problems with known lexicographic optima."""

import warnings

import numpy as np
import pytest

from drake_hid.errors import HqpError
from drake_hid.hqp import CascadeOptions, CascadeSolver, Level, solve

# Every option combination must give the same lexicographic optimum.
ALL_OPTIONS = [
    CascadeOptions(defer_inequalities=True, use_closed_form=True),
    CascadeOptions(defer_inequalities=False, use_closed_form=True),
    CascadeOptions(defer_inequalities=False, use_closed_form=False),
    CascadeOptions(defer_inequalities=False, use_closed_form=False, active_set=False),
]
OPTION_IDS = ["defer", "no_defer", "force_qp", "force_osqp"]

# OSQP eps is 1e-7 and inherited bounds carry feasibility_tolerance 1e-7.
QP_TOL = 1e-5


@pytest.mark.parametrize("options", ALL_OPTIONS, ids=OPTION_IDS)
def test_equality_cascade_matches_null_space_projection(options):
    """A cascade of equality levels equals the classic null-space projection
    y2 = y1 + pinv(B2 N1) (-b2 - B2 y1), y1 = -pinv(B1) b1, N1 = I - pinv(B1) B1
    (to 1e-9 in closed form, QP_TOL when QPs are forced)."""
    rng = np.random.default_rng(1)
    B1, b1 = rng.normal(size=(2, 5)), rng.normal(size=2)
    B2, b2 = rng.normal(size=(4, 5)), rng.normal(size=4)
    y1 = -np.linalg.pinv(B1) @ b1
    N1 = np.eye(5) - np.linalg.pinv(B1) @ B1
    y2 = y1 + np.linalg.pinv(B2 @ N1, rcond=1e-10) @ (-b2 - B2 @ y1)
    solution = solve([Level(B=B1, b=b1, name="one"), Level(B=B2, b=b2, name="two")], 5,
                     options=options)
    tol = 1e-9 if options.use_closed_form else QP_TOL
    np.testing.assert_allclose(solution.y, y2, atol=tol)
    assert [level.null_space_dim for level in solution.levels] == [3, 0]
    expected = "closed_form" if options.use_closed_form else "qp"
    assert [level.status for level in solution.levels] == [expected, expected]


@pytest.mark.parametrize("options", ALL_OPTIONS, ids=OPTION_IDS)
def test_inequality_dominates_lower_equality(options):
    """Level 1: y0 <= 1, y0 + y1 = 3; level 2: y = (2, 2). The optimum is y = (1, 2): level 2
    keeps a residual w2 = (-1, 0) (to QP_TOL)."""
    levels = [
        Level(A=[[1.0, 0.0]], a=[-1.0], B=[[1.0, 1.0]], b=[-3.0], name="limit"),
        Level(B=np.eye(2), b=[-2.0, -2.0], name="target"),
    ]
    solution = solve(levels, 2, options=options)
    assert solution.success
    np.testing.assert_allclose(solution.y, [1.0, 2.0], atol=QP_TOL)
    np.testing.assert_allclose(solution.levels[0].v, [0.0], atol=QP_TOL)
    np.testing.assert_allclose(solution.levels[1].w, [-1.0, 0.0], atol=QP_TOL)


@pytest.mark.parametrize("options", ALL_OPTIONS, ids=OPTION_IDS)
def test_conflicting_weighted_inequalities_have_known_slacks(options):
    """Level 1: y0 <= 1 (weight 1) and y0 >= 2 (weight 2) conflict: min (y0-1)^2 + 4 (2-y0)^2
    gives y0 = 1.8, slacks v = (0.8, 0.4). Level 2 asks y = (0, 5) but must keep both slacks,
    so y = (1.8, 5) (to QP_TOL)."""
    levels = [
        Level(A=[[1.0, 0.0], [-1.0, 0.0]], a=[-1.0, 2.0], weights_ineq=[1.0, 2.0], name="box"),
        Level(B=np.eye(2), b=[0.0, -5.0], name="target"),
    ]
    solution = solve(levels, 2, options=options)
    np.testing.assert_allclose(solution.y, [1.8, 5.0], atol=QP_TOL)
    np.testing.assert_allclose(solution.levels[0].v, [0.8, 0.4], atol=QP_TOL)
    np.testing.assert_allclose(solution.levels[1].w, [1.8, 0.0], atol=QP_TOL)
    if options.defer_inequalities:
        # Deferred with slack 0, proven wrong by level 2, then solved as a QP.
        assert solution.levels[0].status == "qp"


@pytest.mark.parametrize("options", ALL_OPTIONS, ids=OPTION_IDS)
def test_dependent_equality_rows(options):
    """Level 1: y0 + y1 = 1, y0 + y1 = 3 (duplicated row), 2 (y0 + y1) = 4: least squares gives
    y0 + y1 = 2, residuals (1, -1, 0), rank 1 (null space 2). Level 2: min |(y0, y1, y2 - 7)|
    gives y = (1, 1, 7) (1e-9 closed form, QP_TOL forced QP)."""
    levels = [
        Level(B=[[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]], b=[-1.0, -3.0, -4.0],
              name="dependent"),
        Level(B=np.eye(3), b=[0.0, 0.0, -7.0], name="posture"),
    ]
    solution = solve(levels, 3, options=options)
    tol = 1e-9 if options.use_closed_form else QP_TOL
    np.testing.assert_allclose(solution.y, [1.0, 1.0, 7.0], atol=tol)
    np.testing.assert_allclose(solution.levels[0].w, [1.0, -1.0, 0.0], atol=tol)
    assert [level.null_space_dim for level in solution.levels] == [2, 0]


@pytest.mark.parametrize("options", ALL_OPTIONS, ids=OPTION_IDS)
def test_empty_null_space_skips_later_levels(options):
    """Level 1 fixes y = (1, -2); levels 2 and 3 are skipped, their residuals reported at that y
    (1e-9 closed form, QP_TOL forced QP)."""
    levels = [
        Level(B=np.eye(2), b=[-1.0, 2.0], name="fix"),
        Level(A=[[1.0, 0.0]], a=[0.0], B=[[0.0, 1.0]], b=[0.0], name="late"),
        Level(name="empty"),
    ]
    solution = solve(levels, 2, options=options)
    tol = 1e-9 if options.use_closed_form else QP_TOL
    np.testing.assert_allclose(solution.y, [1.0, -2.0], atol=tol)
    assert [level.status for level in solution.levels][1:] == ["skipped", "skipped"]
    np.testing.assert_allclose(solution.levels[1].v, [1.0], atol=tol)
    np.testing.assert_allclose(solution.levels[1].w, [-2.0], atol=tol)
    assert solution.levels[2].v.shape == (0,) and solution.levels[2].w.shape == (0,)


def test_deferred_level_resolved_when_infeasible_with_zero_slack():
    """Level 1: y0 <= 1 and y0 >= 2 cannot both hold with slack 0. Deferred, it makes level 2's
    QP infeasible; the cascade solves level 1 (y0 = 1.5, slacks 0.5, 0.5) and level 2 gets y1 = 3.
    Same result as without deferral (to QP_TOL)."""
    levels = [
        Level(A=[[1.0, 0.0], [-1.0, 0.0]], a=[-1.0, 2.0], name="conflict"),
        Level(A=[[0.0, -1.0]], a=[-10.0], B=[[0.0, 1.0], [1.0, 0.0]], b=[-3.0, 0.0],
              name="task"),
    ]
    deferred = solve(levels, 2, options=CascadeOptions(defer_inequalities=True))
    direct = solve(levels, 2, options=CascadeOptions(defer_inequalities=False))
    for solution in (deferred, direct):
        np.testing.assert_allclose(solution.y, [1.5, 3.0], atol=QP_TOL)
        np.testing.assert_allclose(solution.levels[0].v, [0.5, 0.5], atol=QP_TOL)
    assert deferred.levels[0].status == "qp"


def test_deferred_last_level_checked_at_the_end():
    """A deferred level with nothing below it is verified on the final y: y0 <= 1, y0 >= 2 alone
    gives y0 = 1.5 (to QP_TOL)."""
    levels = [Level(A=[[1.0], [-1.0]], a=[-1.0, 2.0], name="only")]
    solution = solve(levels, 1, options=CascadeOptions(defer_inequalities=True))
    np.testing.assert_allclose(solution.y, [1.5], atol=QP_TOL)
    assert solution.levels[0].status == "qp"


def test_satisfiable_deferred_level_needs_no_qp():
    """A deferred level whose rows the least-squares step of the next level meets is never solved:
    level 1 y0 <= 1 (deferred), level 2 y = (0.5, 4) in closed form, exact to 1e-12."""
    levels = [
        Level(A=[[1.0, 0.0]], a=[-1.0], name="limit"),
        Level(B=np.eye(2), b=[-0.5, -4.0], name="target"),
    ]
    solution = solve(levels, 2)
    assert [level.status for level in solution.levels] == ["deferred", "closed_form"]
    assert [level.iterations for level in solution.levels] == [0, 0]
    np.testing.assert_allclose(solution.y, [0.5, 4.0], atol=1e-12)


def test_deferred_equality_level_kept_when_its_least_squares_set_meets_the_rows():
    """Level 1: y0 + y1 <= 1. Level 2: y0 = 2, whose least-squares step (2, 0, 0) breaks
    level 1's row but whose least-squares set {y0 = 2} meets it (y1 <= -1). Level 3: y1 = 0,
    y2 = 0.5. Lexicographic optimum y = (2, -1, 0.5) (to QP_TOL): with equality deferral level 2
    needs no QP (only level 3 does, and proves level 2); without it, the same y."""
    levels = [
        Level(A=[[1.0, 1.0, 0.0]], a=[-1.0], name="limit"),
        Level(B=[[1.0, 0.0, 0.0]], b=[-2.0], name="first task"),
        Level(B=[[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], b=[0.0, -0.5], name="second task"),
    ]
    deferred = solve(levels, 3, options=CascadeOptions(defer_equalities=True))
    direct = solve(levels, 3, options=CascadeOptions(defer_equalities=False))
    for solution in (deferred, direct):
        np.testing.assert_allclose(solution.y, [2.0, -1.0, 0.5], atol=QP_TOL)
    assert [level.status for level in deferred.levels] == ["deferred", "deferred", "qp"]
    assert direct.levels[1].status == "qp"


def test_deferred_equality_level_resolved_when_its_least_squares_set_misses_the_rows():
    """Level 1: y0 <= 1. Level 2: y0 = 2: its least-squares set misses level 1's row, so the
    deferral is wrong; level 3 (y1 = 3) finds its QP infeasible, the cascade returns to level 2
    and solves it as a QP (y0 = 1, residual 1). y = (1, 3) (to QP_TOL), as without deferral."""
    levels = [
        Level(A=[[1.0, 0.0]], a=[-1.0], name="limit"),
        Level(B=[[1.0, 0.0]], b=[-2.0], name="first task"),
        Level(B=[[0.0, 1.0]], b=[-3.0], name="second task"),
    ]
    deferred = solve(levels, 2, options=CascadeOptions(defer_equalities=True))
    direct = solve(levels, 2, options=CascadeOptions(defer_equalities=False))
    for solution in (deferred, direct):
        np.testing.assert_allclose(solution.y, [1.0, 3.0], atol=QP_TOL)
        np.testing.assert_allclose(solution.levels[1].w, [-1.0], atol=QP_TOL)
    assert deferred.levels[1].status == "qp"


def test_refused_deferral_is_solved_at_once_next_time_and_tried_again_when_it_holds(
        monkeypatch):
    """The levels of test_deferred_level_resolved_when_infeasible_with_zero_slack, solved twice
    by one solver: the first solve backtracks to level 2 (deferred, the final y breaks its
    row), then to level 1 (its deferral wrong: its optimum has slacks 0.5, 0.5, above its
    least-squares bound 0). Only level 1 is flagged in the warm-start table: level 2's QP,
    with y0 fixed by level 1, reaches its own bound, so its deferral would have held. The
    second solve takes level 1's QP at once and defers level 2, without a backtrack, to the
    same y as the first to QP_TOL. Made satisfiable (y0 <= 1, y0 >= 0), the forced QP reaches
    its bound, the flag is cleared, and the next solve defers both levels again (y = (0, 3)
    to 1e-12). With remember_refused_deferrals False every solve backtracks twice."""
    from drake_hid.hqp import cascade

    backtracks = []
    original = cascade._backtrack

    def counting(records, level_index):
        backtracks.append(level_index)
        return original(records, level_index)

    monkeypatch.setattr(cascade, "_backtrack", counting)
    conflict = Level(A=[[1.0, 0.0], [-1.0, 0.0]], a=[-1.0, 2.0], name="conflict")
    task = Level(A=[[0.0, -1.0]], a=[-10.0], B=[[0.0, 1.0], [1.0, 0.0]], b=[-3.0, 0.0],
                 name="task")
    solver = CascadeSolver(2)
    first = solver.solve([conflict, task])
    assert backtracks == [1, 0]
    assert solver.warm_starts.forced_levels == (0,)
    second = solver.solve([conflict, task])
    assert backtracks == [1, 0], "the second solve must not defer the levels again"
    assert [level.status for level in second.levels] == ["qp", "deferred"]
    np.testing.assert_allclose(second.y, first.y, atol=QP_TOL)
    np.testing.assert_allclose(second.y, [1.5, 3.0], atol=QP_TOL)

    satisfiable = Level(A=[[1.0, 0.0], [-1.0, 0.0]], a=[-1.0, 0.0], name="conflict")
    third = solver.solve([satisfiable, task])
    assert [level.status for level in third.levels] == ["qp", "deferred"]
    assert backtracks == [1, 0]
    assert solver.warm_starts.forced_levels == ()
    fourth = solver.solve([satisfiable, task])
    assert [level.status for level in fourth.levels] == ["deferred", "deferred"]
    assert backtracks == [1, 0]
    np.testing.assert_allclose(fourth.y, [0.0, 3.0], atol=1e-12)

    off = CascadeSolver(2, CascadeOptions(remember_refused_deferrals=False))
    backtracks.clear()
    for _ in range(3):
        np.testing.assert_array_equal(off.solve([conflict, task]).y, first.y)
    assert backtracks == [1, 0] * 3
    assert off.warm_starts.forced_levels == ()


def test_refused_deferrals_live_in_the_bound_table():
    """The flags are part of the array the warm-start table is bound to (a controller binds it
    to its Context's state): a solve bound to one array leaves another array's flags alone,
    and a solve bound to an array without the flag defers (and backtracks) again."""
    conflict = Level(A=[[1.0, 0.0], [-1.0, 0.0]], a=[-1.0, 2.0], name="conflict")
    task = Level(A=[[0.0, -1.0]], a=[-10.0], B=[[0.0, 1.0], [1.0, 0.0]], b=[-3.0, 0.0],
                 name="task")
    solver = CascadeSolver(2)
    one, other = np.zeros(solver.warm_starts.size), np.zeros(solver.warm_starts.size)
    solver.warm_starts.bind(one)
    solver.solve([conflict, task])
    assert one[-1] == 1.0 and not other.any()
    solver.warm_starts.bind(other)
    solution = solver.solve([conflict, task])
    assert other[-1] == 1.0
    assert solution.levels[0].status == "qp"
    np.testing.assert_allclose(solution.y, [1.5, 3.0], atol=QP_TOL)


def test_persistent_solver_reuses_programs_and_matches_fresh_solves():
    """CascadeSolver called repeatedly with changing coefficients of the same shapes builds each
    program once and matches a fresh solve() (to QP_TOL)."""
    options = CascadeOptions(defer_inequalities=False, use_closed_form=False, active_set=False)
    solver = CascadeSolver(3, options)
    rng = np.random.default_rng(3)
    for _ in range(5):
        levels = [
            Level(A=rng.normal(size=(4, 3)), a=rng.normal(size=4), B=rng.normal(size=(1, 3)),
                  b=rng.normal(size=1), name="one"),
            Level(B=np.eye(3), b=rng.normal(size=3), name="two"),
        ]
        persistent = solver.solve(levels)
        fresh = solve(levels, 3, options=options)
        for mine, reference in zip(persistent.levels, fresh.levels):
            assert abs(mine.objective - reference.objective) <= QP_TOL * (1 + reference.objective)
    assert solver.num_programs_built == 2


def test_invalid_shapes_name_level_and_arrays():
    """Shape errors raise HqpError naming the level, the array and the shapes."""
    with pytest.raises(HqpError, match=r"level 'bad'.*a must have shape \(2,\).*\(3,\)"):
        Level(A=np.zeros((2, 3)), a=np.zeros(3), name="bad")
    with pytest.raises(HqpError, match=r"level 'bad'.*A and a"):
        Level(A=np.zeros((2, 3)), name="bad")
    with pytest.raises(HqpError, match=r"level 'bad'.*non-finite"):
        Level(B=[[np.nan, 1.0]], b=[0.0], name="bad")
    with pytest.raises(HqpError, match=r"level 'bad'.*weights_eq must be > 0"):
        Level(B=[[1.0, 1.0]], b=[0.0], weights_eq=[0.0], name="bad")
    with pytest.raises(HqpError, match=r"level 'wide'.*3 columns, expected num_variables=2"):
        solve([Level(B=np.zeros((1, 3)), b=[0.0], name="wide")], 2)


def test_failed_qp_raises_or_reports_without_nan():
    """An OSQP failure (iteration limit 1, no fallback solver) raises HqpError with level name and status, or with
    raise_on_failure=False returns success=False and a finite y."""
    levels = [Level(A=[[1.0, 1.0], [-1.0, 2.0]], a=[1.0, 3.0], B=[[1.0, -1.0]], b=[5.0],
                    name="hard")]
    options = dict(defer_inequalities=False, use_closed_form=False, max_iter=1, polishing=False,
                   fallback_to_clarabel=False, active_set=False)
    with pytest.raises(HqpError, match="level 'hard'") as info:
        solve(levels, 2, options=CascadeOptions(**options))
    assert info.value.level_name == "hard" and info.value.status
    solution = solve(levels, 2, options=CascadeOptions(raise_on_failure=False, **options))
    assert not solution.success
    assert solution.levels[0].status == "failed"
    assert np.all(np.isfinite(solution.y))


@pytest.mark.parametrize("condition", [1e3, 1e5, 1e7])
def test_last_equality_level_is_exact_however_conditioned(condition):
    """A last, equality-only level takes the normal equations only when E's singular values lie
    within 1e4 of each other (E'E's eigenvalues decide it); otherwise the SVD. Either way its
    step matches numpy's lstsq to 1e-8 relative, also for cond(E) = 1e7, which a diagonal test
    on E'E's Cholesky factor once let through with an error of 1e-4."""
    from drake_hid.hqp.cascade import _full_rank_normal_matrix

    rng = np.random.default_rng(0)
    U, _ = np.linalg.qr(rng.normal(size=(20, 12)))
    V, _ = np.linalg.qr(rng.normal(size=(12, 12)))
    B = U @ np.diag(np.logspace(0, -np.log10(condition), 12)) @ V.T
    b = rng.normal(size=20)
    assert (_full_rank_normal_matrix(B) is not None) == (condition <= 1e4)
    y = solve([Level(B=B, b=b, name="last")], 12).y
    reference = np.linalg.lstsq(B, -b, rcond=None)[0]
    assert np.linalg.norm(y - reference) <= 1e-8 * np.linalg.norm(reference)


def test_a_last_level_too_large_for_its_normal_matrix_takes_the_svd():
    """Rows of 1e160 overflow E'E (E'E is not finite); the shortcut declines (it used to raise
    LinAlgError out of eigvalsh) and the SVD path solves the level, matching lstsq to 1e-10
    relative. numpy may warn of the overflow (whether matmul does depends on its build)."""
    rng = np.random.default_rng(0)
    B, b = rng.normal(size=(8, 4)) * 1e160, rng.normal(size=8) * 1e160
    with np.errstate(over="ignore", invalid="ignore"):
        assert not np.all(np.isfinite(B.T @ B))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        y = solve([Level(B=B, b=b, name="last")], 4).y
    reference = np.linalg.lstsq(B, -b, rcond=None)[0]
    assert np.linalg.norm(y - reference) <= 1e-10 * np.linalg.norm(reference)
