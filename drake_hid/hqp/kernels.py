"""Compiled kernels (numba) for the cascade's per-level row tests.

Each replaces several numpy calls on a matrix of a few dozen rows, where the calls' overhead was
the cost. Compiled on first use and cached (`drake_hid.compiled`).
"""

from __future__ import annotations

import math

from drake_hid.compiled import kernel


@kernel
def squared_row_norm_range(matrix):
    """(shortest, longest) squared 2-norm over the rows of matrix that are not zero rows.

    A zero row (every entry 0) is left out (inf, 0 when all are). A row with nonzero entries
    whose squares underflow to 0 counts as shortest 0. NaN if an entry is NaN, longest inf if
    one is infinite (or a square overflows).
    """
    shortest = math.inf
    longest = 0.0
    for i in range(matrix.shape[0]):
        total = 0.0
        nonzero = False
        for j in range(matrix.shape[1]):
            value = matrix[i, j]
            total += value * value
            nonzero = nonzero or value != 0.0
        if total != total:
            return math.nan, math.nan
        if total == 0.0 and not nonzero:
            continue
        shortest = min(shortest, total)
        longest = max(longest, total)
    return shortest, longest


@kernel
def max_excess(G, h, y):
    """max_i (G y - h)_i, -inf for no rows, NaN if a row's is."""
    largest = -math.inf
    for i in range(G.shape[0]):
        total = -h[i]
        for j in range(G.shape[1]):
            total += G[i, j] * y[j]
        if total != total:
            return total  # NaN: no comparison with it holds
        largest = max(largest, total)
    return largest


@kernel
def squared_norm(vector):
    """vector'vector, as a loop (inf where it overflows, NaN if an entry is NaN)."""
    total = 0.0
    for i in range(vector.shape[0]):
        total += vector[i] * vector[i]
    return total


@kernel
def level_squared_norms(A, a, B, b):
    """A level's row check in one call: squared_row_norm_range(A), a'a,
    squared_row_norm_range(B), b'b (six values)."""
    a_shortest, a_longest = squared_row_norm_range(A)
    b_shortest, b_longest = squared_row_norm_range(B)
    return a_shortest, a_longest, squared_norm(a), b_shortest, b_longest, squared_norm(b)
