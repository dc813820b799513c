"""The compiled kernels (drake_hid.control.kernels, drake_hid.robot.kernels,
drake_hid.tasks.kernels, drake_hid.hqp.kernels, drake_hid.geometry.kernels) against the numpy
expressions of what their docstrings say they compute, on random inputs, to 1e-12 relative
(their summation order differs from BLAS's) or bitwise where they call numpy's BLAS routine or
take maxima; and NaN reported, not dropped."""

import math

import numpy as np
import pytest

from drake_hid.control.kernels import (contact_checks, level_diagnostics, max_abs_affine,
                                       newton_euler_residual, torque_limit_excess)
from drake_hid.hqp.kernels import level_squared_norms, max_excess, squared_row_norm_range
from drake_hid.robot.kernels import centroidal_momentum
from drake_hid.robot.quantities import skew
from drake_hid.tasks.kernels import (center_of_mass_rows, contact_rows, momentum_rows,
                                     rotated_rows, torque_limit_rows)

RNG = np.random.default_rng(7)
NV, NW = 20, 12


def close(a, b):
    return np.allclose(a, b, rtol=1e-12, atol=1e-12 * (1.0 + np.max(np.abs(b))))


def test_centroidal_momentum_is_X_times_the_base_rows():
    M, Cv, v = RNG.normal(size=(NV, NV)), RNG.normal(size=NV), RNG.normal(size=NV)
    p_WB, p_WCcm, mass = RNG.normal(size=3), RNG.normal(size=3), 70.0
    A_G, Adot, momentum, v_com = np.zeros((6, NV)), np.zeros(6), np.zeros(6), np.zeros(3)
    centroidal_momentum(M, Cv, v, p_WB, p_WCcm, mass, A_G, Adot, momentum, v_com)
    X = np.eye(6)
    X[:3, 3:] = skew(p_WB - p_WCcm)
    assert close(A_G, X @ M[:6]) and close(Adot, X @ Cv[:6])
    assert close(momentum, X @ M[:6] @ v) and close(v_com, (X @ M[:6] @ v)[3:] / mass)


@pytest.mark.parametrize("angular_weight", [1.0, 0.3])
@pytest.mark.parametrize("integrates", [False, True])
def test_momentum_rows(angular_weight, integrates):
    A_G, Adot, momentum = RNG.normal(size=(6, NV)), RNG.normal(size=6), RNG.normal(size=6)
    p, ref_p, ref_v, ref_a, integral = (RNG.normal(size=3) for _ in range(5))
    kp, kd, kda, ki = (RNG.uniform(1, 20, 3) for _ in range(4))
    m, w = 70.0, 0.7
    B, b, mdot = np.full((6, NV + NW), np.nan), np.zeros(6), np.zeros(6)
    momentum_rows(A_G, Adot, momentum, p, ref_p, ref_v, ref_a, integral, kp, kd, kda, ki,
                  integrates, m, w, angular_weight, B, b, mdot)
    expected = np.concatenate([-kda * momentum[:3],
                               kp * m * (ref_p - p) + kd * (m * ref_v - momentum[3:]) + m * ref_a
                               + (ki * m * integral if integrates else 0.0)])
    rows = np.array([angular_weight] * 3 + [1.0] * 3)[:, None]
    assert close(mdot, expected)
    assert close(B, rows * np.hstack([w * A_G, np.zeros((6, NW))]))
    assert close(b, rows[:, 0] * w * (Adot - expected))


