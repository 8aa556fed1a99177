"""DH tables to Pinocchio robots: Franka's published table against the URDF, the planar 3R arm."""

from __future__ import annotations

import textwrap

import numpy as np
import pinocchio as pin
import pytest

from planner.collision import make_checker
from planner.errors import InvalidValue, MissingKey, SceneFileError, UnknownKey
from planner.io.dh_spec import dh_table_from_spec, robot_from_dh_spec
from planner.kinematics.kinematics import Kinematics
from planner.model.dh import (
    DhRow,
    DhTable,
    dh_forward_kinematics,
    dh_transform,
    model_from_dh,
    robot_from_dh,
)
from planner.model.spatial import pose_from_xyz_rpy
from planner.world.shapes import Box
from planner.world.world import Obstacle, World

P = np.pi / 2
# Franka Emika's published modified (Craig) DH parameters and joint limits of the Panda:
# (a_{i-1}, d_i, alpha_{i-1}), then the flange 0.107 m along z7.
FRANKA_DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -P),
    (0.0, 0.316, P),
    (0.0825, 0.0, P),
    (-0.0825, 0.384, -P),
    (0.0, 0.0, P),
    (0.088, 0.0, P),
]
FRANKA_LIMITS = [
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
]


def franka_table() -> DhTable:
    rows = [
        DhRow(a=a, d=d, alpha=al, lower=lo, upper=hi)
        for (a, d, al), (lo, hi) in zip(FRANKA_DH, FRANKA_LIMITS, strict=True)
    ]
    rows.append(DhRow(d=0.107, kind="fixed"))
    return DhTable(tuple(rows), "modified")


def test_franka_dh_table_matches_the_urdf_panda_flange(panda):
    dh = robot_from_dh(franka_table(), "panda_dh")
    assert dh.dof == 7
    np.testing.assert_allclose(dh.space.lower, panda.space.lower)
    np.testing.assert_allclose(dh.space.upper, panda.space.upper)
    # up to one fixed transform, measured once at the zero configuration
    q0 = np.zeros(7)
    offset = np.linalg.inv(Kinematics(dh).frame_pose(q0, "tool")) @ Kinematics(panda).frame_pose(
        q0, "panda_link8"
    )
    rng = np.random.default_rng(11)
    for _ in range(50):
        q = panda.space.random_configuration(rng)
        np.testing.assert_allclose(
            Kinematics(dh).frame_pose(q, "tool") @ offset,
            Kinematics(panda).frame_pose(q, "panda_link8"),
            atol=1e-9,
        )
        np.testing.assert_allclose(
            dh_forward_kinematics(franka_table(), q),
            Kinematics(dh).frame_pose(q, "tool"),
            atol=1e-12,
        )
    assert np.abs(offset - np.eye(4)).max() < 1e-12  # Franka's URDF follows its DH table exactly


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_planar_3r_matches_its_closed_form(convention):
    L = (0.5, 0.35, 0.2)
    if convention == "standard":
        rows = tuple(DhRow(a=length) for length in L)
    else:  # Craig's convention: (alpha, a) = (0, 0), (0, L1), (0, L2), then a fixed row for L3
        rows = (DhRow(), DhRow(a=L[0]), DhRow(a=L[1]), DhRow(a=L[2], kind="fixed"))
    robot = robot_from_dh(DhTable(rows, convention), "planar3r")
    rng = np.random.default_rng(2)
    for _ in range(20):
        t = rng.uniform(-np.pi, np.pi, 3)
        T = Kinematics(robot).frame_pose(t, "tool")
        x = L[0] * np.cos(t[0]) + L[1] * np.cos(t[0] + t[1]) + L[2] * np.cos(t.sum())
        y = L[0] * np.sin(t[0]) + L[1] * np.sin(t[0] + t[1]) + L[2] * np.sin(t.sum())
        phi = t.sum()
        np.testing.assert_allclose(T[:3, 3], [x, y, 0.0], atol=1e-12)
        np.testing.assert_allclose(
            T[:2, :2], [[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]], atol=1e-12
        )


