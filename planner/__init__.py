"""planner: motion planning for redundant robot arms (OMPL, FCL/coal, Pinocchio, meshcat).

What a user needs, by task (everything else lives in the subpackages):

- plan: `Robot` (its planning vector: `robot.space`, a `ConfigurationSpace`), `World`,
  `Obstacle` and shapes, `Problem` with a `JointGoal`, `PoseGoal`, `TSRGoal` or `GoalSet`,
  `PlanSettings` (and `MotionCheckSettings`, `RRTConnectSettings`, `Exploration`), `plan`
  -> `PlanResult`; files: `load_scene`, `plan_settings`, `read_problem`; many queries in
  one scene: `PlanningSession`;
- task-space constraints: `OrientationConstraint`, `AxisConstraint`, `PointConstraint`
  and the others of `planner.constraints`, `ConstrainedSettings`;
- attached bodies and padding: `AttachedBody`, `CollisionPadding`;
- trajectories and straight-line moves: `time_parameterize`, `robot_limits`,
  `Trajectory`, `plan_cartesian`;
- audits: `certify_path` (`planner verify`), `CertificateRule`, `recheck_path`;
- kinematics: `Kinematics`, `IkSolver`, `IkSettings`, `solve_ik`, `ik_families`;
- extension: `register_planner` with a `PlannerSpec`, `register_format` with a
  `ProblemFormat`, `make_checker` and the collision tiers of `planner.collision`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the names below, for type checkers and readers
    from planner.collision import CertificateRule, CollisionChecker, make_checker
    from planner.constraints import (
        AxisConstraint,
        Constraint,
        LineConstraint,
        OrientationConstraint,
        PlaneConstraint,
        PointConstraint,
        RelativePoseConstraint,
        StackedConstraint,
        TsrConstraint,
    )
    from planner.errors import InputError, PlannerError
    from planner.io.problems import ProblemFormat, read_problem, register_format
    from planner.io.scene import SceneSpec, load_scene, plan_settings
    from planner.kinematics.families import ik_families
    from planner.kinematics.ik import IkSettings, IkSolver, solve_ik
    from planner.kinematics.kinematics import Kinematics
    from planner.model.configuration_space import ConfigurationSpace
    from planner.model.dh import robot_from_dh
    from planner.model.robot import Robot
    from planner.planning import plan
    from planner.planning.goals import GoalSet, PoseGoal, TSRGoal
    from planner.planning.planners import (
        Exploration,
        PlannerSpec,
        RRTConnectSettings,
        register_planner,
    )
    from planner.planning.problem import JointGoal, Problem
    from planner.planning.result import PlanResult, PlanStatus
    from planner.planning.session import PlanningSession
    from planner.planning.settings import ConstrainedSettings, MotionCheckSettings, PlanSettings
    from planner.planning.verify import PathCertificate, certify_path, recheck_path
    from planner.trajectory import Trajectory, plan_cartesian, robot_limits, time_parameterize
    from planner.world import AttachedBody, CollisionPadding
    from planner.world.shapes import Box, Cylinder, Mesh, Sphere
    from planner.world.world import Obstacle, World

# Each exported name's module: imported on first use, so that `import planner` (and the
# command line) load only what is used (PEP 562).
_EXPORTS = {
    "AttachedBody": "planner.world",
    "AxisConstraint": "planner.constraints",
    "Box": "planner.world.shapes",
    "CertificateRule": "planner.collision",
    "CollisionChecker": "planner.collision",
    "CollisionPadding": "planner.world",
    "ConfigurationSpace": "planner.model.configuration_space",
    "ConstrainedSettings": "planner.planning.settings",
    "Constraint": "planner.constraints",
    "Cylinder": "planner.world.shapes",
    "Exploration": "planner.planning.planners",
    "GoalSet": "planner.planning.goals",
    "IkSettings": "planner.kinematics.ik",
    "IkSolver": "planner.kinematics.ik",
    "InputError": "planner.errors",
    "JointGoal": "planner.planning.problem",
    "Kinematics": "planner.kinematics.kinematics",
    "LineConstraint": "planner.constraints",
    "Mesh": "planner.world.shapes",
    "MotionCheckSettings": "planner.planning.settings",
    "Obstacle": "planner.world.world",
    "OrientationConstraint": "planner.constraints",
    "PathCertificate": "planner.planning.verify",
    "PlanResult": "planner.planning.result",
    "PlanSettings": "planner.planning.settings",
    "PlanStatus": "planner.planning.result",
    "PlaneConstraint": "planner.constraints",
    "PlannerError": "planner.errors",
    "PlannerSpec": "planner.planning.planners",
    "PlanningSession": "planner.planning.session",
    "PointConstraint": "planner.constraints",
    "PoseGoal": "planner.planning.goals",
    "Problem": "planner.planning.problem",
    "ProblemFormat": "planner.io.problems",
    "RRTConnectSettings": "planner.planning.planners",
    "RelativePoseConstraint": "planner.constraints",
    "Robot": "planner.model.robot",
    "SceneSpec": "planner.io.scene",
    "Sphere": "planner.world.shapes",
    "StackedConstraint": "planner.constraints",
    "TSRGoal": "planner.planning.goals",
    "Trajectory": "planner.trajectory",
    "TsrConstraint": "planner.constraints",
    "World": "planner.world.world",
    "certify_path": "planner.planning.verify",
    "ik_families": "planner.kinematics.families",
    "load_scene": "planner.io.scene",
    "make_checker": "planner.collision",
    "plan": "planner.planning",
    "plan_cartesian": "planner.trajectory",
    "plan_settings": "planner.io.scene",
    "read_problem": "planner.io.problems",
    "recheck_path": "planner.planning.verify",
    "register_format": "planner.io.problems",
    "register_planner": "planner.planning.planners",
    "robot_from_dh": "planner.model.dh",
    "robot_limits": "planner.trajectory",
    "solve_ik": "planner.kinematics.ik",
    "time_parameterize": "planner.trajectory",
}


__version__ = "0.1.0"

__all__ = [
    "AttachedBody",
    "AxisConstraint",
    "Box",
    "CertificateRule",
    "CollisionChecker",
    "CollisionPadding",
    "ConfigurationSpace",
    "ConstrainedSettings",
    "Constraint",
    "Cylinder",
    "Exploration",
    "GoalSet",
    "IkSettings",
    "IkSolver",
    "InputError",
    "JointGoal",
    "Kinematics",
    "LineConstraint",
    "Mesh",
    "MotionCheckSettings",
    "Obstacle",
    "OrientationConstraint",
    "PathCertificate",
    "PlanResult",
    "PlanSettings",
    "PlanStatus",
    "PlaneConstraint",
    "PlannerError",
    "PlannerSpec",
    "PlanningSession",
    "PoseGoal",
    "PointConstraint",
    "Problem",
    "ProblemFormat",
    "RRTConnectSettings",
    "RelativePoseConstraint",
    "Robot",
    "SceneSpec",
    "Sphere",
    "StackedConstraint",
    "TSRGoal",
    "Trajectory",
    "TsrConstraint",
    "World",
    "certify_path",
    "ik_families",
    "load_scene",
    "make_checker",
    "plan",
    "plan_cartesian",
    "plan_settings",
    "read_problem",
    "recheck_path",
    "register_format",
    "register_planner",
    "robot_from_dh",
    "robot_limits",
    "solve_ik",
    "time_parameterize",
]


def __getattr__(name: str):
    """An exported name, imported from its module on first use."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the exported ones not imported yet included."""
    return sorted(set(globals()) | set(_EXPORTS))
