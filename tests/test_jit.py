"""Compiled caches cannot go stale: an edit to any compiled source invalidates every cache.

A throw-away package holds a callee and, in another file, a caller that numba compiles the
callee into. Each step runs in a fresh process that loads from the on-disk cache.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import time

import pytest

from planner.collision import jit

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "planner"

CALLEE = """\
from planner.collision.jit import compiled


@compiled(inline="always")
def offset(x):
    return x + {value}
"""

CALLER = """\
from planner.collision.jit import compiled
from kpkg.callee import offset


@compiled
def total(x):
    return offset(x) * 2
"""

RUN = "import kpkg.caller as c; print(c.total(1.0)); print(sum(c.total.stats.cache_hits.values()))"


def _run(root: pathlib.Path, cache: pathlib.Path) -> tuple[float, int]:
    env = {**os.environ, "PLANNER_CACHE": str(cache)}
    env["PYTHONPATH"] = os.pathsep.join([str(root), str(PACKAGE.parent)])
    out = subprocess.run(
        [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    return float(out[0]), int(out[1])


@pytest.fixture
def package(tmp_path):
    root = tmp_path / "src"
    pkg = root / "kpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "callee.py").write_text(CALLEE.format(value=1.0))
    (pkg / "caller.py").write_text(CALLER)
    return root


def test_an_edit_to_a_callee_invalidates_its_callers_cache(package, tmp_path):
    cache = tmp_path / "cache"
    assert _run(package, cache) == (4.0, 0)  # compiled, then cached
    assert _run(package, cache) == (4.0, 1)  # loaded from the cache
    (package / "kpkg" / "callee.py").write_text(CALLEE.format(value=2.0))
    assert _run(package, cache)[0] == 6.0  # numba's own cache would still say 4.0
    assert _run(package, cache) == (6.0, 1)


def test_the_stamp_covers_every_compiled_source_of_the_package():
    sources = {p.relative_to(PACKAGE).as_posix() for p in jit._compiled_sources(PACKAGE)}
    for name in (
        "collision/kernels.py",
        "collision/callback.py",
        "planning/rrt_connect.py",
        "kinematics/ik_kernel.py",
    ):
        assert name in sources
    assert len(jit.source_stamp(str(PACKAGE / "collision" / "kernels.py"))) == 64


def test_every_compiled_function_of_the_package_uses_the_stamped_cache():
    """A bare `numba.njit(cache=True)` would be keyed by its own file only."""
    bare = [
        f"{p.relative_to(PACKAGE)}:{i}"
        for p in sorted(PACKAGE.rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if "njit(" in line and p.name != "jit.py"
    ]
    assert not bare, bare


def test_a_compiled_function_runs_without_a_writable_cache(tmp_path, monkeypatch):
    blocked = tmp_path / "file"
    blocked.write_text("")  # a file where the cache folder would go: not writable
    monkeypatch.setenv("PLANNER_CACHE", str(blocked))
    f = jit.compiled(lambda x: x + 1)
    assert f(1) == 2


FLAGGED = """\
from planner.collision.jit import compiled


@compiled
def scaled(x, flag):
    return x * 2.0 if flag else x


@compiled
def both(x):
    return scaled(x, True) + scaled(x, False)
"""

RUN_FLAGGED = "import kpkg.flagged as f; print(f.both(1.0)); print(len(f.scaled.signatures))"


def test_a_callee_is_compiled_once_for_every_constant_it_is_called_with(package, tmp_path):
    """Calls from compiled code specialise on types: one machine code for True and False."""
    (package / "kpkg" / "flagged.py").write_text(FLAGGED)
    env = {**os.environ, "PLANNER_CACHE": str(tmp_path / "cache")}
    env["PYTHONPATH"] = os.pathsep.join([str(package), str(PACKAGE.parent)])
    out = subprocess.run(
        [sys.executable, "-c", RUN_FLAGGED], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert (float(out[0]), int(out[1])) == (3.0, 1)


def test_a_compile_prints_one_line_on_stderr_and_a_cache_hit_none(package, tmp_path):
    env = {**os.environ, "PLANNER_CACHE": str(tmp_path / "cache")}
    env["PYTHONPATH"] = os.pathsep.join([str(package), str(PACKAGE.parent)])

    def stderr() -> list[str]:
        done = subprocess.run(
            [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True
        )
        return done.stderr.splitlines()

    first = stderr()
    assert len(first) == 1 and first[0].startswith("planner: compiling collision kernels once")
    assert str(tmp_path / "cache") in first[0]
    assert stderr() == []


def test_compiled_code_reads_the_clock_of_perf_counter():
    before = time.perf_counter()
    now = jit.perf_counter()
    after = time.perf_counter()
    assert before <= now <= after


def test_numba_still_finds_blas_after_the_import_without_its_probe():
    """The array maths import skips numba's BLAS probe (`jit`), not BLAS: np.dot compiles."""
    import numba
    import numba.np.linalg
    import numpy as np

    import planner.collision.jit  # noqa: F401 - the import under test

    assert numba.np.linalg.ensure_blas.__name__ == "ensure_blas"
    assert numba.np.linalg.ensure_blas.__module__ == "numba.np.linalg"

    @numba.njit
    def dot(x):
        return np.dot(x, x)

    assert dot(np.arange(3.0)) == 5.0