@pytest.mark.parametrize("convention", ["standard", "modified"])
def test_pinocchio_model_equals_the_product_of_link_transforms(convention):
    """Revolute, prismatic and fixed rows with offsets, base and tool transforms."""
    rng = np.random.default_rng(4)
    kinds = ["revolute", "prismatic", "revolute", "fixed", "revolute", "prismatic", "revolute"]
    rows = tuple(
        DhRow(
            a=rng.uniform(-0.3, 0.3),
            alpha=rng.uniform(-np.pi, np.pi),
            d=rng.uniform(-0.3, 0.3),
            theta=rng.uniform(-np.pi, np.pi),
            kind=k,
            lower=-1.0,
            upper=1.0,
        )
        for k in kinds
    )
    base = dh_transform(0.1, 0.3, 0.2, -0.4, "standard")
    tool = dh_transform(0.05, -0.2, 0.1, 0.7, "modified")
    table = DhTable(rows, convention, base, tool)
    robot = robot_from_dh(table, "mixed")
    assert [j.kind for j in robot.joints] == [k for k in kinds if k != "fixed"]
    for _ in range(20):
        q = robot.space.random_configuration(rng)
        np.testing.assert_allclose(
            Kinematics(robot).frame_pose(q, "tool"), dh_forward_kinematics(table, q), atol=1e-12
        )
    # every DH frame i is a `link<i>` frame of the model
    q = robot.space.random_configuration(rng)
    T = base.copy()
    k = 0
    for i, row in enumerate(rows, start=1):
        v = 0.0 if row.kind == "fixed" else q[k]
        k += row.kind != "fixed"
        d, th = (row.d + v, row.theta) if row.kind == "prismatic" else (row.d, row.theta + v)
        T = T @ dh_transform(row.a, row.alpha, d, th, convention)
        np.testing.assert_allclose(Kinematics(robot).frame_pose(q, f"link{i}"), T, atol=1e-12)


def test_robot_from_models_is_a_full_robot():
    robot = robot_from_dh(franka_table(), "panda_dh", link_radius=0.05)
    assert robot.tip_frame == "tool"
    assert robot.joint_names == [f"joint{i}" for i in range(1, 8)]
    assert robot.collision_model.ngeoms > 0
    q = robot.space.neutral()
    assert robot.space.q_pin(q) is q
    # capsules touching at the zero configuration are disabled like MoveIt's "default" pairs
    assert make_checker(robot, World()).is_valid(
        np.clip(np.zeros(7), robot.space.lower, robot.space.upper)
    )
    box = Obstacle("box", Box((0.1, 0.1, 0.1)), pose_from_xyz_rpy([0.73, 0.0, 0.43], [0, 0, 0]))
    checker = make_checker(robot, World((box,)))
    assert checker.is_valid(np.array([0.0, 0.0, 0.0, -0.1, 0.0, 0.1, 0.0]))  # upright
    assert not checker.is_valid(np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.8, 0.0]))  # tool in the box


def test_folded_planar_arm_collides_with_itself():
    rows = (DhRow(a=0.5), DhRow(a=0.3), DhRow(a=0.5))
    robot = robot_from_dh(DhTable(rows, "standard"), "planar3r", link_radius=0.04)
    checker = make_checker(robot, World())
    assert checker.is_valid(np.array([0.0, 0.5, 0.5]))
    assert not checker.is_valid(np.array([0.0, 3.0, 3.0]))  # link 3 folded back onto link 1
    assert checker.colliding_pairs(np.array([0.0, 3.0, 3.0])) == [("link1", "link3")]


