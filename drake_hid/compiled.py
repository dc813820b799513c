"""The project's decorator for compiled kernels (numba).

A kernel is compiled on its first call (or, given a signature, when its module is imported) and
cached on disk (numba's cache: `__pycache__` beside its module, else the user's cache directory,
or NUMBA_CACHE_DIR), so that a later process loads it in milliseconds. Where no cache location
can be written (a read-only install run without a writable home), it is compiled in each
process instead of failing at import.

Numba's performance hints about non-contiguous operands are silenced for the project's own
modules: the kernels' products on sliced and transposed blocks (an active set's rows, an
inherited-row stack) are of a few dozen entries, and the hint would otherwise be the first
thing a new user's first run prints, while the kernels compile.
"""

import warnings

from numba import njit
from numba.core.errors import NumbaPerformanceWarning

warnings.filterwarnings("ignore", category=NumbaPerformanceWarning, module=r".*drake_hid")


def kernel(function_or_signature=None, **options):
    """`numba.njit(cache=True)`, or `numba.njit` where numba finds nowhere to cache.

    Use as `@kernel`, or `@kernel("void(float64[:], ...)")` to compile eagerly for one
    signature; keyword options go to njit (`@kernel(inline="always")` for a small step a
    kernel calls per sub-step, which numba would otherwise call, not inline)."""
    if callable(function_or_signature):
        return _compile(function_or_signature, (), options)
    signature = () if function_or_signature is None else (function_or_signature,)
    return lambda function: _compile(function, signature, options)


def _compile(function, signature, options=None):
    options = options or {}
    try:
        return njit(*signature, cache=True, **options)(function)
    except RuntimeError:
        return njit(*signature, **options)(function)