def test_center_of_mass_rows():
    A_G, Adot = RNG.normal(size=(6, NV)), RNG.normal(size=6)
    p, v, ref_p, ref_v, ref_a = (RNG.normal(size=3) for _ in range(5))
    kp, kd, m, w = RNG.uniform(1, 20, 3), RNG.uniform(1, 20, 3), 70.0, 2.0
    B, b, acc = np.full((3, NV + NW), np.nan), np.zeros(3), np.zeros(3)
    center_of_mass_rows(A_G, Adot, p, v, ref_p, ref_v, ref_a, kp, kd, m, w, B, b, acc)
    expected = ref_a + kp * (ref_p - p) + kd * (ref_v - v)
    assert close(acc, expected)
    assert close(B, np.hstack([w / m * A_G[3:], np.zeros((3, NW))]))
    assert close(b, w * (Adot[3:] / m - expected))


@pytest.mark.parametrize("active", [True, False])
def test_contact_rows(active):
    J, Jdot_v, V = RNG.normal(size=(6, NV)), RNG.normal(size=6), RNG.normal(size=6)
    B, b = np.full((6, NV + NW), np.nan), np.full(6, np.nan)
    contact_rows(J, Jdot_v, V, 3.0, 0.5, active, B, b)
    if active:
        assert close(B, np.hstack([3.0 * J, np.zeros((6, NW))]))
        assert close(b, 3.0 * (Jdot_v + 0.5 * V))
    else:
        assert not B.any() and not b.any()


def test_torque_limit_rows_and_their_check():
    M, h, Jc_T = RNG.normal(size=(NV, NV)), RNG.normal(size=NV), RNG.normal(size=(NV, NW))
    rows, limits, w = np.arange(6, NV), RNG.uniform(50, 200, NV - 6), 1.5
    A, a = np.full((2 * len(rows), NV + NW), np.nan), np.zeros(2 * len(rows))
    torque_limit_rows(M, h, Jc_T, rows, w / limits, w, NV, A, a)
    upper = (w / limits)[:, None] * np.hstack([M[rows], -Jc_T[rows]])
    assert close(A, np.vstack([upper, -upper]))
    assert close(a, np.concatenate([w / limits * h[rows] - w, -w / limits * h[rows] - w]))
    # The check: the largest excess of A y + a over the slacks v is what the rows say.
    y, v = RNG.normal(size=NV + NW), RNG.uniform(0, 0.1, 2 * len(rows))
    tau = (M @ y[:NV] + h - Jc_T @ y[NV:])[rows]
    assert math.isclose(torque_limit_excess(tau, limits, v, w), np.max(A @ y + a - v),
                        rel_tol=1e-9, abs_tol=1e-12)


def test_rotated_rows_and_residuals():
    coefficients, R = RNG.normal(size=(4, 3)), np.linalg.qr(RNG.normal(size=(3, 3)))[0]
    out = np.zeros((4, 3))
    rotated_rows(coefficients, R, out)
    assert close(out, coefficients @ R.T)
    M, h, Jc_T, y = (RNG.normal(size=(NV, NV)), RNG.normal(size=NV), RNG.normal(size=(NV, NW)),
                     RNG.normal(size=NV + NW))
    residual = np.zeros(6)
    largest = newton_euler_residual(M, h, Jc_T, y, NV, NV, residual)
    expected = M[:6] @ y[:NV] + h[:6] - Jc_T[:6] @ y[NV:]
    assert close(residual, expected) and math.isclose(largest, np.max(np.abs(expected)))
    B, b = RNG.normal(size=(12, NV + NW)), RNG.normal(size=12)
    assert math.isclose(max_abs_affine(B, b, y), np.max(np.abs(B @ y + b)))


