"""Compiled functions whose on-disk caches cannot go stale.

numba's `cache=True` keys a cached function by a hash of its own source file only. A
function that calls a compiled function of another file compiles the callee into its own
machine code, so after an edit to the callee the caller's cache keeps running the old
code until the caller's own file changes (an editable install that pulls, for one).

`compiled` is `numba.njit` with a cache whose freshness stamp is a hash of every source
file of the package that holds compiled code: an edit to any of them invalidates the
caches of all of them. The caches live in `$PLANNER_CACHE/numba` (default
`~/.cache/planner/numba`), so a read-only installation caches too.

A compiled function is specialised on the types of its arguments, never on their literal
values: `f(x, True)` and `f(x, False)` called from compiled code share one machine code
(numba's default compiles the whole callee once per constant), which halves the first
compile of the collision kernels. The first cache miss of a process prints one line on
stderr (`COMPILE_NOTICE`), so a first run does not look hung.

`perf_counter` reads `time.perf_counter`'s clock from compiled code without leaving it
(a `numba.objmode` block costs about 1 us per reading, and its compile a tenth of a
second in every process, objmode code not being cacheable).

Inside `cached_only()` a cache miss raises `NotCompiled` instead of compiling: a caller
that would rather not wait for the compiler (the command line's first run,
`planner.cli.first_run`) takes another path. `quiet()` compiles without the notice.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import importlib
import os
import pathlib
import re
import sys
import time
from collections.abc import Callable, Iterator
from typing import Any

import numba.np.linalg as numba_linalg
import numpy as np
from llvmlite import binding as llvm
from numba.core import types
from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator
from numba.core.registry import CPUDispatcher

# a source file that mentions numba or `compiled` may hold compiled code
MARKERS = re.compile(rb"numba|@compiled|jit\.compiled")


def _import_without_blas_probe(name: str) -> None:
    """Import numba's array maths (`name`) without its BLAS probe, which imports `scipy.linalg`.

    `numba.np.arraymath` calls `numba.np.linalg.ensure_blas()` once at import, only to
    choose how `np.convolve` and `np.correlate` compute their inner products; the probe
    imports `scipy.linalg` (0.18 s of a warm `planner plan`, nothing else imports it).
    No kernel of this package calls those two or any BLAS routine. The probe is skipped
    for that one import and restored at once, so `np.dot` and `np.linalg` in compiled
    code (ours or a user's) still find BLAS as numba means them to; on a numba without
    the probe the import is plain.
    """
    if name in sys.modules:
        return
    probe = getattr(numba_linalg, "ensure_blas", None)
    if probe is None:
        importlib.import_module(name)
        return

    def no_blas() -> None:
        raise ImportError("BLAS probe skipped at import")

    numba_linalg.ensure_blas = no_blas
    try:
        module = importlib.import_module(name)
    finally:
        numba_linalg.ensure_blas = probe
    if getattr(module, "ensure_blas", None) is no_blas:
        setattr(module, "ensure_blas", probe)  # noqa: B010 - a module's name, not an attribute mypy knows


_import_without_blas_probe("numba.np.arraymath")


def cache_root() -> pathlib.Path:
    """`$PLANNER_CACHE`, default `~/.cache/planner`: the project's on-disk caches."""
    base = os.environ.get("PLANNER_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "planner"
    )
    return pathlib.Path(base)


def package_root(py_file: str) -> pathlib.Path:
    """The folder of the top-level package that holds `py_file`."""
    folder = pathlib.Path(py_file).resolve().parent
    while (folder.parent / "__init__.py").exists():
        folder = folder.parent
    return folder


@functools.lru_cache(maxsize=4096)
def _may_hold_compiled_code(path: pathlib.Path, mtime_ns: int, size: int) -> bool:
    """Whether the file mentions `MARKERS`; read once per (path, mtime, size)."""
    return MARKERS.search(path.read_bytes()) is not None


def _sources(root: pathlib.Path) -> list[tuple[pathlib.Path, int, int]]:
    """The package's source files that may hold compiled code with their mtime and size."""
    out = []
    for folder, dirs, files in os.walk(root):
        dirs[:] = [d for d in dirs if d != "__pycache__"]
        for name in files:
            if name.endswith(".py"):
                p = pathlib.Path(folder, name)
                st = os.stat(p)
                if _may_hold_compiled_code(p, st.st_mtime_ns, st.st_size):
                    out.append((p, st.st_mtime_ns, st.st_size))
    return sorted(out)


def _compiled_sources(root: pathlib.Path) -> list[pathlib.Path]:
    """The package's source files that may hold compiled code, in a fixed order."""
    return [p for p, _, _ in _sources(root)]


RESCAN_SECONDS = 1.0  # [s] how often a process looks for files that became compiled sources
_scans: dict[pathlib.Path, tuple[float, list[pathlib.Path]]] = {}


def _signature(root: pathlib.Path) -> tuple:
    """What the stamp of `root` depends on: each compiled source's path, mtime and size.

    The known compiled sources are re-stat'ed on every call; the whole package is walked
    again (for a file that started to hold compiled code) at most every `RESCAN_SECONDS`,
    so that the functions of one import do not walk it once each.
    """
    now = time.monotonic()
    scanned = _scans.get(root)
    if scanned is None or now - scanned[0] > RESCAN_SECONDS:
        found = _sources(root)
        _scans[root] = (now, [p for p, _, _ in found])
    else:
        found = []
        for p in scanned[1]:
            try:
                st = os.stat(p)
            except FileNotFoundError:
                return _rescanned(root)
            if not _may_hold_compiled_code(p, st.st_mtime_ns, st.st_size):
                return _rescanned(root)
            found.append((p, st.st_mtime_ns, st.st_size))
    return tuple((str(p.relative_to(root)), m, n) for p, m, n in found)


def _rescanned(root: pathlib.Path) -> tuple:
    """`_signature` after forgetting the last walk of `root`."""
    _scans.pop(root, None)
    return _signature(root)


@functools.lru_cache(maxsize=64)
def _stamp(root: pathlib.Path, signature: tuple) -> str:
    h = hashlib.sha256()
    for rel, _, _ in signature:
        h.update(rel.encode())
        h.update(b"\0")
        h.update((root / rel).read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def source_stamp(py_file: str) -> str:
    """A hash of every compiled source of the package holding `py_file` (`_compiled_sources`).

    Re-hashed when a file's mtime or size changes, so a long-lived process sees edits too.
    """
    root = package_root(py_file)
    return _stamp(root, _signature(root))


class StampedLocator(_CacheLocator):
    """Caches under `cache_root()/numba`, fresh only while the package's compiled sources are."""

    def __init__(self, py_func, py_file: str):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        sub = self.get_suitable_cache_subpath(py_file)
        self._cache_path = str(cache_root() / "numba" / sub)

    def get_cache_path(self) -> str:
        """The folder of this function's cache files."""
        return self._cache_path

    def get_source_stamp(self) -> str:
        """The package-wide stamp (`source_stamp`), not the function's own file's."""
        return source_stamp(self._py_file)

    def get_disambiguator(self) -> str:
        """Tells apart functions of one name in one file."""
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file: str):
        """The locator, or None where the cache folder cannot be written (then no cache)."""
        if not os.path.exists(py_file):
            return None
        self = cls(py_func, py_file)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


class _StampedImpl(CompileResultCacheImpl):
    _locator_classes = [StampedLocator]


def cache_writable() -> bool:
    """Whether compiled functions cache on disk: `cache_root()/numba` exists or can be made."""
    folder = cache_root() / "numba"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return False
    return os.access(folder, os.W_OK)


# [s] the first compile of what `planner plan` runs (panda_shelf), on an idle 2-core machine
FIRST_COMPILE_SECONDS = 45
COMPILE_NOTICE = "planner: compiling collision kernels once: about {seconds} s (cached in {path})"
_noticed = False
_cached_only = False


class NotCompiled(RuntimeError):
    """A compiled function has no cached machine code and compiling is off (`cached_only`)."""


@contextlib.contextmanager
def cached_only() -> Iterator[None]:
    """Within the block a compiled function without cached machine code raises `NotCompiled`."""
    global _cached_only
    before = _cached_only
    _cached_only = True
    try:
        yield
    finally:
        _cached_only = before


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Within the block cache misses compile without `COMPILE_NOTICE`."""
    global _noticed
    before = _noticed
    _noticed = True
    try:
        yield
    finally:
        _noticed = before


def _notice_compiling(path: str) -> None:
    """Print `COMPILE_NOTICE` on stderr, once per process."""
    global _noticed
    if _noticed:
        return
    _noticed = True
    print(COMPILE_NOTICE.format(seconds=FIRST_COMPILE_SECONDS, path=path), file=sys.stderr)


class StampedCache(FunctionCache):
    """numba's function cache with the package-wide stamp (`StampedLocator`)."""

    _impl_class = _StampedImpl

    def load_overload(self, sig, target_context):
        """The cached machine code of `sig`, or None (then, once, `COMPILE_NOTICE`).

        Raises `NotCompiled` instead inside `cached_only`.
        """
        cres = super().load_overload(sig, target_context)
        if cres is None:
            if _cached_only:
                f = self._py_func
                raise NotCompiled(f"{f.__module__}.{f.__qualname__} has no cached machine code")
            _notice_compiling(str(cache_root() / "numba"))
        return cres


class TypeDispatcher(CPUDispatcher):
    """numba's dispatcher, specialising calls from compiled code on types, not literals."""

    def get_call_template(self, args, kws):
        """The call template of `args` with each literal type widened to its type."""
        args = tuple(types.unliteral(a) for a in args)
        kws = {k: types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)


def compiled(fn: Callable | None = None, **options):
    """`numba.njit(**options)` cached on disk under the package-wide stamp.

    Use as `@compiled` or `@compiled(inline="always")`. Without a writable cache folder
    the function compiles in every process, as without a cache.
    """

    def wrap(f: Callable):
        dispatcher = TypeDispatcher(
            py_func=f, locals={}, targetoptions={"nopython": True, **options}
        )
        try:
            dispatcher._cache = StampedCache(dispatcher.py_func)  # type: ignore[attr-defined]
        except RuntimeError:  # no locator: no writable cache folder
            pass
        return dispatcher

    return wrap(fn) if fn is not None else wrap


# `time.perf_counter` is clock_gettime(CLOCK_MONOTONIC) (Linux, macOS): compiled code calls
# the C function itself, by a symbol registered before any compiled code loads
CLOCK = time.CLOCK_MONOTONIC
_CLOCK_SYMBOL = "planner_clock_gettime"
llvm.add_symbol(_CLOCK_SYMBOL, ctypes.cast(ctypes.CDLL(None).clock_gettime, ctypes.c_void_p).value)
_clock_gettime: Any = types.ExternalFunction(_CLOCK_SYMBOL, types.int32(types.int32, types.voidptr))


@compiled
def perf_counter():  # pragma: no cover - compiled
    """`time.perf_counter()` [s], read in compiled code (a C call, tens of nanoseconds)."""
    ts = np.empty(2, dtype=np.int64)  # struct timespec: seconds, nanoseconds
    _clock_gettime(CLOCK, ts.ctypes.data)
    return ts[0] + 1e-9 * ts[1]


__all__ = [
    "COMPILE_NOTICE",
    "NotCompiled",
    "StampedCache",
    "StampedLocator",
    "TypeDispatcher",
    "cache_root",
    "cache_writable",
    "cached_only",
    "compiled",
    "perf_counter",
    "quiet",
    "source_stamp",
]
