"""Shared fixtures: robots and worlds are expensive to build, so they are built once per session."""

from __future__ import annotations

import dataclasses
import math
import os
import signal

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENES = os.path.join(ROOT, "scenes")
MBM = os.environ.get("PLANNER_MBM", os.path.join(ROOT, "..", "shared", "mbm", "panda"))
# `planner plan` in tests (and the commands they start) compiles missing kernels in its own
# process, as library calls do, never in a background job (`planner.cli.first_run`)
os.environ.setdefault("PLANNER_COMPILE", "now")


# Planning in tests is bounded by work, never by the clock: a check budget that no test
# problem needs (a run that would need more fails the same way on every machine).
CHECK_BUDGET = 200_000
# The same on the command line.
BOUNDED_ARGS = ["--time-limit", "inf", "--check-budget", str(CHECK_BUDGET)]


def bounded(settings=None, *, checks: int = CHECK_BUDGET, **changes):
    """`settings` (default `PlanSettings()`) with `changes`, bounded by work, not by time.

    No time limit, simplification bounded by its attempt counts, goal sampling's IK
    attempts by their iteration counts, at most `checks` collision checks: the outcome is
    the same on a loaded machine as on an idle one.
    """
    from planner.planning.settings import PlanSettings

    settings = PlanSettings() if settings is None else settings
    settings = dataclasses.replace(
        settings, time_limit=math.inf, simplify_time=math.inf, check_budget=checks, **changes
    )
    sampling = settings.goal_sampling
    ik = dataclasses.replace(sampling.ik, time_budget=60.0)
    return dataclasses.replace(settings, goal_sampling=dataclasses.replace(sampling, ik=ik))


def mbm_available() -> bool:
    """True if the MotionBenchMaker Panda data sits beside the project."""
    return os.path.isfile(os.path.join(MBM, "panda.urdf"))


needs_mbm = pytest.mark.skipif(not mbm_available(), reason="../shared/mbm/panda is not available")


@pytest.fixture(scope="session")
def mbm_suite():
    if not mbm_available():
        pytest.skip("../shared/mbm/panda is not available")
    from planner.io.mbm import MbmSuite

    return MbmSuite(MBM)


@pytest.fixture(scope="session")
def panda():
    from planner.model.robot import Robot

    return Robot.from_name("panda")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


def default_sigint() -> None:
    """Popen preexec_fn: SIGINT back to its default, so that the child's Python turns it
    into KeyboardInterrupt even when this test run ignores it (a background job, nohup)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
