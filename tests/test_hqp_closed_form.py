"""The compiled closed-form path (drake_hid.hqp.closed_form) against the cascade's Python path.

On every problem the kernel solves, each level's status and null space equal the Python path's,
and y, each level's slacks and residuals equal them to 1e-14 relative; most are equal bit for
bit. (Some differ by an ulp through the SVD path's products on strided views of its factors,
such as U[:, :rank]' r where the rank is below the row count: numpy's BLAS rounds them unlike
SciPy's, which the kernel calls; 123 of these 150 cascades are bitwise equal.)
Where the kernel declines (a QP, an unproven deferral, rows to rescale), the solver's answer is
the Python path's.
"""

import numpy as np

from drake_hid.hqp import CascadeOptions, CascadeSolver, Level

from test_hqp_random import random_problem, reference_objectives


def both_paths(levels, n, options=None):
    """(the kernel's solution or None, the Python path's solution) of one cascade, each by a
    fresh solver (so that both start without warm starts)."""
    kernel = CascadeSolver(n, options)._solve_closed_form(levels, 0.0)
    solver = CascadeSolver(n, options)
    solver._use_kernel = False
    return kernel, solver.solve(levels)


def close(ours, theirs):
    return np.allclose(ours, theirs, rtol=0.0, atol=1e-14 * (1.0 + np.abs(theirs).max(initial=0.0)))


def assert_equal(kernel, python):
    """Returns whether the two are bitwise equal; asserts they are equal to 1e-14."""
    assert close(kernel.y, python.y)
    bitwise = np.array_equal(kernel.y, python.y)
    for ours, theirs in zip(kernel.levels, python.levels, strict=True):
        assert (ours.name, ours.status, ours.null_space_dim) == (
            theirs.name, theirs.status, theirs.null_space_dim)
        assert close(ours.v, theirs.v) and close(ours.w, theirs.w)
        bitwise = bitwise and np.array_equal(ours.v, theirs.v) and np.array_equal(ours.w, theirs.w)
    return bitwise