@pytest.mark.parametrize("seed", range(5))
def test_contact_checks_against_the_wrench_in_the_frames(seed):
    rng = np.random.default_rng(seed)
    wrenches = rng.normal(size=12)
    wrenches[5] = 600.0
    R = np.array([np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(2)])
    R_friction = np.array([np.eye(3), R[1]])  # the left foot's friction rows in another frame
    p_WS, rectangles = rng.normal(size=(2, 3)), np.array([[-0.05, 0.15, -0.04, 0.05]] * 2)
    in_contact = np.array([True, seed % 2 == 0])
    cops = np.zeros(6)
    friction, cop = contact_checks(wrenches, R, R_friction, p_WS, in_contact, rectangles,
                                   0.8, cops)
    expected_friction, expected_cop = 0.0, 0.0
    for i in range(2):
        if not in_contact[i]:
            assert np.array_equal(cops[3 * i:3 * i + 3], p_WS[i])
            continue
        n, f = R[i].T @ wrenches[6 * i:6 * i + 3], R[i].T @ wrenches[6 * i + 3:6 * i + 6]
        f_F = R_friction[i].T @ wrenches[6 * i + 3:6 * i + 6]
        expected_friction = max(expected_friction, abs(f_F[0]) - 0.8 * f_F[2],
                                abs(f_F[1]) - 0.8 * f_F[2])
        if f[2] <= 1e-9:
            assert np.array_equal(cops[3 * i:3 * i + 3], p_WS[i])
            continue
        x, y = -n[1] / f[2], n[0] / f[2]
        expected_cop = max(expected_cop, -0.05 - x, x - 0.15, -0.04 - y, y - 0.05)
        assert close(cops[3 * i:3 * i + 3], p_WS[i] + R[i] @ np.array([x, y, 0.0]))
    assert math.isclose(friction, expected_friction, rel_tol=1e-12, abs_tol=1e-12)
    assert math.isclose(cop, expected_cop, rel_tol=1e-12, abs_tol=1e-12)


def test_level_squared_norms_are_both_kinds_row_ranges_and_offset_norms():
    """One call gives what squared_row_norm_range gives for each kind and each offset's a'a
    (to rounding: a loop against numpy's dot); no rows give (inf, 0) and 0; an inf offset
    entry gives inf, a NaN one NaN."""
    A, a = RNG.normal(size=(7, 4)), RNG.normal(size=7)
    B, b = RNG.normal(size=(3, 4)), RNG.normal(size=3)
    values = level_squared_norms(A, a, B, b)
    assert values[0:2] == squared_row_norm_range(A) and values[3:5] == squared_row_norm_range(B)
    assert math.isclose(values[2], a @ a, rel_tol=1e-14)
    assert math.isclose(values[5], b @ b, rel_tol=1e-14)
    assert level_squared_norms(np.zeros((0, 4)), np.zeros(0), B, b)[0:3] == (math.inf, 0.0, 0.0)
    b[1] = np.inf
    assert level_squared_norms(A, a, B, b)[5] == math.inf
    a[0] = np.nan
    assert math.isnan(level_squared_norms(A, a, B, b)[2])


def test_row_norms_and_excess_report_nan_and_skip_zero_rows():
    A = RNG.normal(size=(5, 4))
    A[2] = 0.0
    norms = np.sum(A * A, axis=1)
    assert squared_row_norm_range(A) == (np.min(norms[norms > 0]), np.max(norms))
    assert squared_row_norm_range(np.zeros((3, 4))) == (math.inf, 0.0)
    tiny = np.zeros((2, 4))
    tiny[0, 0] = 1e-200  # a nonzero row whose square underflows: shortest 0
    assert squared_row_norm_range(tiny)[0] == 0.0
    A[1, 1] = np.nan
    assert all(math.isnan(value) for value in squared_row_norm_range(A))
    G, h, y = RNG.normal(size=(6, 4)), RNG.normal(size=6), RNG.normal(size=4)
    assert math.isclose(max_excess(G, h, y), np.max(G @ y - h))
    assert max_excess(np.zeros((0, 4)), np.zeros(0), y) == -math.inf
    G[3, 0] = np.nan
    assert math.isnan(max_excess(G, h, y))
    residual = np.zeros(6)
    assert math.isnan(newton_euler_residual(np.full((NV, NV), np.nan), np.zeros(NV),
                                            np.zeros((NV, NW)), np.ones(NV + NW), NV, NV,
                                            residual))


