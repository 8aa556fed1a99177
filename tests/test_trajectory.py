"""Time parameterisation: limits and their sources, blends, time laws, certification, output."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from planner.collision import CoalChecker, make_checker
from planner.errors import InvalidValue, JointNotFound, PlannerWarning, SceneFileError
from planner.io.joint_limits import joint_limits_from_mapping, read_joint_limits
from planner.io.moveit import robot_trajectory_message, write_robot_trajectory
from planner.io.scene import load_scene, plan_settings
from planner.planning import plan, recheck_path
from planner.trajectory import (
    JointLimitEntry,
    JointLimitsSpec,
    Method,
    TrajectorySettings,
    robot_limits,
    time_parameterize,
)
from planner.trajectory.certify import ArcCertifier
from planner.trajectory.limits import urdf_velocity_limits
from planner.trajectory.path import blended_path, corner_arc
from planner.world.world import World
from tests.conftest import SCENES, bounded, needs_mbm

LIMITS_FILE = os.path.join(SCENES, "limits", "panda_joint_limits.yaml")
PICK = os.path.join(SCENES, "panda_pick.yaml")
BOX = os.path.join(SCENES, "panda_box.yaml")
TOL = 1e-9  # limit ratios are exact up to rounding


@pytest.fixture(scope="module")
def limits(panda):
    return robot_limits(panda, read_joint_limits(LIMITS_FILE))


@pytest.fixture(scope="module")
def box():
    return load_scene(BOX)


@pytest.fixture(scope="module")
def box_checker(box):
    return make_checker(box.robot, box.world)


def ratios(traj, dt=1e-3):
    s = traj.sample(traj.times(dt))
    lim = traj.limits
    return (
        s,
        np.abs(s.velocities / lim.velocity).max(),
        np.abs(s.accelerations / lim.acceleration).max(),
    )


def random_path(robot, rng, n):
    mid, span = robot.space.neutral(), 0.6 * (robot.space.upper - robot.space.lower)
    return np.clip(
        mid + rng.uniform(-0.5, 0.5, (n, robot.dof)) * span, robot.space.lower, robot.space.upper
    )


# -- limits ------------------------------------------------------------------------------


def _urdf_velocities(path, names):
    root = ET.parse(path).getroot()
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if lim is not None and j.get("name") in names:
            out[j.get("name")] = float(lim.get("velocity"))
    return [out[n] for n in names]


def test_velocity_limits_are_the_urdfs(panda):
    np.testing.assert_allclose(
        urdf_velocity_limits(panda), _urdf_velocities(panda.urdf_path, panda.joint_names)
    )


@needs_mbm
def test_velocity_limits_are_the_urdfs_for_mbm(mbm_suite):
    robot = mbm_suite.robot
    np.testing.assert_allclose(
        urdf_velocity_limits(robot), _urdf_velocities(robot.urdf_path, robot.joint_names)
    )
    np.testing.assert_allclose(urdf_velocity_limits(robot)[[0, 6]], [2.3925, 2.871])


def test_joint_limits_file_and_scaling(panda, limits):
    np.testing.assert_allclose(limits.acceleration, [15, 7.5, 10, 12.5, 15, 20, 20])
    np.testing.assert_allclose(limits.jerk, [7500, 3750, 5000, 6250, 7500, 10000, 10000])
    np.testing.assert_allclose(limits.velocity[:4], 2.175)
    scaled = robot_limits(
        panda,
        read_joint_limits(LIMITS_FILE).merged(
            JointLimitsSpec(velocity_scaling=0.5, acceleration_scaling=0.25)
        ),
    )
    np.testing.assert_allclose(scaled.velocity, 0.5 * limits.velocity)
    np.testing.assert_allclose(scaled.acceleration, 0.25 * limits.acceleration)
    # MoveIt: a factor of 0 means "not given"
    same = robot_limits(panda, JointLimitsSpec(velocity_scaling=0, acceleration_scaling=0))
    assert same.velocity_scaling == same.acceleration_scaling == 1.0


def test_missing_acceleration_uses_the_documented_default_and_warns(panda):
    lim = robot_limits(panda)
    np.testing.assert_allclose(lim.acceleration, lim.velocity / 0.5)
    assert lim.defaulted_acceleration == tuple(panda.joint_names)
    with pytest.warns(PlannerWarning, match="no acceleration limit for panda_joint1"):
        time_parameterize(panda, [panda.space.neutral(), panda.space.neutral() + 0.1])


def test_scene_limits_block(tmp_path):
    text = (
        open(PICK)
        .read()
        .replace(
            "file: limits/panda_joint_limits.yaml",
            f"file: {LIMITS_FILE}\n  joint_limits: {{panda_joint1: {{max_acceleration: 3}}}}\n"
            "  max_velocity_scaling_factor: 0.5",
        )
    )
    scene = tmp_path / "s.yaml"
    scene.write_text(text)
    spec = load_scene(scene)
    lim = robot_limits(spec.robot, spec.limits)
    assert lim.acceleration[0] == 3 and lim.acceleration[1] == 7.5
    assert lim.velocity[0] == pytest.approx(0.5 * 2.175)


@pytest.mark.parametrize(
    "entries, error, message",
    [
        ({"panda_joint9": {"max_acceleration": 1}}, JointNotFound, "unknown joint 'panda_joint9'"),
        ({"panda_joint1": {"max_acceleration": 0}}, InvalidValue, "positive"),
        ({"panda_joint1": {"max_acceleration": -2}}, InvalidValue, "positive"),
        ({"panda_joint1": {"max_acceleration": float("nan")}}, InvalidValue, "nan"),
        ({"panda_joint1": {"max_velocity": float("inf")}}, InvalidValue, "finite"),
        ({"panda_joint1": {"has_jerk_limits": True}}, InvalidValue, "max_jerk is missing"),
        ({"panda_joint1": {"max_accel": 1}}, Exception, "unknown key 'max_accel'"),
    ],
)
def test_bad_limits_raise_clear_errors(panda, entries, error, message):
    with pytest.raises(error, match=message):
        robot_limits(panda, joint_limits_from_mapping({"joint_limits": entries}, "x.yaml"))


def test_bad_scaling_and_file_errors_name_the_file(panda, tmp_path):
    with pytest.raises(InvalidValue, match=r"\(0, 1\]"):
        robot_limits(panda, JointLimitsSpec(velocity_scaling=1.5))
    bad = tmp_path / "limits.yaml"
    bad.write_text("joint_limits: {panda_joint1: {max_acceleration: -1}}\n")
    with pytest.raises(SceneFileError, match="limits.yaml.*panda_joint1.max_acceleration"):
        read_joint_limits(bad)


def test_has_false_entries_are_ignored_as_moveit_does(panda):
    spec = joint_limits_from_mapping(
        {
            "joint_limits": {
                "panda_joint1": {"has_acceleration_limits": False, "max_acceleration": 0}
            }
        },
        "x",
    )
    assert robot_limits(panda, spec).defaulted_acceleration[0] == "panda_joint1"


# -- geometry of the blends --------------------------------------------------------------


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10**6))
def test_blends_are_tangent_within_the_corner_triangle_and_the_limits(seed):
    rng = np.random.default_rng(seed)
    lower, upper = -np.ones(4), np.ones(4)
    w = rng.uniform(lower, upper, (5, 4))
    arcs = [None] + [corner_arc(w[i - 1], w[i], w[i + 1], 0.3, i) for i in range(1, 4)] + [None]
    path = blended_path(w, arcs)
    s = np.linspace(0, path.length, 4001)
    q, dq, _ = path.evaluate(s)
    assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12)
    np.testing.assert_allclose(np.linalg.norm(dq, axis=1), 1.0, atol=1e-9)  # arc length
    for k in path.knots[1:-1]:  # position and direction continuous at every junction
        a, da, _ = path.evaluate(np.array([k - 1e-9, k + 1e-9]))
        assert np.abs(a[0] - a[1]).max() < 1e-8 and np.abs(da[0] - da[1]).max() < 1e-6
    for arc in path.arcs:
        assert arc.deviation <= 0.3 + 1e-12
        pts = arc.position(np.linspace(0, arc.length, 5001))
        assert np.linalg.norm(pts - w[arc.corner], axis=1).min() == pytest.approx(
            arc.deviation, rel=1e-3, abs=1e-9
        )


def test_arc_bounds_are_exact_maxima():
    rng = np.random.default_rng(3)
    w = rng.uniform(-1, 1, (3, 5))
    arc = corner_arc(w[0], w[1], w[2], 0.5, 1)
    sa, sb = 0.2 * arc.length, 0.7 * arc.length
    phi = np.linspace(sa, sb, 20001)[:, None] / arc.radius
    d = np.abs(-arc.x * np.sin(phi) + arc.y * np.cos(phi)).max(axis=0)
    c = np.abs(arc.x * np.cos(phi) + arc.y * np.sin(phi)).max(axis=0) / arc.radius
    np.testing.assert_allclose(arc.tangent_bound(sa, sb), d, rtol=1e-6)
    np.testing.assert_allclose(arc.curvature_bound(sa, sb), c, rtol=1e-6)


# -- time laws -------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(4))
def test_time_optimal_law_keeps_every_limit_at_every_ms_and_rests_at_both_ends(panda, limits, seed):
    path = random_path(panda, np.random.default_rng(seed), 8)
    traj = time_parameterize(panda, path, limits)
    s, vr, ar = ratios(traj)
    assert vr <= 1 + TOL and ar <= 1 + TOL
    assert vr > 0.99 or ar > 0.99  # some limit is reached: the law is not timid
    np.testing.assert_allclose(s.positions[0], path[0], atol=1e-12)
    np.testing.assert_allclose(s.positions[-1], path[-1], atol=1e-9)
    assert np.abs(s.velocities[[0, -1]]).max() < 1e-9
    # the analytic velocities are the derivative of the positions
    fd = np.diff(s.positions, axis=0) / np.diff(s.time)[:, None]
    mid = 0.5 * (s.velocities[1:] + s.velocities[:-1])
    assert np.abs(fd - mid).max() <= limits.acceleration.max() * 1e-3  # a step of a in 1 ms


def test_jerk_limited_law_keeps_jerk_and_stays_on_the_polyline(panda, limits):
    path = random_path(panda, np.random.default_rng(7), 5)
    traj = time_parameterize(
        panda, path, limits, settings=TrajectorySettings(method="jerk-limited")
    )
    s, vr, ar = ratios(traj)
    jerk = np.diff(s.accelerations, axis=0) / np.diff(s.time)[:, None]
    assert vr <= 1 + TOL and ar <= 1 + TOL
    assert np.abs(jerk / limits.jerk).max() <= 1.001
    assert traj.certification.arcs == 0 and traj.certification.stops == len(path) - 2
    for q in s.positions[::25]:  # every sample lies on a segment of the polyline
        dist = min(_to_segment(q, a, b) for a, b in zip(path[:-1], path[1:], strict=True))
        assert dist < 1e-9


def _to_segment(q, a, b):
    d = b - a
    lam = np.clip((q - a) @ d / (d @ d), 0, 1)
    return float(np.linalg.norm(q - a - lam * d))


def test_blended_law_is_faster_than_stopping_at_every_waypoint(panda, limits):
    rng = np.random.default_rng(2)
    a, b = random_path(panda, rng, 2)
    path = np.linspace(a, b, 10) + rng.uniform(-0.03, 0.03, (10, 7))  # gentle corners
    path[[0, -1]] = a, b
    blended = time_parameterize(panda, path, limits)
    stopping = time_parameterize(panda, path, limits, settings=TrajectorySettings(max_deviation=0))
    assert blended.certification.arcs == len(path) - 2
    assert stopping.certification.stops == len(path) - 2
    assert blended.duration < 0.6 * stopping.duration


def test_sample_at_any_time_stop_at_and_resting_path(panda, limits):
    path = random_path(panda, np.random.default_rng(4), 4)
    traj = time_parameterize(panda, path, limits, stop_at=[2])
    assert traj.certification.stops == 1 and traj.certification.arcs == 1
    one = traj.sample(0.5 * traj.duration)
    assert one.positions.shape == (1, 7)
    late = traj.sample([traj.duration + 1.0])  # clamped: at rest at the goal
    np.testing.assert_allclose(late.positions[0], path[-1], atol=1e-9)
    with pytest.raises(InvalidValue):
        traj.sample(np.nan)
    rest = time_parameterize(panda, [path[0], path[0]], limits)
    assert rest.duration == 0 and rest.to_dict()["points"][0]["positions"] == path[0].tolist()


@pytest.mark.parametrize(
    "path, message",
    [
        (np.full((3, 7), np.nan), "NaN"),
        (np.zeros((3, 6)), r"shape \(N, 7\)"),
        (np.full((2, 7), 5.0), "outside"),
    ],
)
def test_bad_paths_raise(panda, limits, path, message):
    with pytest.raises(InvalidValue, match=message):
        time_parameterize(panda, path, limits)


# -- certification ---------------------------------------------------------------------------


def test_arc_certificate_is_sound_against_dense_sampling(box, box_checker):
    """Arcs the certifier calls free have no colliding state at 1 mm of arc length."""
    robot = box.robot
    certifier = ArcCertifier(robot, box_checker)
    fcl = make_checker(robot, box.world, "python-fcl")
    rng = np.random.default_rng(0)
    free = blocked = tries = 0
    while (free < 5 or blocked < 3) and tries < 400:
        tries += 1
        w = random_path(robot, rng, 3)
        if not all(box_checker.is_valid(q) for q in w):
            continue
        arc = corner_arc(w[0], w[1], w[2], 0.4, 1)
        if arc is None:
            continue
        states = arc.position(np.linspace(0, arc.length, int(arc.length / 1e-3) + 2))
        collides = not all(fcl.is_valid(q) for q in states)
        verdict = certifier.check(arc).free
        assert not (verdict and collides), "certified an arc that collides"
        free += verdict
        blocked += collides
    assert free >= 5 and blocked >= 3


class _NoMargins(CoalChecker):
    """A coal checker whose margin queries never pass: no blend can be certified in budget."""

    def is_valid_with_margins(self, q, margins, *, exact=False):
        return False


def test_blends_that_cannot_be_certified_are_tightened_then_stopped(panda, limits):
    path = random_path(panda, np.random.default_rng(5), 5)
    checker = make_checker(panda, World())
    traj = time_parameterize(panda, path, limits, checker=_NoMargins(panda, World()))
    assert traj.certification.arcs == 0 and traj.certification.stops == 3
    _, vr, ar = ratios(traj)
    assert vr <= 1 + TOL and ar <= 1 + TOL
    budget = TrajectorySettings(query_budget=0, tighten_steps=2)
    tight = time_parameterize(panda, path, limits, checker=checker, settings=budget)
    assert tight.certification.stops + tight.certification.arcs == 3


def test_trajectory_of_a_planned_path_passes_the_independent_recheck(box):
    res = plan(box.problem, bounded(plan_settings(box)))
    lim = robot_limits(box.robot, read_joint_limits(LIMITS_FILE))
    traj = time_parameterize(box.robot, res.path, lim, world=box.world)
    assert traj.certification.certified and traj.certification.arcs > 0
    s, vr, ar = ratios(traj)
    assert vr <= 1 + TOL and ar <= 1 + TOL
    assert recheck_path(box.robot, box.world, s.positions, step=0.005).valid


@needs_mbm
@pytest.mark.parametrize("scene", ["table_pick_panda", "box_panda", "cage_panda"])
def test_mbm_trajectories_keep_limits_and_stay_near_toppra_duration(mbm_suite, scene):
    """Limits at every ms, at rest, re-checked clean, at most 1.1 x TOPP-RA's duration."""
    pytest.importorskip("toppra", reason="TOPP-RA is in the bench extra (the test extra has it)")
    import toppra.algorithm
    import toppra.constraint

    problem = mbm_suite.problem(scene, mbm_suite.indices(scene)[1])
    res = plan(problem, bounded(seed=0))
    robot = problem.robot
    lim = robot_limits(robot, read_joint_limits(LIMITS_FILE))
    traj = time_parameterize(robot, res.path, lim, world=problem.world)
    s, vr, ar = ratios(traj)
    assert vr <= 1.001 and ar <= 1.001
    assert np.abs(s.velocities[[0, -1]]).max() < 1e-9
    assert recheck_path(robot, problem.world, s.positions, step=0.005).valid
    instance = toppra.algorithm.TOPPRA(
        [
            toppra.constraint.JointVelocityConstraint(lim.velocity),
            toppra.constraint.JointAccelerationConstraint(lim.acceleration),
        ],
        toppra.SplineInterpolator(np.linspace(0, 1, len(res.path)), res.path),
        parametrizer="ParametrizeConstAccel",
    )
    assert traj.duration <= 1.1 * instance.compute_trajectory().duration


