"""A level's rows as the cascade uses them: checked finite, and rescaled where their norms lie
outside the range its tolerances are meant for (CascadeOptions.row_norm_range)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from drake_hid.errors import HqpError


class CascadeRows(NamedTuple):
    """One kind of a level's rows (inequalities or equalities) as the cascade uses them.

    Attributes:
        user_matrix: Weighted rows (V A or W B) in the user's units, shape (m, n).
        user_offset: Weighted offsets (V a or W b), shape (m,).
        matrix: The rows of the level's objective: user_matrix times the level's factor, a
            power of two that brings the level's longest row to a norm in [0.5, 1) when that
            row lies outside the cascade's row_norm_range (exact, and it leaves the level's
            optimal set as it is); the same array when the factor is 1.
        offset: user_offset times the same factor.
        scaled_matrix: matrix with every row whose 2-norm still lies outside row_norm_range
            divided by that norm (the same array if there is none): the rows the cascade tests
            and enforces.
        scaled_offset: offset divided likewise.
        factors: The divisors' inverses, 1 for the rows left as they are, shape (m,); None if
            no row was rescaled.
    """

    user_matrix: np.ndarray
    user_offset: np.ndarray
    matrix: np.ndarray
    offset: np.ndarray
    scaled_matrix: np.ndarray
    scaled_offset: np.ndarray
    factors: np.ndarray | None


# Rows with a 2-norm below this (the smallest normal double) count as zero rows: 1 / norm would
# overflow.
SMALLEST_NORM = np.finfo(float).tiny


def row_norms(matrix):
    """The rows' 2-norms, without the over- or underflow of their squares (entries beyond
    1e+-154): each row is divided by its largest entry first."""
    largest = np.max(np.abs(matrix), axis=1)
    norms = np.zeros_like(largest)
    nonzero = largest >= SMALLEST_NORM
    norms[nonzero] = largest[nonzero] * np.linalg.norm(
        matrix[nonzero] / largest[nonzero, None], axis=1)
    return norms


def row_factors(norms, norm_range):
    """1 / norm for the rows whose 2-norm (norms) lies outside norm_range, 1 for the others and
    for zero rows, or None if no row is outside."""
    lower, upper = norm_range
    outside = (norms >= SMALLEST_NORM) & ((norms < lower) | (norms > upper))
    if not np.any(outside):
        return None
    factors = np.ones_like(norms)
    factors[outside] = 1.0 / norms[outside]
    return factors


def non_finite_rows_error(level, arrays):
    """The HqpError for the first of `arrays` ((name, array) pairs) with a NaN or an infinity."""
    for array_name, array in arrays:
        if array is None:
            continue
        bad = ~np.isfinite(array)
        if not np.any(bad):
            continue
        rows = np.flatnonzero(bad.any(axis=1) if array.ndim == 2 else bad)
        first = tuple(int(i) for i in np.argwhere(bad)[0])
        index = ", ".join(str(i) for i in first)
        return HqpError(
            f"level '{level.name}': non-finite input: {array_name} has NaN or inf in row(s) "
            f"{rows[:10].tolist()}{' ...' if rows.size > 10 else ''} (first {array_name}[{index}] "
            f"= {array[first]}); every entry of A, a, B, b must be finite (were the arrays "
            f"written after the Level was built?)",
            level_name=level.name,
            status="non-finite input",
            details={"array": array_name, "rows": rows.tolist()},
        )
    return None


def rescaled_rows(weighted, row_norm_range):
    """The CascadeRows of a level with a row outside row_norm_range (see CascadeRows).

    Args:
        weighted: ((V A, V a), (W B, W b)), finite.
        row_norm_range: (lower, upper).
    """
    lower, upper = row_norm_range
    norms = [row_norms(matrix) for matrix, _ in weighted]
    longest = max((n.max() for n in norms if n.size), default=0.0)
    level_factor = 1.0
    if not lower <= longest <= upper and longest >= SMALLEST_NORM:
        # A power of two: exact, and a positive factor leaves the level's optimal set as it is.
        level_factor = math.ldexp(1.0, -math.frexp(longest)[1])
    result = []
    for (user_matrix, user_offset), user_norms in zip(weighted, norms):
        if level_factor == 1.0:
            matrix, offset = user_matrix, user_offset
        else:
            matrix, offset = level_factor * user_matrix, level_factor * user_offset
        factors = row_factors(level_factor * user_norms, row_norm_range)
        if factors is None:
            result.append(CascadeRows(user_matrix, user_offset, matrix, offset, matrix,
                                      offset, None))
        else:
            result.append(CascadeRows(user_matrix, user_offset, matrix, offset,
                                      factors[:, None] * matrix, factors * offset, factors))
    return result[0], result[1]
