"""The project's decorator for compiled kernels (numba).

A kernel is compiled on its first call and cached on disk (numba's cache: `__pycache__` beside
its module, else the user's cache directory, or NUMBA_CACHE_DIR), so that a later process loads
it in milliseconds. Where no cache location can be written (a read-only install run without a
writable home), it is compiled in each process instead of failing at import.
"""

from numba import njit


def kernel(function):
    """`numba.njit(cache=True)`, or `numba.njit` where numba finds nowhere to cache."""
    try:
        return njit(cache=True)(function)
    except RuntimeError:
        return njit(function)