# -- output ----------------------------------------------------------------------------------


def test_json_and_moveit_trajectory(panda, limits, tmp_path):
    path = random_path(panda, np.random.default_rng(6), 4)
    traj = time_parameterize(panda, path, limits)
    d = traj.to_dict(0.01)
    assert d["joint_names"] == panda.joint_names and d["duration"] == traj.duration
    times = [p["time_from_start"] for p in d["points"]]
    assert times[0] == 0 and times[-1] == traj.duration
    assert np.allclose(np.diff(times[:-1]), 0.01) and 0 < times[-1] - times[-2] <= 0.01 + 1e-12
    for p in (d["points"][0], d["points"][-1]):
        assert p["velocities"] == [0.0] * 7 and p["accelerations"] == [0.0] * 7
    assert d["points"][-1]["positions"] == path[-1].tolist()
    out = tmp_path / "traj.yaml"
    write_robot_trajectory(out, traj, sample_dt=0.05)
    msg = yaml.safe_load(out.read_text())
    jt = msg["joint_trajectory"]
    assert jt["joint_names"] == panda.joint_names
    last = jt["points"][-1]["time_from_start"]
    assert last["sec"] + last["nanosec"] * 1e-9 == pytest.approx(traj.duration, abs=1e-9)
    assert set(jt["points"][0]) == {
        "positions",
        "velocities",
        "accelerations",
        "effort",
        "time_from_start",
    }
    assert msg["multi_dof_joint_trajectory"]["points"] == []
    assert robot_trajectory_message(traj)["joint_trajectory"]["points"][1]["time_from_start"] == {
        "sec": 0,
        "nanosec": 10_000_000,
    }


def test_limits_entry_and_settings_validate():
    with pytest.raises(InvalidValue):
        JointLimitEntry(max_velocity=-1)
    with pytest.raises(InvalidValue, match="trajectory method"):
        TrajectorySettings(method="fast")
    with pytest.raises(InvalidValue, match="max_deviation"):
        TrajectorySettings(max_deviation=-0.1)
    assert TrajectorySettings(method="jerk-limited").method is Method.JERK_LIMITED
    assert math.isfinite(TrajectorySettings().max_deviation)
