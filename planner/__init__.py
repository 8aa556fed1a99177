"""planner: motion planning for redundant robot arms (OMPL, FCL/coal, Pinocchio, meshcat)."""

from __future__ import annotations

from planner.collision import CollisionChecker, make_checker
from planner.errors import InputError, PlannerError
from planner.io.scene import SceneSpec, load_scene, plan_settings
from planner.kinematics.families import FamilySampler, ik_families
from planner.kinematics.ik import IkSettings, IkSolver, solve_ik
from planner.kinematics.kinematics import Kinematics
from planner.model.dh import DhTable, robot_from_dh
from planner.model.robot import Robot
from planner.planning import plan
from planner.planning.goals import GoalSet, PoseGoal, TSRGoal
from planner.planning.problem import JointGoal, Problem
from planner.planning.result import PlanResult, PlanStatus
from planner.planning.settings import ConstrainedSettings, MotionCheckSettings, PlanSettings
from planner.planning.verify import recheck_path
from planner.trajectory import Trajectory, plan_cartesian, time_parameterize
from planner.world.shapes import Box, Cylinder, Mesh, Sphere
from planner.world.world import Obstacle, World

__version__ = "0.1.0"

__all__ = [
    "Box",
    "CollisionChecker",
    "ConstrainedSettings",
    "Cylinder",
    "DhTable",
    "FamilySampler",
    "GoalSet",
    "IkSettings",
    "IkSolver",
    "InputError",
    "JointGoal",
    "Kinematics",
    "Mesh",
    "MotionCheckSettings",
    "Obstacle",
    "PlanResult",
    "PlanSettings",
    "PlanStatus",
    "PlannerError",
    "PoseGoal",
    "Problem",
    "Robot",
    "SceneSpec",
    "Sphere",
    "TSRGoal",
    "Trajectory",
    "World",
    "ik_families",
    "load_scene",
    "make_checker",
    "plan",
    "plan_cartesian",
    "plan_settings",
    "recheck_path",
    "robot_from_dh",
    "solve_ik",
    "time_parameterize",
]
