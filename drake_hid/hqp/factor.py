"""Cheap factorisations for the cascade's common cases, each with a certificate.

The cascade decides a level's rank by SVD (`CascadeOptions.rank_tolerance`) and the last level's
shortcut by the eigenvalues of its normal matrix. Both decisions are expensive for what they
usually find: rows of full rank and well conditioned. The functions here find that case with a
QR or Cholesky factorisation (LAPACK, through SciPy) and a bound on the smallest singular value
that is conservative: when they answer, the SVD or eigenvalue test would have decided the same
way (the QR certificate by a margin of orders of magnitude over rounding; the Cholesky one by a
factor of at least the column count, which at two columns is as close as the eigenvalues'
own rounding, and where the two could differ both solve to about 1e-8); when they cannot
certify it they return None and the cascade takes its general path.

Bounds used: for a nonsingular triangular factor T of E (E^T = Q T, or E^T E = L L^T),
``s_min(E) >= 1 / |T^-1|_F`` and ``s_max(E) <= |E|_F``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import lapack

from drake_hid.hqp.lapack import ormqr_work_size

# Certified only when s_min > CONDITION_LIMIT * max(1, s_max): far above any rank tolerance the
# cascade uses (1e-9 by default; the certificate refuses tolerances not below the limit), and
# well conditioned enough that the factor's rounding errors (about eps / CONDITION_LIMIT
# relative) cannot move the decision.
CONDITION_LIMIT = 1e-4


_UPPER_MASKS: dict[int, np.ndarray] = {}


def _inverse_frobenius(upper: np.ndarray) -> float:
    """|T^-1|_F for the upper-triangular T in upper (the entries below its diagonal ignored),
    inf if T is singular."""
    inverse, info = lapack.dtrtri(upper, lower=0)
    if info != 0:
        return math.inf
    n = inverse.shape[0]
    mask = _UPPER_MASKS.get(n)
    if mask is None:
        mask = _UPPER_MASKS.setdefault(n, np.triu(np.ones((n, n), dtype=bool)))
    # dtrtri leaves the strictly lower part as it found it: only the upper part is T^-1.
    entries = inverse[mask]
    return math.sqrt(entries @ entries)


class RowSpace:
    """A wide matrix E (m x r, m <= r) certified of full row rank, factored as E^T = Q [T; 0]
    with Q kept as dgeqrf's reflectors: its products by dormqr, never formed whole.

    Attributes:
        null_space: Orthonormal basis of E's null space, Q's last r - m columns (Q [0; I]),
            shape (r, r - m), Fortran order.
    """

    def __init__(self, reflectors: np.ndarray, tau: np.ndarray, upper: np.ndarray, rank: int):
        self._reflectors = reflectors
        self._tau = tau
        self._upper = upper
        self.rank = rank
        r = reflectors.shape[0]
        last = np.zeros((r, r - rank), order="F")
        last[rank:] = np.eye(r - rank)
        self.null_space = self._times_q(last)

    def _times_q(self, c: np.ndarray) -> np.ndarray:
        """Q c for the Fortran-ordered c (r x n), in place."""
        if c.shape[1] == 0:
            return c
        product, _, info = lapack.dormqr("L", "N", self._reflectors, self._tau, c,
                                         ormqr_work_size(c.shape[1]), overwrite_c=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"dormqr failed (info {info})")
        return product

    def minimum_norm_solution(self, rhs: np.ndarray) -> np.ndarray:
        """The u of least norm with E u = rhs: Q [T'^-1 rhs; 0]."""
        c, info = lapack.dtrtrs(self._upper, rhs, lower=0, trans=1)
        padded = np.zeros((self._reflectors.shape[0], 1), order="F")
        padded[:self.rank, 0] = c
        return self._times_q(padded)[:, 0]


def _certified_qr(A: np.ndarray, rank_tolerance: float):
    """A = Q [T; 0] (A tall, k columns) with T certified of singular values above
    CONDITION_LIMIT max(1, |A|_F): (qr, tau, T) as LAPACK's dgeqrf leaves them, else None."""
    k = A.shape[1]
    if k == 0 or A.shape[0] < k or not rank_tolerance < CONDITION_LIMIT:
        return None
    qr, tau, _, info = lapack.dgeqrf(A)
    if info != 0:
        return None
    upper = qr[:k]
    bound = _inverse_frobenius(upper)
    flat = A.ravel(order="K")  # (in memory order: a view for E.T too)
    squared_norm = float(flat @ flat)
    # (max(1.0, NaN) is 1.0: a non-finite A is refused here, whatever LAPACK made of it.)
    if not (math.isfinite(squared_norm)
            and bound * CONDITION_LIMIT * max(1.0, math.sqrt(squared_norm)) < 1.0):
        return None
    return qr, tau, upper


def full_row_rank(E: np.ndarray, rank_tolerance: float) -> RowSpace | None:
    """E's row space and null space if E (m x r) has full row rank m, certified so that an SVD
    with `rank_tolerance` (singular value s counts when s > rank_tolerance max(1, s_max)) finds
    rank m too; else None. E must be finite."""
    m, r = E.shape
    factored = _certified_qr(E.T, rank_tolerance)
    if factored is None:
        return None
    qr, tau, upper = factored
    return RowSpace(qr, tau, upper, m)


class NormalEquations:
    """A tall matrix E (m x r, m >= r) certified of full column rank, factored as
    E^T E = L L^T."""

    def __init__(self, cholesky: np.ndarray):
        self._cholesky = cholesky

    @classmethod
    def factor(cls, normal: np.ndarray) -> NormalEquations | None:
        """From E^T E itself (positive definite), or None if Cholesky finds it is not."""
        cholesky, info = lapack.dpotrf(normal, lower=1, clean=0)
        return cls(cholesky) if info == 0 else None

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """(E^T E)^-1 rhs."""
        x, info = lapack.dpotrs(self._cholesky, rhs, lower=1)
        return x


def well_conditioned_normal_equations(E: np.ndarray, condition_limit: float
                                      ) -> NormalEquations | None:
    """E^T E's Cholesky factor if E has full column rank with s_min > condition_limit s_max,
    certified (conservatively: None can also mean the bound was too weak to tell)."""
    m, r = E.shape
    if r == 0 or m < r:
        return None
    normal = E.T @ E
    cholesky, info = lapack.dpotrf(normal, lower=1, clean=0)
    if info != 0:
        return None
    # dpotrf leaves the upper triangle as it found it; L^T is upper triangular with L^T's singular values those of E.
    bound = _inverse_frobenius(cholesky.T)
    flat = E.ravel()
    if not bound * condition_limit * math.sqrt(flat @ flat) < 1.0:
        return None
    return NormalEquations(cholesky)
