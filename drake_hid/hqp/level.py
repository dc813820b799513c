"""Typed values of the hierarchy: a level's rows, and what the cascade found for it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from drake_hid.errors import HqpError
from drake_hid.hqp.kernels import level_squared_norms
from drake_hid.hqp.rows import CascadeRows, non_finite_rows_error, rescaled_rows

def _describe_shape(value):
    """What a value that numpy could not make an array of looks like: "2 rows of lengths
    [2, 1]" for the ragged [[1, 2], [3]]."""
    try:
        lengths = [len(item) for item in value]
    except TypeError:
        return f"{type(value).__name__} {value!r}"
    return f"{len(lengths)} row(s) of lengths {lengths}"


def _as_float_array(value, level_name, array_name, valid_shape):
    try:
        return np.asarray(value, dtype=float)
    except (ValueError, TypeError) as error:
        # Ragged nested lists, or entries that are not numbers: numpy's message names neither
        # the level nor the array.
        raise HqpError(
            f"level '{level_name}': {array_name} must be a rectangular array of numbers, "
            f"shape {valid_shape}; got {_describe_shape(value)} (numpy: {error})",
            level_name=level_name,
            status="invalid",
        ) from None


def _as_matrix(value, level_name, array_name, rows_name):
    matrix = _as_float_array(value, level_name, array_name, f"({rows_name}, n)")
    if matrix.ndim != 2:
        raise HqpError(
            f"level '{level_name}': {array_name} must be 2-D, shape ({rows_name}, n), "
            f"got shape {matrix.shape}",
            level_name=level_name,
            status="invalid",
        )
    return matrix


def _as_vector(value, level_name, array_name, expected_length):
    vector = _as_float_array(value, level_name, array_name, f"({expected_length},)")
    if vector.ndim == 2 and 1 in vector.shape:
        vector = vector.reshape(-1)
    if vector.shape != (expected_length,):
        raise HqpError(
            f"level '{level_name}': {array_name} must have shape ({expected_length},), "
            f"got shape {vector.shape}",
            level_name=level_name,
            status="invalid",
        )
    return vector


def _check_finite(array, level_name, array_name):
    if not np.all(np.isfinite(array)):
        bad = np.argwhere(~np.isfinite(array))[:5].tolist()
        raise HqpError(
            f"level '{level_name}': {array_name} has non-finite entries at {bad}",
            level_name=level_name,
            status="invalid",
        )


