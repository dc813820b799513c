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

Code generated at run time by other means (the capture planner's planar model, which sympy
differentiates and prints as Python in about 2.5 s) is cached beside numba's by
`generated_sources`: a later process reads the printed source instead of deriving it again.

Numba's performance hints about non-contiguous operands are silenced for the project's own
modules: the kernels' products on sliced and transposed blocks (an active set's rows, an
inherited-row stack) are of a few dozen entries, and the hint would otherwise be the first
thing a new user's first run prints, while the kernels compile.
"""

import hashlib
import json
import os
import pathlib
import stat
import sys
import tempfile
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


# The largest generated-source cache file read [bytes]; the planar model's is about 11 kB.
GENERATED_SOURCE_MAX_BYTES = 8 << 20
# Cache directories refused, each warned about once per process.
_refused_directories = set()


def generated_source_directory() -> pathlib.Path | None:
    """Where `generated_sources` keeps its files: DRAKE_HID_CACHE_DIR if set (empty: no cache),
    else `drake_hid` in XDG_CACHE_HOME or ~/.cache."""
    configured = os.environ.get("DRAKE_HID_CACHE_DIR")
    if configured is not None:
        return pathlib.Path(configured) if configured else None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "drake_hid"


def generated_sources(name: str, key_parts, generate, required=()) -> dict:
    """The dict of strings `generate()` returns, read from the cache file of `name` where that
    was written for the same `key_parts` (JSON-serialisable, numpy arrays allowed: what the
    generated text depends on, e.g. the generator's own source, its tools' versions and its
    inputs; None: no cache), else generated and written there.

    The cache is private to its user: the directory (`generated_source_directory`) is used
    only if it is a directory, not a link, of this user that no one else may write (else a
    warning says why, once, and the sources are generated); a file is read only if it is a
    regular file, not a link, with one name, of this user, that no one else may write, of at
    most `GENERATED_SOURCE_MAX_BYTES`, holding this key and only strings, the `required`
    names among them. Anything else is generated again and replaces it. Where the directory
    cannot be made or written, or on a system without POSIX owners and `O_NOFOLLOW`, the
    sources are generated in every process."""
    directory = None if key_parts is None else _private_directory()
    if directory is None:
        return generate()
    # numpy arrays and scalars as JSON lists and floats
    text = json.dumps(key_parts, sort_keys=True, default=lambda value: value.tolist())
    key = hashlib.sha256(text.encode()).hexdigest()
    path = directory / f"{name}-{key[:32]}.json"
    sources = _read_generated(path, key, required)
    if sources is None:
        sources = generate()
        _write_generated(path, key, sources)
    return sources


def _private_directory() -> pathlib.Path | None:
    directory = generated_source_directory()
    if directory is None or not hasattr(os, "getuid") or not hasattr(os, "O_NOFOLLOW"):
        return None
    try:
        directory.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = os.lstat(directory)
    except OSError:
        return None
    if stat.S_ISLNK(info.st_mode) or not stat.S_ISDIR(info.st_mode):
        reason = "is not a directory (a link or another file)"
    elif info.st_uid != os.getuid():
        reason = f"belongs to user {info.st_uid}, not to this one ({os.getuid()})"
    elif info.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        reason = f"may be written by others (mode {stat.S_IMODE(info.st_mode):o})"
    else:
        return directory
    if str(directory) not in _refused_directories:
        _refused_directories.add(str(directory))
        warnings.warn(f"drake_hid: the generated-source cache {directory} {reason}; it is not "
                      "used (the code is generated in this process). Set DRAKE_HID_CACHE_DIR to "
                      "a private directory, or to '' for no cache.", stacklevel=3)
    return None


def _read_generated(path, key, required):
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        with os.fdopen(descriptor, "rb") as file:
            info = os.fstat(file.fileno())
            if (not stat.S_ISREG(info.st_mode) or info.st_nlink != 1
                    or info.st_uid != os.getuid()
                    or info.st_mode & (stat.S_IWGRP | stat.S_IWOTH)
                    or info.st_size > GENERATED_SOURCE_MAX_BYTES):
                return None
            data = json.loads(file.read(GENERATED_SOURCE_MAX_BYTES + 1))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("key") != key:
        return None
    sources = data.get("sources")
    if not isinstance(sources, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in sources.items()):
        return None
    if any(name not in sources for name in required):
        return None
    return sources


def _write_generated(path, key, sources):
    temporary = None
    try:
        with tempfile.NamedTemporaryFile("w", dir=path.parent, prefix=path.stem,
                                         suffix=".tmp", delete=False) as file:
            temporary = file.name
            json.dump({"key": key, "sources": sources}, file)
        os.replace(temporary, path)         # replaces a link or a file at `path`, not its target
        temporary = None
    except OSError:
        pass
    finally:
        if temporary is not None:
            try:
                os.unlink(temporary)
            except OSError:
                pass