def test_dh_scene_spec_and_scene_file(tmp_path):
    spec = {
        "convention": "standard",
        "joints": [
            {"a": 0.5, "lower": -2.0, "upper": 2.0, "name": "shoulder"},
            {"a": 0.35},
            {"type": "prismatic", "alpha": 0.0, "lower": 0.0, "upper": 0.3},
        ],
        "base": {"xyz": [0.0, 0.0, 0.1]},
        "link_radius": 0.02,
    }
    robot = robot_from_dh_spec(spec, "rrp")
    assert robot.name == "rrp" and robot.joint_names == ["shoulder", "joint2", "joint3"]
    assert [j.kind for j in robot.joints] == ["revolute", "revolute", "prismatic"]
    np.testing.assert_allclose(
        Kinematics(robot).frame_pose(np.array([0.0, 0.0, 0.2]), "tool")[:3, 3], [0.85, 0.0, 0.3]
    )
    scene = tmp_path / "dh_scene.yaml"
    scene.write_text(
        textwrap.dedent("""
        robot:
          name: planar3r
          dh:
            convention: modified
            joints:
              - {a: 0.0}
              - {a: 0.5}
              - {a: 0.35}
              - {a: 0.2, type: fixed}
        start: [0.0, 0.0, 0.0]
        goal: [1.0, -0.5, 0.3]
    """)
    )
    from planner.io.scene import load_scene

    loaded = load_scene(scene)
    assert loaded.robot.dof == 3
    np.testing.assert_allclose(
        Kinematics(loaded.robot).frame_pose(np.zeros(3), "tool")[:3, 3], [1.05, 0.0, 0.0]
    )


def test_bad_dh_specs_raise(tmp_path):
    with pytest.raises(MissingKey):
        dh_table_from_spec({"convention": "modified"})
    with pytest.raises(UnknownKey):
        dh_table_from_spec({"joints": [{"a": 0.1, "length": 2}]})
    with pytest.raises(InvalidValue):
        dh_table_from_spec({"joints": [{"a": 0.1}], "convention": "craig"})
    with pytest.raises(InvalidValue):
        dh_table_from_spec({"joints": [{"a": "far"}]})
    with pytest.raises(InvalidValue):
        dh_table_from_spec({"joints": [{"type": "ball"}]})
    with pytest.raises(InvalidValue):
        dh_table_from_spec({"joints": []})
    with pytest.raises(InvalidValue):
        DhTable((DhRow(kind="fixed"),))  # nothing moves
    with pytest.raises(InvalidValue):
        DhTable((DhRow(lower=1.0, upper=-1.0),))
    with pytest.raises(InvalidValue):
        dh_transform(0, 0, 0, 0, "craig")
    with pytest.raises(InvalidValue):
        model_from_dh(DhTable((DhRow(a=0.3), DhRow(a=0.3))), link_radius=-1.0)
    with pytest.raises(InvalidValue):
        dh_forward_kinematics(franka_table(), np.zeros(6))
    scene = tmp_path / "bad.yaml"
    scene.write_text("robot: {dh: {joints: [{a: 0.1, alpha: x}]}}\nstart: [0]\ngoal: [0]\n")
    from planner.io.scene import load_scene

    with pytest.raises(SceneFileError):
        load_scene(scene)


def test_pinocchio_dh_model_keeps_the_limits():
    model, collision, _ = model_from_dh(franka_table())
    assert model.nq == 7 and collision.ngeoms == 0
    np.testing.assert_allclose(model.lowerPositionLimit, [lo for lo, _ in FRANKA_LIMITS])
    np.testing.assert_allclose(model.upperPositionLimit, [hi for _, hi in FRANKA_LIMITS])
    assert all(j.shortname() == "JointModelRZ" for j in model.joints[1:])
    assert isinstance(model, pin.Model)


def test_the_documented_panda_table_parses_and_matches(panda):
    import os
    import re

    import yaml

    doc = os.path.join(os.path.dirname(__file__), "..", "docs", "kinematics.md")
    block = re.search(r"```yaml\n(.*?)```", open(doc, encoding="utf-8").read(), re.S).group(1)
    spec = yaml.safe_load(block)["robot"]
    robot = robot_from_dh_spec(spec["dh"], spec["name"])
    q = panda.space.random_configuration(np.random.default_rng(0))
    # alpha written as 1.5708 in YAML: pi/2 to 4e-6 rad
    np.testing.assert_allclose(
        Kinematics(robot).frame_pose(q, "tool"),
        Kinematics(panda).frame_pose(q, "panda_link8"),
        atol=1e-4,
    )