@dataclass
class Level:
    """One priority level of the hierarchy.

    The rows are inequalities ``A y + a <= 0`` and equalities ``B y + b = 0``. With per-row weights
    V = diag(weights_ineq), W = diag(weights_eq) the level's problem in the cascade is::
        min_{u, v}  |v|^2 + |W (B y + b)|^2
        s.t.        V (A y + a) <= v,   y = y*_{k-1} + Z_{k-1} u,
                    (every earlier level's inequalities at their optimal slacks)

    Arrays are converted to float64 (no copy if they already are) and validated here; a missing
    pair (A, a) or (B, b) means no rows of that kind. A controller may rewrite their entries in
    place between solves (not their shapes); every solve checks them finite again
    (cascade_rows).

    Attributes:
        A: Inequality rows, shape (m_i, n).
        a: Inequality offsets, shape (m_i,).
        B: Equality rows, shape (m_e, n).
        b: Equality offsets, shape (m_e,).
        name: Name used in reports and error messages.
        weights_ineq: Positive per-row weights V, shape (m_i,); default ones.
        weights_eq: Positive per-row weights W, shape (m_e,); default ones.
    """

    A: np.ndarray | None = None
    a: np.ndarray | None = None
    B: np.ndarray | None = None
    b: np.ndarray | None = None
    name: str = ""
    weights_ineq: np.ndarray | None = None
    weights_eq: np.ndarray | None = None

    def __post_init__(self):
        # Kept between solves (see cascade_rows): arrays of no rows, and the rows as given.
        self._empty_rows = None
        self._rows_as_given = None
        name = self.name
        if (self.A is None) != (self.a is None):
            raise HqpError(
                f"level '{name}': A and a must be given together, got "
                f"A={'None' if self.A is None else np.shape(self.A)}, "
                f"a={'None' if self.a is None else np.shape(self.a)}",
                level_name=name,
                status="invalid",
            )
        if (self.B is None) != (self.b is None):
            raise HqpError(
                f"level '{name}': B and b must be given together, got "
                f"B={'None' if self.B is None else np.shape(self.B)}, "
                f"b={'None' if self.b is None else np.shape(self.b)}",
                level_name=name,
                status="invalid",
            )
        num_columns = None
        if self.A is not None:
            self.A = _as_matrix(self.A, name, "A", "m_i")
            self.a = _as_vector(self.a, name, "a", self.A.shape[0])
            _check_finite(self.A, name, "A")
            _check_finite(self.a, name, "a")
            num_columns = self.A.shape[1]
        if self.B is not None:
            self.B = _as_matrix(self.B, name, "B", "m_e")
            self.b = _as_vector(self.b, name, "b", self.B.shape[0])
            _check_finite(self.B, name, "B")
            _check_finite(self.b, name, "b")
            if num_columns is not None and self.B.shape[1] != num_columns:
                raise HqpError(
                    f"level '{name}': A has {num_columns} columns but B has {self.B.shape[1]} "
                    f"(A shape {self.A.shape}, B shape {self.B.shape})",
                    level_name=name,
                    status="invalid",
                )
        for weights_name, rows in (("weights_ineq", self.num_inequalities),
                                   ("weights_eq", self.num_equalities)):
            weights = getattr(self, weights_name)
            if weights is None:
                continue
            weights = _as_vector(weights, name, weights_name, rows)
            _check_finite(weights, name, weights_name)
            if rows and not np.all(weights > 0.0):
                raise HqpError(
                    f"level '{name}': {weights_name} must be > 0, got min {weights.min()}",
                    level_name=name,
                    status="invalid",
                )
            setattr(self, weights_name, weights)

    @property
    def num_inequalities(self) -> int:
        """m_i, the number of inequality rows."""
        return 0 if self.A is None else self.A.shape[0]

    @property
    def num_equalities(self) -> int:
        """m_e, the number of equality rows."""
        return 0 if self.B is None else self.B.shape[0]

    @property
    def num_columns(self) -> int | None:
        """n as given by A or B, None if the level has neither."""
        if self.A is not None:
            return self.A.shape[1]
        if self.B is not None:
            return self.B.shape[1]
        return None

    def _raise_if_not_finite(self, kind):
        names = ("A", "a", "weights_ineq") if kind == 0 else ("B", "b", "weights_eq")
        error = non_finite_rows_error(self, [(name, getattr(self, name)) for name in names])
        if error is not None:
            raise error
        # Finite entries whose squares overflowed: cascade_rows finds them out of range.

    def _no_rows(self, num_variables):
        if self._empty_rows is None or self._empty_rows[0].shape[1] != num_variables:
            self._empty_rows = (np.zeros((0, num_variables)), np.zeros(0))
        return self._empty_rows

    def weighted_inequalities(self, num_variables: int) -> tuple[np.ndarray, np.ndarray]:
        """V A, shape (m_i, n), and V a, shape (m_i,)."""
        if self.A is None:
            return self._no_rows(num_variables)
        if self.weights_ineq is None:
            return self.A, self.a
        return self.weights_ineq[:, None] * self.A, self.weights_ineq * self.a

    def weighted_equalities(self, num_variables: int) -> tuple[np.ndarray, np.ndarray]:
        """W B, shape (m_e, n), and W b, shape (m_e,)."""
        if self.B is None:
            return self._no_rows(num_variables)
        if self.weights_eq is None:
            return self.B, self.b
        return self.weights_eq[:, None] * self.B, self.weights_eq * self.b

    def cascade_rows(self, num_variables: int,
                     row_norm_range: tuple[float, float]) -> tuple[CascadeRows, CascadeRows]:
        """The weighted inequality and equality rows, checked finite, with the rows whose 2-norm
        lies outside row_norm_range rescaled (see CascadeOptions.row_norm_range, CascadeRows).

        Called by the cascade on every solve, since a controller rewrites the arrays in place:
        the check costs one row-norm pass over each matrix and one dot product per offset
        vector (a NaN or inf makes them non-finite); only then are the entries searched.

        Raises:
            HqpError: an entry of A, a, B or b (or of the weights) is NaN or infinite; the
                message names the level, the array and the rows.
        """
        A, a = self.weighted_inequalities(num_variables)
        B, b = self.weighted_equalities(num_variables)
        lower, upper = row_norm_range
        # The shortest and longest squared row norm over both kinds of rows; NaN if an entry is
        # NaN, inf if one is infinite (or a square overflowed). One kernel call for both kinds.
        a_shortest, a_longest, a_squared, b_shortest, b_longest, b_squared = \
            level_squared_norms(A, a, B, b)
        shortest, longest = math.inf, 0.0
        if A.shape[0]:
            if not (math.isfinite(a_longest) and math.isfinite(a_squared)):
                self._raise_if_not_finite(0)
            shortest, longest = a_shortest, a_longest
        if B.shape[0]:
            if not (math.isfinite(b_longest) and math.isfinite(b_squared)):
                self._raise_if_not_finite(1)
            shortest = min(shortest, b_shortest)
            longest = max(longest, b_longest)
        weighted = ((A, a), (B, b))
        if (lower * lower <= shortest and longest <= upper * upper
                or A.shape[0] + B.shape[0] == 0):
            # Every row of ordinary scale (the controller's case), or no rows: as given. A
            # controller passes the same arrays every tick, so the answer is kept.
            kept = self._rows_as_given
            if (kept is None or kept[0].matrix is not A or kept[0].offset is not a
                    or kept[1].matrix is not B or kept[1].offset is not b):
                kept = (CascadeRows(A, a, A, a, A, a, None), CascadeRows(B, b, B, b, B, b, None))
                self._rows_as_given = kept
            return kept
        return rescaled_rows(weighted, row_norm_range)


