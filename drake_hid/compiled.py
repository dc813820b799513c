"""The project's decorator for compiled kernels (numba).

A kernel is compiled on its first call (or, given a signature, when its module is imported) and
cached on disk (numba's cache: `__pycache__` beside its module, else the user's cache directory,
or NUMBA_CACHE_DIR), so that a later process loads it in milliseconds. Where no cache location
can be written (a read-only install run without a writable home), it is compiled in each
process instead of failing at import.

Numba loads a cached kernel on its first call, a few milliseconds each: the first control tick
of a process would spend about 0.1 s on it. `load_cached_kernels` loads the kernels' cached
signatures ahead of that (`build_diagram` calls it), so that the first tick runs at nearly the
speed of the rest.

Numba's performance hints about non-contiguous operands are silenced for the project's own
modules: the kernels' products on sliced and transposed blocks (an active set's rows, an
inherited-row stack) are of a few dozen entries, and the hint would otherwise be the first
thing a new user's first run prints, while the kernels compile.
"""

import os
import sys
import types
import warnings

from numba import njit
from numba.core.errors import NumbaPerformanceWarning

warnings.filterwarnings("ignore", category=NumbaPerformanceWarning, module=r".*drake_hid")


# Every kernel `kernel` made, for `load_cached_kernels`, and how many of them it has read the
# cache of (their first entries: kernels are appended as their modules are imported).
KERNELS = []
_cache_read = 0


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
        dispatcher = njit(*signature, cache=True, **options)(function)
    except RuntimeError:
        dispatcher = njit(*signature, **options)(function)
    KERNELS.append(dispatcher)
    return dispatcher


def load_cached_kernels() -> int:
    """Loads, for every kernel made since the last call that Python code may call (see
    `_called_only_by_kernels`), each signature numba's disk cache holds for the kernel's
    current code, unless loaded already. Entries whose cached code is missing are left for the
    kernel's first call; one whose code exists but fails to load is compiled here, as its first
    call would compile it, and an error doing so is left for that call to report. Returns how
    many signatures it loaded from the cache.

    Reads numba's cache index through numba's internals (0.6x): where they differ, or the JIT
    is disabled, it loads nothing and the kernels load on their first calls."""
    global _cache_read
    count = len(KERNELS)
    kernels, _cache_read = KERNELS[_cache_read:count], count
    if not kernels:
        return 0
    internal = _called_only_by_kernels()
    loaded = 0
    for dispatcher in kernels:
        if id(dispatcher) in internal:
            continue
        try:
            if not dispatcher._can_compile:
                continue        # given its signature: compiled or loaded at import
            cache = dispatcher._cache
            index = cache._cache_file._load_index()
            codegen = dispatcher.targetctx.codegen()
            wanted = [key[0] for key, data_file in index.items()
                      if key == cache._index_key(key[0], codegen)
                      and os.path.exists(os.path.join(cache._cache_path, data_file))]
            hits = sum(dispatcher.stats.cache_hits.values())
        except (AttributeError, TypeError, IndexError, OSError, EOFError):
            continue            # no disk cache for this kernel, no JIT, or another numba
        for signature in wanted:
            if tuple(signature) not in dispatcher.overloads:
                try:
                    dispatcher.compile(signature)
                except Exception:   # the kernel's first call meets (and reports) it
                    pass
        loaded += sum(dispatcher.stats.cache_hits.values()) - hits
    return loaded


def _called_only_by_kernels() -> set:
    """ids of the kernels that only other kernels' code names, not the package's Python code
    (the functions and methods of the `drake_hid` modules imported so far). A kernel's cached
    code holds the kernels it calls, so the callees' own cache entries (of the signatures their
    callers gave them) are not needed: for one push run's cache, loading every entry took
    0.57 s, these left out 0.22 s."""
    known = {id(dispatcher): dispatcher for dispatcher in KERNELS}
    by_kernels, by_python = set(), set()
    for dispatcher in KERNELS:
        function = getattr(dispatcher, "py_func", None)
        if function is not None:
            by_kernels |= _named_kernels(function.__code__, function.__globals__, known,
                                         dispatcher)
    for name, module in list(sys.modules.items()):
        if not (name == "drake_hid" or name.startswith("drake_hid.")) or module is None:
            continue
        namespace = vars(module)
        for value in list(namespace.values()):
            for function in _python_functions(value, name):
                by_python |= _named_kernels(function.__code__, namespace, known, None)
    return by_kernels - by_python


def _python_functions(value, module_name):
    """The Python functions `value` is or holds (a class's methods and properties) if defined
    in module `module_name`."""
    if isinstance(value, type):
        if value.__module__ != module_name:
            return []
        members = []
        for member in vars(value).values():
            member = getattr(member, "__func__", member)           # static, class methods
            if isinstance(member, property):
                members += [f for f in (member.fget, member.fset) if f is not None]
            elif isinstance(member, types.FunctionType):
                members.append(member)
        return members
    if isinstance(value, types.FunctionType) and value.__module__ == module_name:
        return [value]
    return []


def _named_kernels(code, namespace, known, own) -> set:
    """ids of the kernels of `known` that `code` (and the code nested in it) names through
    `namespace`, but `own`."""
    found = set()
    for name in code.co_names:
        value = namespace.get(name)
        if id(value) in known and value is not own:
            found.add(id(value))
    for constant in code.co_consts:
        if isinstance(constant, types.CodeType):
            found |= _named_kernels(constant, namespace, known, own)
    return found
