"""MotionBenchMaker problem folders: a robot plus families of MoveIt scene/request pairs.

Layout (as in `../shared/mbm/panda`): `<robot>.urdf`, `<robot>.srdf`, `meshes/`, and
`problems/<family>/sceneNNNN.yaml` with `requestNNNN.yaml` beside it.
"""

from __future__ import annotations

import glob
import os
import re

from planner.errors import InvalidValue, SceneFileError
from planner.io.moveit import problem_from_moveit, read_motion_plan_request, read_planning_scene
from planner.model.robot import Robot
from planner.planning.problem import Problem


class MbmSuite:
    """A MotionBenchMaker folder; the robot is built once and shared by every problem."""

    def __init__(self, root: str, *, group: str | None = None):
        self.root = os.path.abspath(root)
        if not os.path.isdir(self.root):
            raise SceneFileError(self.root, "MBM folder not found")
        urdfs = sorted(glob.glob(os.path.join(self.root, "*.urdf")))
        if not urdfs:
            raise SceneFileError(self.root, "no URDF in the MBM folder")
        self.urdf = urdfs[0]
        srdf = self.urdf[: -len(".urdf")] + ".srdf"
        self.srdf = srdf if os.path.isfile(srdf) else None
        self.problems_dir = os.path.join(self.root, "problems")
        self._group = group
        self._robot: Robot | None = None

    @property
    def robot(self) -> Robot:
        """The robot, built on first use for the requests' planning group."""
        if self._robot is None:
            group = self._group
            if group is None:
                first = self.scene_names()[0]
                group = read_motion_plan_request(
                    self.request_path(first, self.indices(first)[0])
                ).group
            self._robot = Robot(self.urdf, self.srdf, group=group, package_dirs=[self.root])
        return self._robot

    def scene_names(self) -> list[str]:
        """Problem families (sub-folders of `problems/`)."""
        names = sorted(
            d
            for d in os.listdir(self.problems_dir)
            if os.path.isdir(os.path.join(self.problems_dir, d))
        )
        if not names:
            raise SceneFileError(self.problems_dir, "no problem families")
        return names

    def indices(self, family: str) -> list[int]:
        """Problem numbers of a family, ascending."""
        files = glob.glob(os.path.join(self.problems_dir, family, "scene*.yaml"))
        return sorted(int(m.group(1)) for f in files if (m := re.search(r"scene(\d+)\.yaml$", f)))

    def scene_path(self, family: str, index: int) -> str:
        """Path of a problem's PlanningScene YAML."""
        return os.path.join(self.problems_dir, family, f"scene{index:04d}.yaml")

    def request_path(self, family: str, index: int) -> str:
        """Path of a problem's MotionPlanRequest YAML."""
        return os.path.join(self.problems_dir, family, f"request{index:04d}.yaml")

    def problem(self, family: str, index: int) -> Problem:
        """Problem `index` of `family`."""
        if family not in self.scene_names():
            raise InvalidValue("MBM family", f"'{family}' not in {', '.join(self.scene_names())}")
        scene = read_planning_scene(self.scene_path(family, index))
        request = read_motion_plan_request(self.request_path(family, index))
        return problem_from_moveit(self.robot, scene, request, name=f"{family}/{index:04d}")
