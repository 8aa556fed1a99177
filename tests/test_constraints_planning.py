"""Constrained planning: residuals along whole paths, re-checks, spaces, errors, CLI, MoveIt."""

from __future__ import annotations

import json
import os
from dataclasses import replace

import numpy as np
import pytest
import yaml

from planner.cli import main
from planner.collision import make_checker
from planner.constraints import AxisConstraint, PlaneConstraint
from planner.errors import ConstraintNotSatisfied, InvalidValue
from planner.io.scene import load_scene, plan_settings
from planner.kinematics.kinematics import Kinematics
from planner.model.erd import erd_robot
from planner.model.spatial import pose_from_xyz_rpy
from planner.planning import plan
from planner.planning.manifold import (
    Manifold,
    NullSpaceStep,
    NullSpaceStepSettings,
    ProjectionSettings,
    Projector,
)
from planner.planning.motion import interpolate_path
from planner.planning.problem import Problem
from planner.planning.settings import ConstrainedSettings, PlanSettings, Projection, Space
from planner.planning.verify import recheck_path
from planner.world.shapes import Box
from planner.world.world import Obstacle, World
from tests.conftest import BOUNDED_ARGS, SCENES, bounded

GLASS = os.path.join(SCENES, "panda_glass_upright.yaml")
SLIDE = os.path.join(SCENES, "panda_table_slide.yaml")
WIPE = os.path.join(SCENES, "panda_wipe_upright.yaml")


@pytest.fixture(scope="module")
def glass():
    return load_scene(GLASS)


@pytest.fixture(scope="module")
def glass_checker(glass):
    return make_checker(glass.robot, glass.world)


def assert_path_on_manifold_and_free(problem, path, step=0.005):
    """Every state of the path interpolated at `step` within each tolerance; python-fcl re-check."""
    robot = problem.robot
    states = interpolate_path(robot, path, step)
    for c in problem.constraints:
        worst = max(c.residual(q) for q in states)
        assert worst <= c.tolerance, f"{c.name}: residual {worst:.3g} > {c.tolerance:.3g}"
    check = recheck_path(robot, problem.world, path, step=step)
    assert check.valid, (check.pairs, check.limit_violation)


def test_bundled_glass_scene_default_settings_keep_the_glass_upright(glass, glass_checker):
    r = plan(glass.problem, bounded(plan_settings(glass, seed=1)), checker=glass_checker)
    assert r.solved, r.message
    assert r.constrained.space == "TangentBundle" and r.constrained.projection == "nullspace"
    np.testing.assert_allclose(r.path[0], glass.problem.start, atol=1e-9)  # inside the cone: kept
    np.testing.assert_allclose(r.path[-1], glass.problem.goal.q, atol=1e-9)
    assert_path_on_manifold_and_free(glass.problem, r.path)
    assert r.constrained.within_tolerance and r.constrained.max_residual <= 1e-3
    # the cone itself, measured as an angle, holds everywhere along the path
    cone = glass.problem.constraints[0]
    angles = [cone.axis_angle(q) for q in interpolate_path(glass.robot, r.path, 0.005)]
    assert max(angles) <= cone.angle + cone.tolerance
    assert r.path_length <= r.raw_path_length + 1e-9  # simplification kept the constraint


@pytest.mark.parametrize("space", list(Space))
def test_every_space_returns_paths_within_tolerance(glass, glass_checker, space):
    cset = ConstrainedSettings(space=space, projection="plain")
    r = plan(
        glass.problem,
        bounded(plan_settings(glass, seed=2), constrained=cset),
        checker=glass_checker,
    )
    assert r.solved, r.message
    assert r.constrained.space == space
    assert_path_on_manifold_and_free(glass.problem, r.path)


def test_two_constraints_orientation_and_plane():
    spec = load_scene(WIPE)
    checker = make_checker(spec.robot, spec.world)
    r = plan(spec.problem, bounded(plan_settings(spec, seed=0)), checker=checker)
    assert r.solved, r.message
    assert [c.name for c in r.constrained.constraint_residuals] == ["tool_locked", "on_table"]
    assert_path_on_manifold_and_free(spec.problem, r.path)
    T = [Kinematics(spec.robot).frame_pose(q, "panda_hand_tcp") for q in r.path]
    assert max(abs(t[2, 3] - 0.03) for t in T) <= 1e-3  # the tool tip stayed on the plane


def test_slack_formulation_plans_too(glass, glass_checker):
    cset = ConstrainedSettings(space="Projected", projection="plain", slack=True)
    r = plan(
        glass.problem,
        bounded(plan_settings(glass, seed=3), constrained=cset),
        checker=glass_checker,
    )
    assert r.solved, r.message
    assert_path_on_manifold_and_free(glass.problem, r.path)


