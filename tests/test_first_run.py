"""`planner plan` with no compiled kernels cached plans at once, certified, and compiles apart.

Each run is a fresh process on its own empty `$PLANNER_CACHE`: compiled code loads from
the cache a process starts with. `PLANNER_COMPILE=never` keeps the runs from starting a
background compile; the compile job itself runs in the foreground here.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess
import sys

import pytest

from planner.cli import first_run
from planner.collision import jit
from planner.errors import InvalidValue
from tests.conftest import ROOT, SCENES

SHELF = os.path.join(SCENES, "panda_shelf.yaml")
FIRST_RUN_LINE = "planner: compiled kernels not cached yet"


def _env(cache: pathlib.Path, mode: str) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": ROOT, "PLANNER_CACHE": str(cache), "PLANNER_COMPILE": mode}


def _plan(cache: pathlib.Path, mode: str, out: pathlib.Path) -> tuple[dict, str]:
    done = subprocess.run(
        [sys.executable, "-m", "planner", "plan", SHELF, "--json", str(out)],
        env=_env(cache, mode),
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(out.read_text()), done.stderr


def _kernel_caches(cache: pathlib.Path) -> list[pathlib.Path]:
    """The on-disk caches of the collision kernels, the compiled RRT-Connect and simplifier."""
    names = ("kernels.", "rrt_connect.", "shortcut.")
    return [p for p in cache.rglob("*.nbi") if p.name.startswith(names)]


def test_a_first_run_without_cached_kernels_plans_at_once_certified_and_deterministic(tmp_path):
    cache = tmp_path / "cache"
    first, err = _plan(cache, "never", tmp_path / "a.json")
    lines = [line for line in err.splitlines() if line]
    assert len(lines) == 1 and lines[0].startswith(FIRST_RUN_LINE), err
    assert "PLANNER_COMPILE=never" in lines[0]
    assert first["status"] == "solved" and first["certified"] is True
    assert _kernel_caches(cache) == []  # nothing was compiled for the kernels
    assert not (cache / "numba" / "compile-job.log").exists()  # no job was started
    again, _ = _plan(cache, "never", tmp_path / "b.json")
    assert again["path"] == first["path"]


def test_a_running_compile_job_is_not_started_twice(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv("PLANNER_CACHE", str(cache))
    assert jit.cache_writable()
    lock = first_run.hold_job_lock()
    assert lock is not None and first_run.job_running()
    with lock:
        result, err = _plan(cache, "background", tmp_path / "a.json")
    assert FIRST_RUN_LINE in err and "compiling in the background already" in err
    assert result["certified"] is True
    assert not (cache / "numba" / "compile-job.log").exists()  # no second job
    assert not first_run.job_running()


def test_compile_mode_names_the_variable_on_a_bad_value(monkeypatch):
    monkeypatch.setenv("PLANNER_COMPILE", "sometimes")
    with pytest.raises(
        InvalidValue, match="PLANNER_COMPILE: expected one of background, now, never"
    ):
        first_run.compile_mode()
    monkeypatch.setenv("PLANNER_COMPILE", "")
    assert first_run.compile_mode() is first_run.CompileMode.BACKGROUND


def test_cached_only_raises_on_a_cache_miss_and_loads_a_hit(tmp_path, monkeypatch):
    monkeypatch.setenv("PLANNER_CACHE", str(tmp_path))

    def twice(x):  # pragma: no cover - compiled
        return 2.0 * x

    f = jit.compiled(twice)
    with jit.cached_only(), pytest.raises(jit.NotCompiled, match="twice has no cached machine"):
        f(1.0)
    assert f(1.5) == 3.0  # compiles, and caches on disk
    fresh = jit.compiled(twice)  # a dispatcher that has not compiled: loads from the cache
    with jit.cached_only():
        assert fresh(2.0) == 4.0
    assert sum(fresh.stats.cache_hits.values()) == 1


@pytest.mark.slow
def test_the_compile_job_caches_what_the_next_run_needs(tmp_path):
    cache = tmp_path / "cache"
    done = subprocess.run(
        [sys.executable, "-m", "planner.cli.compile_job", "plan", SHELF, "--json", "x.json"],
        env=_env(cache, "now"),
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=1800,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "done in" in done.stdout and not (tmp_path / "x.json").exists()
    assert _kernel_caches(cache)
    result, err = _plan(cache, "never", tmp_path / "a.json")
    assert FIRST_RUN_LINE not in err  # every kernel of the plan loaded from the cache
    assert result["certified"] is True
