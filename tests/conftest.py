"""Shared fixtures: robots and worlds are expensive to build, so they are built once per session."""

from __future__ import annotations

import os
import signal

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SCENES = os.path.join(ROOT, "scenes")
MBM = os.environ.get("PLANNER_MBM", os.path.join(ROOT, "..", "shared", "mbm", "panda"))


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