@pytest.mark.parametrize("seed", range(20))
def test_level_diagnostics_equal_the_reduceat_expressions(seed):
    """Bitwise (tolerance 0): the kernel takes maxima, which round nothing."""
    rng = np.random.default_rng(seed)
    v, w = np.maximum(0.0, rng.normal(size=9)), rng.normal(size=7)
    ineq_starts, eq_starts = np.array([0, 4, 4, 6]), np.array([0, 3])
    ineq_targets, eq_targets = np.array([0, 2, 4, 6]), np.array([1, 5])
    d, expected_d = rng.normal(size=(2, 12))
    expected_d[:] = d
    slacks, expected_slacks = np.zeros(8), np.zeros(8)
    code, previous = int(rng.integers(0, 5)), float(rng.integers(0, 5))
    d[5 + 3] = expected_d[5 + 3] = previous
    level_diagnostics(v, w, ineq_starts, ineq_targets, eq_starts, eq_targets, slacks, d, 5,
                      1e-5, code, 7)
    per_task = np.maximum.reduceat(v, ineq_starts)
    expected_slacks[ineq_targets] = per_task
    expected_d[5] = max(expected_d[5], per_task.max())
    per_task = np.maximum.reduceat(np.abs(w), eq_starts)
    expected_slacks[eq_targets] = per_task
    expected_d[6] = max(expected_d[6], per_task.max())
    expected_d[7] += 1e-5
    expected_d[8] = code if code in (1, 4) or previous not in (1, 4) else previous
    expected_d[9] += 7
    assert np.array_equal(slacks, expected_slacks) and np.array_equal(d, expected_d)


def test_rotation_error_into_is_rotation_error_bitwise():
    """Tolerance 0: the same product (numpy's BLAS routine) and the same scalar steps; for a
    pose matrix's rotation block in either memory order, as the robot's poses are."""
    from scipy.spatial.transform import Rotation

    from drake_hid.geometry.kernels import rotation_error_into
    from drake_hid.geometry.orientation import rotation_error
    out = np.zeros(3)
    for seed in range(200):
        R_desired = Rotation.random(random_state=seed).as_matrix()
        X = np.eye(4, order="F")
        angle = 10.0 ** RNG.uniform(-14, 0.5)
        X[:3, :3] = Rotation.from_rotvec(angle * RNG.normal(size=3)).as_matrix() @ R_desired
        for pose in (X, np.ascontiguousarray(X)):
            rotation_error_into(R_desired, pose[:3, :3], out)
            assert np.array_equal(out, rotation_error(R_desired, pose[:3, :3]))


def test_surface_rotation_into_is_surface_rotation_of_bitwise():
    """Tolerance 0: the same scalar steps in the same order (the 3-vector products summed as
    numpy's BLAS routine sums them); for a pose matrix's rotation block in either memory order
    and a normal that is a column of a rotation (strided, as the nominal soles' are), tilted
    and level, and for a sole standing on its toe (x along the normal: the measured frame)."""
    from scipy.spatial.transform import Rotation

    from drake_hid.geometry.kernels import surface_rotation_into
    from drake_hid.geometry.surface import surface_rotation_of
    out = np.zeros((3, 3))
    for seed in range(400):
        R_nominal = (Rotation.from_rotvec(0.3 * RNG.normal(size=3)).as_matrix() if seed % 2
                     else np.eye(3))
        z = R_nominal[:, 2]
        X = np.eye(4, order="F")
        X[:3, :3] = Rotation.random(random_state=seed).as_matrix()
        if seed % 7 == 0:
            X[:3, :3] = Rotation.align_vectors([z], [[1.0, 0.0, 0.0]])[0].as_matrix()
        for pose in (X, np.ascontiguousarray(X)):
            surface_rotation_into(pose[:3, :3], z, out)
            assert np.array_equal(out, surface_rotation_of(pose[:3, :3], z)), seed


