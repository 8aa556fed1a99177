"""Reading what users have: native YAML scenes, MoveIt messages, MotionBenchMaker folders."""

from planner.io.mbm import MbmSuite
from planner.io.moveit import problem_from_moveit, read_motion_plan_request, read_planning_scene
from planner.io.scene import SceneSpec, load_scene, plan_settings

__all__ = [
    "MbmSuite",
    "SceneSpec",
    "load_scene",
    "plan_settings",
    "problem_from_moveit",
    "read_motion_plan_request",
    "read_planning_scene",
]