@pytest.mark.parametrize("slack", [False, True])
def test_null_space_step_raises_clearance_and_stays_on_the_manifold(panda, slack):
    wall = Obstacle("wall", Box((0.3, 0.02, 0.6)), pose_from_xyz_rpy([0.45, 0.16, 0.3], [0, 0, 0]))
    world = World((wall,))
    checker = make_checker(panda, world)
    from planner.kinematics.clearance import ClearanceField

    cone = AxisConstraint(panda, "panda_hand_tcp", [0, 0, 1], [0, 0, -1], angle=np.deg2rad(10))
    M = Manifold(panda, cone, slack=slack)
    P = Projector(M, ProjectionSettings(tolerance=1e-5))
    field = ClearanceField(panda, world, checker, influence=0.2)
    step = NullSpaceStep(P, field.objective, NullSpaceStepSettings(steps=6))
    q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])  # tool axis 6 degrees from down
    x = M.lift(q)
    assert P.newton(x)
    before = field.clearance(x[:7])
    assert field.near(x[:7]) and before < 0.2
    assert step(x)
    after = field.clearance(x[:7])
    assert after > before + 0.01
    assert cone.residual(x[:7]) <= 1e-5
    assert checker.is_valid(x[:7])
    # a plain projection does not move it at all: it is inside the cone
    x2 = M.lift(q)
    assert P.newton(x2) and np.array_equal(x2[:7], q)


def test_start_off_the_manifold_is_an_error_that_says_by_how_much(glass, glass_checker):
    tilted = glass.problem.start + np.array([0, 0, 0, 0, 0, 0.2, 0])
    cone = glass.problem.constraints[0]
    excess = cone.residual(tilted)
    assert excess > cone.tolerance
    bad = replace_start(glass.problem, tilted)
    with pytest.raises(ConstraintNotSatisfied) as e:
        plan(bad, plan_settings(glass), checker=glass_checker)
    assert e.value.what == "start" and e.value.constraint == "glass_upright"
    assert e.value.residual == pytest.approx(excess)
    assert f"{excess:.4g}" in str(e.value)


def test_start_off_by_less_than_the_tolerance_is_projected_first(glass, glass_checker):
    cone = glass.problem.constraints[0]
    q = glass.problem.start.copy()
    # tilt until the axis sits just outside the cone, within the tolerance
    for dq in np.linspace(0, 0.2, 400):
        q2 = glass.problem.start + np.array([0, 0, 0, 0, 0, dq, 0])
        if 0.3 * cone.tolerance < cone.residual(q2) < 0.9 * cone.tolerance:
            q = q2
            break
    assert cone.residual(q) > 0
    r = plan(
        replace_start(glass.problem, q),
        bounded(plan_settings(glass, seed=4)),
        checker=glass_checker,
    )
    assert r.solved
    assert cone.residual(r.path[0]) < 1e-4 < cone.residual(q)
    assert np.linalg.norm(r.path[0] - q) < 0.01


def replace_start(problem, q):
    return Problem(
        problem.robot,
        problem.world,
        q,
        problem.goal,
        name=problem.name,
        constraints=problem.constraints,
    )


def test_bad_settings_and_unsupported_goals_are_clear_errors(glass, glass_checker):
    with pytest.raises(InvalidValue, match="Projected"):
        ConstrainedSettings(space="Tangent")
    with pytest.raises(InvalidValue, match="plain"):
        ConstrainedSettings(projection="null")
    with pytest.raises(InvalidValue, match="informed"):
        plan(glass.problem, PlanSettings(planner="BITstar"), checker=glass_checker)
    assert [p.value for p in Projection] == ["plain", "nullspace"]


def test_cli_plans_the_constrained_scenes_and_reports_max_residual(tmp_path, capsys):
    for scene in (GLASS, SLIDE):
        out = tmp_path / "r.json"
        assert main(["plan", scene, "--seed", "5", *BOUNDED_ARGS, "--json", str(out)]) == 0
        d = json.loads(out.read_text())
        assert d["solved"] is True
        assert 0.0 <= d["max_residual"] <= 1e-3
        assert d["space"] == "TangentBundle" and d["projection"] == "nullspace"
        assert d["within_tolerance"] is True


