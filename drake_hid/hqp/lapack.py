"""SciPy's own LAPACK and BLAS routines, callable from compiled kernels.

The cascade's factorisations (`factor.py`) call LAPACK through `scipy.linalg.lapack`; the
compiled closed-form path (`closed_form.py`) calls the same routines of the same library through
`scipy.linalg.cython_lapack` (and `cython_blas` for the one product numpy computes by `dsyrk`),
with the arguments SciPy's wrappers pass, so that both paths round alike. Each routine is
bound by name (an LLVM symbol registered at import), which keeps the kernels cacheable on disk.

Each wrapper works in place on Fortran-ordered arrays (the layout LAPACK reads) and returns
LAPACK's `info`.
"""

from __future__ import annotations

import llvmlite.binding as llvm
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import get_cython_function_address, intrinsic

from drake_hid.compiled import kernel

_POINTER = types.voidptr


def _external(module: str, name: str, num_arguments: int):
    """The routine `name` of scipy.linalg.cython_<module> as a function of pointers."""
    symbol = f"drake_hid_{module}_{name}"
    llvm.add_symbol(symbol, get_cython_function_address(f"scipy.linalg.cython_{module}", name))
    return types.ExternalFunction(symbol, types.void(*([_POINTER] * num_arguments)))


_dgeqrf = _external("lapack", "dgeqrf", 8)
_dormqr = _external("lapack", "dormqr", 13)
_dtrtri = _external("lapack", "dtrtri", 6)
_dtrtrs = _external("lapack", "dtrtrs", 10)
_dpotrf = _external("lapack", "dpotrf", 5)
_dpotrs = _external("lapack", "dpotrs", 8)
_dsyrk = _external("blas", "dsyrk", 10)


@intrinsic
def address(typingctx, array):
    """(Compiled code only.) The address of an array's first entry, as a void pointer."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context, builder, signature, arguments):
        data = context.make_array(signature.args[0])(context, builder, arguments[0]).data
        return builder.bitcast(data, ir.IntType(8).as_pointer())

    return types.voidptr(array), codegen


# The Fortran character arguments.
_UPPER, _LOWER, _NON_UNIT, _TRANSPOSE, _NO_TRANSPOSE = (ord(c) for c in "ULNTN")
_LEFT = ord("L")


@kernel
def ormqr_work_size(columns):
    """The workspace both paths give dormqr for a product with `columns` columns: blocked
    LAPACK's (columns x 64, and its 65 x 64 block reflector), so that both take the same
    (blocked or unblocked) path and round alike."""
    return max(1, columns) * 64 + 65 * 64


@kernel
def geqrf(a, tau, work):
    """QR in place of the Fortran-ordered a (m x k, m >= k): LAPACK's dgeqrf, with tau (k,)
    and work (lwork,) as scipy.linalg.lapack.dgeqrf leaves them."""
    m, k = a.shape
    ints = np.array([m, k, max(1, m), work.shape[0], 0], dtype=np.int32)
    _dgeqrf(address(ints[0:]), address(ints[1:]), address(a), address(ints[2:]),
            address(tau), address(work), address(ints[3:]), address(ints[4:]))
    return ints[4]


@kernel
def ormqr(a, tau, c, work):
    """Q c in place of the Fortran-ordered c (r x n), Q = H_1 ... H_k of dgeqrf's reflectors in
    the Fortran-ordered a (r x k) and tau (k,): LAPACK's dormqr (left, not transposed), with
    work (ormqr_work_size(n),) as scipy.linalg.lapack.dormqr is given it."""
    r, n = c.shape
    chars = np.array([_LEFT, _NO_TRANSPOSE], dtype=np.uint8)
    ints = np.array([r, n, tau.shape[0], max(1, a.shape[0]), max(1, r), work.shape[0], 0],
                    dtype=np.int32)
    _dormqr(address(chars[0:]), address(chars[1:]), address(ints[0:]), address(ints[1:]),
            address(ints[2:]), address(a), address(ints[3:]), address(tau), address(c),
            address(ints[4:]), address(work), address(ints[5:]), address(ints[6:]))
    return ints[6]


@kernel
def trtri_upper(a):
    """The inverse of the upper triangle of the Fortran-ordered a (n x n) in place of it
    (dtrtri, non-unit diagonal; the strictly lower part is left as it is)."""
    n = a.shape[0]
    chars = np.array([_UPPER, _NON_UNIT], dtype=np.uint8)
    ints = np.array([n, max(1, n), 0], dtype=np.int32)
    _dtrtri(address(chars[0:]), address(chars[1:]), address(ints[0:]), address(a),
            address(ints[1:]), address(ints[2:]))
    return ints[2]


@kernel
def trtrs_upper_transposed(a, b):
    """Solves T' x = b in place of b (n,), T the upper triangle of the Fortran-ordered a
    (dtrtrs, transposed, non-unit diagonal)."""
    n = a.shape[0]
    chars = np.array([_UPPER, _TRANSPOSE, _NON_UNIT], dtype=np.uint8)
    ints = np.array([n, 1, max(1, n), max(1, n), 0], dtype=np.int32)
    _dtrtrs(address(chars[0:]), address(chars[1:]), address(chars[2:]), address(ints[0:]),
            address(ints[1:]), address(a), address(ints[2:]), address(b),
            address(ints[3:]), address(ints[4:]))
    return ints[4]


@kernel
def potrf_lower(a):
    """Cholesky factor L in the lower triangle of the Fortran-ordered a (n x n) in place
    (dpotrf; the strictly upper part is left as it is)."""
    n = a.shape[0]
    chars = np.array([_LOWER], dtype=np.uint8)
    ints = np.array([n, max(1, n), 0], dtype=np.int32)
    _dpotrf(address(chars), address(ints[0:]), address(a), address(ints[1:]),
            address(ints[2:]))
    return ints[2]


@kernel
def potrs_lower(a, b):
    """Solves L L' x = b in place of b (n,), L the lower triangle of the Fortran-ordered a
    (dpotrs)."""
    n = a.shape[0]
    chars = np.array([_LOWER], dtype=np.uint8)
    ints = np.array([n, 1, max(1, n), max(1, n), 0], dtype=np.int32)
    _dpotrs(address(chars), address(ints[0:]), address(ints[1:]), address(a),
            address(ints[2:]), address(b), address(ints[3:]), address(ints[4:]))
    return ints[4]


@kernel
def gram(E):
    """E' E for the C-ordered E (m x r), computed as numpy computes `E.T @ E` (BLAS dsyrk on the
    upper triangle, mirrored), shape (r, r)."""
    m, r = E.shape
    out = np.zeros((r, r))
    if r == 0:
        return out
    chars = np.array([_UPPER, _NO_TRANSPOSE], dtype=np.uint8)
    ints = np.array([r, m, max(1, r), max(1, r)], dtype=np.int32)
    scalars = np.array([1.0, 0.0])
    # E's memory is E' in Fortran order (r x m); out is symmetric, so either order.
    _dsyrk(address(chars[0:]), address(chars[1:]), address(ints[0:]), address(ints[1:]),
           address(scalars[0:]), address(E), address(ints[2:]), address(scalars[1:]),
           address(out), address(ints[3:]))
    # dsyrk wrote the upper triangle in Fortran order, out[j, i] for i <= j in C terms.
    for i in range(r):
        for j in range(i + 1, r):
            out[i, j] = out[j, i]
    return out

