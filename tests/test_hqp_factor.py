"""The certified QR / Cholesky shortcuts (drake_hid.hqp.factor) against numpy's SVD and
eigenvalues: when they answer, they decide as the SVD / eigenvalue test would and give the same
null space and least-squares steps to rounding; they refuse what they cannot certify."""

import numpy as np
import pytest

from drake_hid.hqp.cascade import _full_rank_normal_matrix
from drake_hid.hqp.factor import full_row_rank, well_conditioned_normal_equations


def matrix(rng, rows, columns, condition):
    """rows x columns with singular values from 1 down to 1 / condition."""
    k = min(rows, columns)
    U, _ = np.linalg.qr(rng.normal(size=(rows, k)))
    V, _ = np.linalg.qr(rng.normal(size=(columns, k)))
    return U @ np.diag(np.logspace(0, -np.log10(condition), k)) @ V.T


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
@pytest.mark.parametrize("condition", [1.0, 1e2, 1e3])
def test_full_row_rank_matches_the_svd(condition, scale):
    rng = np.random.default_rng(1)
    E = scale * matrix(rng, 18, 32, condition)
    rhs = rng.normal(size=18)
    space = full_row_rank(E, 1e-9)
    _, s, Vt = np.linalg.svd(E)
    # The bound is conservative by at most sqrt(rows) on each side: certified whenever
    # s_min > 18e-4 max(1, s_max); never where s_min <= 1e-4 max(1, s_max).
    if s[-1] > 18e-4 * max(1.0, s[0]):
        assert space is not None
    if space is None:
        assert s[-1] <= 18e-4 * max(1.0, s[0])
        return
    assert space.rank == 18 and s[-1] > 1e-4 * max(1.0, s[0])
    assert np.sum(s > 1e-9 * max(1.0, s[0])) == 18
    N = space.null_space
    # An orthonormal basis of the same null space (projectors agree), to 1e-12.
    assert np.max(np.abs(N.T @ N - np.eye(14))) < 1e-12
    assert np.max(np.abs(N @ N.T - Vt[18:].T @ Vt[18:])) < 1e-12
    # The least-norm solution is pinv(E) rhs, to 1e-10 relative.
    reference = np.linalg.pinv(E) @ rhs
    u = space.minimum_norm_solution(rhs)
    assert np.linalg.norm(u - reference) <= 1e-10 * np.linalg.norm(reference)


def test_full_row_rank_refuses_what_it_cannot_certify():
    rng = np.random.default_rng(2)
    # Rank deficient, ill conditioned, too tall, too small to be told from zero, empty.
    deficient = matrix(rng, 18, 32, 1.0)
    deficient[17] = deficient[16]
    assert full_row_rank(deficient, 1e-9) is None
    assert full_row_rank(matrix(rng, 18, 32, 1e6), 1e-9) is None
    assert full_row_rank(rng.normal(size=(33, 32)), 1e-9) is None
    assert full_row_rank(1e-6 * matrix(rng, 6, 32, 1.0), 1e-9) is None
    assert full_row_rank(np.zeros((0, 32)), 1e-9) is None
    # A rank tolerance above the certificate's margin: it cannot vouch for the SVD's answer.
    assert full_row_rank(matrix(rng, 6, 32, 1.0), 1e-3) is None


@pytest.mark.parametrize("condition", [1.0, 10.0, 1e2, 1e3, 1e5, 1e7])
def test_normal_equations_never_accept_what_the_eigenvalue_test_refuses(condition):
    rng = np.random.default_rng(3)
    E = matrix(rng, 38, 14, condition)
    rhs = rng.normal(size=14)
    certified = well_conditioned_normal_equations(E, 1e-4)
    eigen = _full_rank_normal_matrix(E, 1e-4)
    if certified is not None:
        assert eigen is not None
        reference = np.linalg.solve(eigen, rhs)
        assert np.linalg.norm(certified.solve(rhs) - reference) <= \
            1e-9 * np.linalg.norm(reference)
    # The bound is conservative by at most a factor of the column count.
    if condition <= 1e4 / 14:
        assert certified is not None
    if condition > 1e4:
        assert certified is None and eigen is None