def equality_problem(seed, num_levels=4):
    """Equality levels with a rank-deficient and an ill-conditioned one, and a deferred level
    of inequalities that y meets, so that every shortcut and the SVD path run."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(6, 16))
    levels = []
    for index in range(num_levels):
        m = int(rng.integers(1, n + 3))
        B = rng.normal(size=(m, n))
        kind = rng.integers(0, 3)
        if kind == 1 and m > 1:
            B[-1] = B[0] + B[1 % m]  # dependent rows: the SVD path
        elif kind == 2:
            B[:, 0] *= 1e-6  # ill conditioned: the eigenvalue test, then the SVD
        levels.append(Level(B=B, b=rng.normal(size=m), name=f"eq{index}"))
        if rng.random() < 0.4:
            A = rng.normal(size=(3, n))
            levels.append(Level(A=A, a=np.full(3, -1e3), name=f"ineq{index}"))
    return levels, n


def test_kernel_equals_the_python_path_on_random_cascades():
    solved = bitwise = 0
    for seed in range(150):
        for levels, n in (random_problem(seed), equality_problem(seed)):
            kernel, python = both_paths(levels, n)
            if kernel is not None:
                solved += 1
                bitwise += assert_equal(kernel, python)
            else:
                assert any(level.status in ("qp", "failed", "deferred")
                           for level in python.levels)
    # (Most are bitwise equal: see the module docstring for the others.)
    assert solved >= 100 and bitwise >= 0.75 * solved


def test_kernel_solves_an_equality_levels_qp_on_its_active_set():
    """A deferred level of inequalities that the last (equality) level's least-squares step
    breaks: the kernel solves the last level's QP on its active set, bitwise as the Python path
    does, with the objectives of the independent lexicographic reference (Clarabel, 1e-6)."""
    solved = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        n = int(rng.integers(4, 10))
        levels = [Level(A=rng.normal(size=(n, n)), a=rng.uniform(-1.0, -0.1, size=n),
                        name="limits"),
                  Level(B=rng.normal(size=(n + 2, n)), b=5.0 * rng.normal(size=n + 2),
                        name="task")]
        kernel, python = both_paths(levels, n)
        if kernel is None:
            continue
        assert [level.status for level in kernel.levels] in (["deferred", "qp"],
                                                            ["deferred", "closed_form"])
        solved += kernel.levels[1].status == "qp"
        assert assert_equal(kernel, python)
        for ours, reference in zip(kernel.levels, reference_objectives(levels, n)):
            assert abs(ours.objective - reference) <= 1e-6 * (1.0 + abs(reference))
    assert solved >= 20


def test_kernel_takes_forced_levels_as_the_python_path_does():
    """Levels whose deferral a first solve refused (remember_refused_deferrals): the kernel
    solves their QPs at once on their active sets, with the saturated rows joining the null
    space, as the Python path does (statuses, null spaces, slacks, residuals to 1e-14), and
    refuses the same deferrals again. (The random set's second solves are checked against the
    independent reference in test_hqp_random.py.)"""
    solved = saturated = 0
    for seed in range(150):
        levels, n = random_problem(seed)
        first = CascadeSolver(n)
        first.solve(levels)
        bits = first.warm_starts.forced_bits
        if not bits:
            continue
        kernel_solver = CascadeSolver(n)
        kernel = kernel_solver._solve_closed_form(levels, 0.0, bits)
        python_solver = CascadeSolver(n)
        python_solver._use_kernel = False
        python_solver.warm_starts.forced_bits = bits
        python = python_solver.solve(levels)
        if kernel is None:
            continue
        solved += 1
        assert_equal(kernel, python)
        for k in first.warm_starts.forced_levels:
            assert kernel.levels[k].status == "qp"
            saturated += bool(kernel.levels[k].v.size and kernel.levels[k].v.max() > 1e-6)
        assert kernel_solver.warm_starts.forced_bits == python_solver.warm_starts.forced_bits
    assert solved >= 20 and saturated >= 10, (solved, saturated)


def test_kernel_takes_a_narrow_and_a_wide_cascade_and_declines_a_deeper_one():
    """Up to 8 levels the kernel's tuples are 8 wide, up to KERNEL_LEVELS (16) 16 wide (two
    compiled widths): cascades of both widths solve as the Python path does; deeper ones go to
    the Python path."""
    from drake_hid.hqp.closed_form import KERNEL_LEVELS, kernel_width

    assert [kernel_width(k) for k in (1, 8, 9, KERNEL_LEVELS)] == [8, 8, 16, 16]
    widths = set()
    for seed in range(40):
        for num_levels in (3, 10):
            levels, n = equality_problem(seed, num_levels)
            kernel, python = both_paths(levels, n)
            if kernel is not None:
                widths.add(kernel_width(len(levels)))
                assert_equal(kernel, python)
    assert widths == {8, 16}
    levels = [Level(B=np.eye(3)[:1], b=np.ones(1), name=f"eq{k}") for k in range(KERNEL_LEVELS + 1)]
    kernel, python = both_paths(levels, 3)
    assert kernel is None and python.success


def test_kernel_solves_most_equality_cascades():
    """The closed-form path is the kernel's: it declines only where a QP is needed."""
    solved = sum(both_paths(*equality_problem(seed))[0] is not None for seed in range(60))
    assert solved >= 40


def test_kernel_declines_rows_to_rescale_and_non_finite_rows():
    rng = np.random.default_rng(3)
    B = rng.normal(size=(3, 5))
    tiny = Level(B=1e-9 * B, b=np.zeros(3))
    assert both_paths([tiny], 5)[0] is None
    level = Level(B=B, b=np.zeros(3))
    level.B[0, 0] = np.nan
    assert CascadeSolver(5)._solve_closed_form([level], 0.0) is None


def test_solver_without_deferral_takes_the_python_path():
    levels, n = equality_problem(5)
    solver = CascadeSolver(n, CascadeOptions(defer_inequalities=False))
    assert not solver._use_kernel