@dataclass
class LevelSolution:
    """What the cascade found for one level, evaluated at the final y.

    Attributes:
        name: The level's name.
        v: Inequality slacks max(0, V (A y + a)), shape (m_i,), >= 0, in the units of the rows
            as given (whatever rescaling CascadeOptions.row_norm_range made inside).
        w: Weighted equality residuals W (B y + b), shape (m_e,), likewise.
        status: "qp" (solved by OSQP), "closed_form" (least squares, no QP needed),
            "deferred" (passed down unsolved with zero slacks; verified by the later levels),
            "skipped" (the remaining null space was empty, or an earlier level failed), "failed".
        solve_time_s: Wall time spent on this level [s].
        iterations: OSQP iterations (0 if no QP was solved).
        null_space_dim: Dimension of the remaining null space after this level.
    """

    name: str
    v: np.ndarray
    w: np.ndarray
    status: str
    solve_time_s: float = 0.0
    iterations: int = 0
    null_space_dim: int = 0

    @property
    def objective(self) -> float:
        """The level's objective |v|^2 + |w|^2 at the final y."""
        return float(self.v @ self.v + self.w @ self.w)


@dataclass
class HqpSolution:
    """Result of a cascade.

    Attributes:
        y: Decision vector, shape (n,). Always finite.
        levels: One LevelSolution per level, in priority order.
        success: False only if a level failed and the options asked not to raise.
        solve_time_s: Wall time of the whole cascade [s].
    """

    y: np.ndarray
    levels: list[LevelSolution] = field(default_factory=list)
    success: bool = True
    solve_time_s: float = 0.0