def _moveit_files(tmp_path, start, goal, path_constraints):
    scene = {
        "name": "table",
        "world": {
            "collision_objects": [
                {
                    "id": "table",
                    "header": {"frame_id": "panda_link0"},
                    "primitives": [{"type": 1, "dimensions": [1.4, 1.4, 0.04]}],
                    "primitive_poses": [
                        {"position": [0.35, 0.0, -0.021], "orientation": [0, 0, 0, 1]}
                    ],
                },
                {
                    "id": "block",
                    "primitives": [{"type": 1, "dimensions": [0.14, 0.24, 0.2]}],
                    "primitive_poses": [
                        {"position": [0.48, 0.0, 0.1], "orientation": [0, 0, 0, 1]}
                    ],
                },
            ]
        },
        "allowed_collision_matrix": {
            "entry_names": ["panda_link0", "table"],
            "entry_values": [{"enabled": [False, True]}, {"enabled": [True, False]}],
        },
    }
    names = [f"panda_joint{i}" for i in range(1, 8)] + [
        "panda_finger_joint1",
        "panda_finger_joint2",
    ]
    request = {
        "group_name": "arm",
        "start_state": {
            "joint_state": {"name": names, "position": [float(v) for v in start] + [0.02, 0.02]}
        },
        "goal_constraints": [
            {
                "joint_constraints": [
                    {"joint_name": n, "position": float(v)}
                    for n, v in zip(names, goal, strict=False)
                ]
            }
        ],
        "path_constraints": path_constraints,
    }
    sp, rp = tmp_path / "scene.yaml", tmp_path / "request.yaml"
    sp.write_text(yaml.safe_dump(scene))
    rp.write_text(yaml.safe_dump(request))
    return sp, rp


def test_moveit_request_with_path_constraints_is_planned_under_them(tmp_path):
    slide = load_scene(SLIDE)
    start, goal = slide.problem.start, slide.problem.goal.q
    z = Kinematics(slide.robot).frame_pose(start, "panda_hand_tcp")[2, 3]
    pc = {
        "orientation_constraints": [
            {
                "header": {"frame_id": "panda_link0"},
                "link_name": "panda_hand_tcp",
                "orientation": {"x": 1.0, "y": 0.0, "z": 0.0, "w": 0.0},  # tool axis down
                "absolute_x_axis_tolerance": 0.6,
                "absolute_y_axis_tolerance": 0.6,
                "absolute_z_axis_tolerance": 3.14,
                "weight": 1.0,
            }
        ],
        "position_constraints": [
            {
                "header": {"frame_id": "panda_link0"},
                "link_name": "panda_hand_tcp",
                "constraint_region": {
                    "primitives": [{"type": 1, "dimensions": [1.2, 1.2, 0.06]}],  # a 6 cm slab
                    "primitive_poses": [
                        {"position": [0.4, 0.0, float(z)], "orientation": [0, 0, 0, 1]}
                    ],
                },
                "weight": 1.0,
            }
        ],
    }
    sp, rp = _moveit_files(tmp_path, start, goal, pc)
    out = tmp_path / "r.json"
    argv = [
        "plan",
        "--urdf",
        erd_robot("panda").urdf,
        "--srdf",
        erd_robot("panda").srdf,
        "--group",
        "arm",
        "--moveit-scene",
        str(sp),
        "--moveit-request",
        str(rp),
        "--seed",
        "1",
        *BOUNDED_ARGS,
        "--json",
        str(out),
    ]
    assert main(argv) == 0
    d = json.loads(out.read_text())
    assert d["solved"] and d["within_tolerance"]
    assert [c["name"] for c in d["constraint_residuals"]] == [
        "panda_hand_tcp orientation",
        "panda_hand_tcp position",
    ]
    path = np.array(d["path"])
    from planner.io.moveit import problem_from_moveit, read_motion_plan_request, read_planning_scene
    from planner.model.robot import Robot

    robot = Robot(
        erd_robot("panda").urdf,
        erd_robot("panda").srdf,
        group="arm",
        locked={"panda_finger_joint1": 0.02, "panda_finger_joint2": 0.02},
    )
    problem = problem_from_moveit(robot, read_planning_scene(sp), read_motion_plan_request(rp))
    assert [type(c).__name__ for c in problem.constraints] == [
        "OrientationConstraint",
        "PointConstraint",
    ]
    assert_path_on_manifold_and_free(problem, path)
    zs = [
        Kinematics(robot).frame_pose(q, "panda_hand_tcp")[2, 3]
        for q in interpolate_path(robot, path, 0.01)
    ]
    assert max(abs(v - z) for v in zs) <= 0.03 + 1e-3


def test_plane_slide_every_projection_variant(panda):
    spec = load_scene(SLIDE)
    checker = make_checker(spec.robot, spec.world)
    for projection in Projection:
        cset = ConstrainedSettings(projection=projection)
        r = plan(
            spec.problem, bounded(plan_settings(spec, seed=6), constrained=cset), checker=checker
        )
        assert r.solved, (projection, r.message)
        assert_path_on_manifold_and_free(spec.problem, r.path)
        assert isinstance(r.constrained.constraint_residuals[0].max_residual, float)
    plane = spec.problem.constraints[0]
    assert isinstance(plane, PlaneConstraint)
    with pytest.raises(InvalidValue):
        replace(ConstrainedSettings(), delta=-1.0)


