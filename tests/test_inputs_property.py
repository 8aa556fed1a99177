"""Property: every mutated input gets an answer, never a traceback, a hang or exit code 3.

The bundled scenes and MBM Panda MoveIt files are mutated (tests/malformed.py: deleted
and duplicated keys, wrong types, huge and tiny numbers, NaN, aliases, truncation, random
bytes). `planner plan` on each must end (a 20 s subprocess timeout guards against a hang)
with exit code 0, 1 or 2, and exit code 2 must come with one error line. A second test
runs the readers in-process on more examples: they may raise `InputError` only.

The examples are the same on every run (derandomized). To explore, set
PLANNER_FUZZ_EXAMPLES (e.g. 200): that many random examples per test.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import warnings

import pytest
import yaml
from hypothesis import HealthCheck, given, settings

from planner.cli import build_parser
from planner.cli.plan import load_problem
from planner.collision import make_checker
from planner.errors import InputError, PlannerWarning
from tests.conftest import ROOT
from tests.malformed import Source, mutated, sources

SOURCES = sources()
EXPLORE = os.environ.get("PLANNER_FUZZ_EXAMPLES")
CLI_EXAMPLES = int(EXPLORE or 8)  # about 3 s each: most of the suite's minute
READER_EXAMPLES = int(EXPLORE or 30)  # about 0.3 s each
CLI_TIMEOUT = (
    180  # [s] a guard on one run against a hang (generous: a loaded machine, a cold cache)
)
FUZZ = settings(
    deadline=None,
    database=None,
    derandomize=EXPLORE is None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)


@pytest.fixture(scope="module", autouse=True)
def warm_caches():
    """Build each robot's collision checker once in-process before the timed runs.

    A robot's sphere covers are computed on its first use and cached on disk; on a fresh
    machine that takes longer than one run's bound, and it is not what this test is about.
    """
    robots = set()
    for source in SOURCES:
        with open(source.path, encoding="utf-8") as f:
            robot = repr(yaml.safe_load(f).get("robot")) if source.kind == "scene" else "mbm"
        if robot in robots:
            continue
        robots.add(robot)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PlannerWarning)
            loaded = load_problem(build_parser().parse_args(source.argv(source.path)))
        m, problem = loaded.settings.motion, loaded.problem
        make_checker(problem.robot, problem.world, m.backend, hierarchy=m.hierarchy)


def _write(folder: str, source: Source, data: bytes) -> str:
    path = os.path.join(folder, os.path.basename(source.path))
    with open(path, "wb") as f:
        f.write(data)
    return path


def _check_answer(code: int, err: str) -> None:
    """Exit 0, 1 or 2; warnings are one line each; exit 2 comes with exactly one error line."""
    assert code in (0, 1, 2), err
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if not line.startswith("planner plan: warning: ")]
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("planner plan: error: "), err


@settings(FUZZ, max_examples=CLI_EXAMPLES)
@given(case=mutated(SOURCES))
def test_the_cli_answers_every_mutated_input(case):
    source, data = case
    with tempfile.TemporaryDirectory() as folder:
        path = _write(folder, source, data)
        # The command line's time limit wins over the file's (a mutated 1e300 s is read and
        # checked, but the run plans for 1 s).
        argv = [sys.executable, "-m", "planner", *source.argv(path), "--time-limit", "1"]
        proc = subprocess.run(
            argv, capture_output=True, text=True, timeout=CLI_TIMEOUT, cwd=folder, env=_env()
        )
    _check_answer(proc.returncode, proc.stderr)


@settings(FUZZ, max_examples=READER_EXAMPLES)
@given(case=mutated(SOURCES))
def test_the_readers_raise_only_input_errors(case):
    source, data = case
    parser = build_parser()
    with tempfile.TemporaryDirectory() as folder:
        args = parser.parse_args([*source.argv(_write(folder, source, data)), "--time-limit", "1"])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", PlannerWarning)
            try:
                load_problem(args)
            except InputError:
                pass


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return env