def test_all_finite():
    from drake_hid.geometry.kernels import all_finite
    vector = RNG.normal(size=9)
    assert all_finite(vector) and all_finite(np.full(3, 1e308))
    for bad in (np.nan, np.inf, -np.inf):
        vector[4] = bad
        assert not all_finite(vector)


def test_actuated_torques_into_is_the_numpy_expression_bitwise():
    """Tolerance 0: the products are numpy's BLAS routines on the same layouts (M in Fortran
    order, as pydrake returns it)."""
    from drake_hid.robot.kernels import actuated_torques_into
    M = np.asfortranarray(RNG.normal(size=(NV, NV)))
    h, y, Jc_T = RNG.normal(size=NV), RNG.normal(size=NV + NW), RNG.normal(size=(NV, NW))
    actuated = np.arange(6, NV)
    out = np.zeros(NV - 6)
    actuated_torques_into(M, h, Jc_T, y, NV, actuated, out)
    assert np.array_equal(out, (M @ y[:NV] + h - Jc_T @ y[NV:])[actuated])


def test_a_kernels_first_compile_prints_no_performance_hint():
    """Compiling the active-set kernel afresh (its own source, a new dispatcher, no cache) in a
    plain Python process emits no NumbaPerformanceWarning under the project's filter
    (drake_hid/compiled.py), though its products on transposed row blocks do raise one: a new
    user's first run stays quiet. (In a subprocess: pytest puts its own filters in front.)"""
    import subprocess
    import sys

    code = """
import sys, warnings
import numba, numpy as np
from numba.core.errors import NumbaPerformanceWarning
from drake_hid.hqp import active_set
rng = np.random.default_rng(3)
r = 4
arguments = (rng.standard_normal((3, r)), rng.standard_normal(3), np.zeros((0, r)), np.zeros(0),
             rng.standard_normal((2, r)), np.ones(2), np.zeros(r), 1e-9, 1e-9, 8, np.empty(r))
with warnings.catch_warnings(record=True) as caught:
    if sys.argv[1] == "always":
        warnings.simplefilter("always")
    numba.njit(active_set.solve_on_active_set.py_func)(*arguments)
print(sum(issubclass(w.category, NumbaPerformanceWarning) for w in caught))
"""
    counts = [int(subprocess.run([sys.executable, "-c", code, mode], capture_output=True,
                                 text=True, check=True).stdout.split()[-1])
              for mode in ("project", "always")]
    assert counts[0] == 0
    assert counts[1] > 0  # the hint the filter silences


def test_load_cached_kernels_loads_the_cache_before_the_first_call(tmp_path):
    """In a process whose kernel ran before (numba's cache in a fresh NUMBA_CACHE_DIR),
    `load_cached_kernels` loads the kernel's cached signature without calling it (numba counts
    one cache hit and no compile), and a second call loads nothing; the first call then runs
    on what was loaded."""
    import os
    import subprocess
    import sys

    code = """
import sys
import numpy as np
from drake_hid import compiled
from drake_hid.geometry.kernels import all_finite
if sys.argv[1] == "call":
    all_finite(np.zeros(3))
    print(len(all_finite.signatures))
else:
    loaded = compiled.load_cached_kernels()
    before_call = len(all_finite.signatures)
    again = compiled.load_cached_kernels()
    assert all_finite(np.zeros(3))
    print(loaded, before_call, again, sum(all_finite.stats.cache_hits.values()),
          sum(all_finite.stats.cache_misses.values()), len(all_finite.signatures))
"""
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}

    def run(mode):
        return [int(word) for word in subprocess.run(
            [sys.executable, "-c", code, mode], capture_output=True, text=True, check=True,
            env=environment).stdout.split()]

    assert run("call") == [1]
    loaded, before_call, again, hits, misses, after_call = run("load")
    assert loaded >= 1 and before_call == 1 and again == 0
    assert (hits, misses, after_call) == (1, 0, 1)