def test_same_seed_same_path(glass, glass_checker):
    a = plan(glass.problem, bounded(plan_settings(glass, seed=7)), checker=glass_checker)
    b = plan(glass.problem, bounded(plan_settings(glass, seed=7)), checker=glass_checker)
    assert a.solved and b.solved
    np.testing.assert_array_equal(a.path, b.path)


def test_an_error_inside_a_constraint_callback_surfaces_after_solve(panda):
    from planner.constraints import FunctionConstraint

    start = np.array([-0.5, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
    goal = np.array([0.9, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])

    def f(q):
        if q[0] > 0.5:
            raise ValueError("deliberate failure inside the constraint")
        return q[6:7] - 0.785

    row = np.zeros((1, 7))
    row[0, 6] = 1.0
    lock7 = FunctionConstraint(panda, f, lambda q: row, 1, name="joint7")
    problem = Problem(panda, World(()), start, goal, constraints=[lock7])
    checker = make_checker(panda, World(()))
    for space in Space:
        with pytest.raises(ValueError, match="deliberate"):
            plan(
                problem,
                bounded(constrained=ConstrainedSettings(space=space)),
                checker=checker,
            )


def test_states_where_the_hulls_fail_the_margin_are_judged_by_the_meshes_distances(glass):
    """A state between the ends needs 2 mm to obstacles: on the hulls, else on the meshes.

    States where the hulls just fail the margin are found by bisection between a state
    the hulls clear and a colliding one, then moved up to 6 mrad further in; each verdict
    is checked against the meshes' distances (coal distance queries, not the margin
    queries the check asks), leaving out states within 0.2 mm of the margin. (In this
    scene such states lack the margin on the meshes too; the next test has one that
    keeps it.)
    """
    from planner.planning.constrained import _Manifold

    checker = make_checker(glass.robot, glass.world)
    ctx = _Manifold(glass.problem, plan_settings(glass), checker)
    margins = ctx._m_obstacles
    pairs = np.flatnonzero(margins > 0)
    margin = float(margins[pairs[0]])
    space = glass.robot.space
    rng = np.random.default_rng(0)

    def hulls_clear(q):
        return checker.is_valid_with_margins(q, margins)

    kept = refused = 0
    for _ in range(60):
        q0, q1 = space.random_configuration(rng), space.random_configuration(rng)
        if not (checker.is_valid(q0) and hulls_clear(q0)) or checker.is_valid(q1):
            continue
        lo, hi = 0.0, 1.0  # hulls clear at lo, not at hi
        for _ in range(30):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if hulls_clear(q0 + mid * (q1 - q0)) else (lo, mid)
        for extra in np.linspace(0.0, 6e-3, 7):
            t = hi + extra / max(np.abs(q1 - q0).max(), 1e-9)
            q = q0 + min(t, 1.0) * (q1 - q0)
            if hulls_clear(q) or not checker.is_valid(q):
                continue
            distance = checker.pairs_distance_bounds(q, pairs, exact=True).min()
            if abs(distance - margin) < 2e-4:
                continue
            assert ctx.valid(q) == (distance > margin), (q.tolist(), distance)
            kept += distance > margin
            refused += distance < margin
    assert refused >= 20, (kept, refused)


def test_a_block_inside_a_links_hull_but_clear_of_its_mesh_leaves_the_state_valid(panda):
    """A 1 cm block by the Panda's wrist: within 2 mm of the links' convex hulls.

    3.6 cm from the meshes the state keeps its margin there (the hulls alone would
    refuse it); 8 cm along x the block is 1.3 mm from `panda_link5`'s mesh and takes it.
    """
    from planner.planning.constrained import _Manifold

    q = panda.space.neutral()
    hand_down = AxisConstraint(panda, "panda_hand", [0, 0, 1], [0, 0, -1], angle=1.5)
    inside = q.copy()
    inside[6] += 1e-3  # not an end (the ends are only checked for collisions); turns the hand

    def verdicts(x):
        pose = pose_from_xyz_rpy([x, 0.0, 0.771], [0, 0, 0])
        world = World((Obstacle("block", Box((0.01, 0.01, 0.01)), pose),))
        checker = make_checker(panda, world)
        problem = Problem(panda, world, q, q + 0.3, constraints=(hand_down,))
        ctx = _Manifold(problem, PlanSettings(), checker)
        pairs = np.flatnonzero(ctx._m_obstacles > 0)
        distance = checker.pairs_distance_bounds(inside, pairs, exact=True).min()
        on_hulls = checker.is_valid_with_margins(inside, ctx._m_obstacles)
        return distance, on_hulls, checker.is_valid(inside), ctx.valid(inside)

    distance, on_hulls, free, valid = verdicts(0.546)
    assert distance > 0.03 and not on_hulls and free and valid
    distance, on_hulls, free, valid = verdicts(0.466)
    assert 0.0 < distance < 0.002 and not on_hulls and free and not valid
