"""planner: motion planning for redundant robot arms (OMPL, FCL/coal, Pinocchio, meshcat)."""

from __future__ import annotations

from planner.collision import CollisionChecker, make_checker
from planner.model.dh import DhTable, robot_from_dh
from planner.errors import InputError, PlannerError
from planner.kinematics.families import FamilySampler, ik_families
from planner.world.geometry import Box, Cylinder, Mesh, Obstacle, Sphere, World
from planner.planning.goals import GoalSet, PoseGoal, TSRGoal
from planner.kinematics.ik import IkSettings, IkSolver, solve_ik
from planner.planning.joint_space import MotionCheckSettings, PlanResult, PlanSettings, PlanStatus, plan
from planner.planning.problem import JointGoal, Problem
from planner.model.robot import Robot
from planner.io.scene import SceneSpec, load_scene, plan_settings
from planner.planning.verify import recheck_path

__version__ = "0.1.0"

__all__ = [
    "Box",
    "CollisionChecker",
    "Cylinder",
    "DhTable",
    "FamilySampler",
    "GoalSet",
    "IkSettings",
    "IkSolver",
    "InputError",
    "JointGoal",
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
    "World",
    "ik_families",
    "load_scene",
    "make_checker",
    "plan",
    "plan_settings",
    "recheck_path",
    "robot_from_dh",
    "solve_ik",
]
