"""RoboPlan's RRT-Connect and path shortcutter on problems sent as JSON lines (run in its own venv).

Started by `bench_peers.py` with RoboPlan's interpreter (e.g. /work/venvs/roboplan/bin/python,
`pip install roboplan==0.7.0`); imports only the standard library, numpy and roboplan.
Reads one JSON object a line on stdin and answers one a line on stdout:

- {"robot": {"urdf", "srdf", "package_paths", "joints"}}: load the robot (answer {"ok": true});
- {"obstacles": [{"name", "kind": box|sphere|cylinder, "size", "pose"}], "start", "goal",
  "seed", "time_limit", "step", "range", "shortcut_iters"}: plan and shortcut; answer
  {"solved", "plan_time", "shortcut_time", "path"} (times [s] of the two calls alone).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np
from roboplan.core import (
    Box,
    Cylinder,
    JointConfiguration,
    PathShortcutter,
    PathShortcuttingOptions,
    Scene,
    Sphere,
    loadUrdfSceneDescription,
)
from roboplan.rrt import RRT, RRTOptions

GROUP = "arm"
COLOR = np.array([0.5, 0.5, 0.5, 1.0])


class Worker:
    def __init__(self, robot: dict):
        description = loadUrdfSceneDescription(robot["urdf"], robot["package_paths"])
        self.scene = Scene("bench", description)
        if robot.get("srdf"):
            with open(robot["srdf"]) as f:
                self.scene.importSrdf(f.read())
        self.joints = list(robot["joints"])
        self.scene.addGroup(GROUP, self.joints)
        self.names: list[str] = []

    def _set_obstacles(self, obstacles: list[dict]) -> None:
        for name in self.names:
            self.scene.removeGeometry(name)
        self.names = []
        for o in obstacles:
            pose = np.asfortranarray(np.array(o["pose"], dtype=float))
            s = o["size"]
            name = "obstacle_" + o["name"]
            if o["kind"] == "box":
                self.scene.addBoxGeometry(name, "universe", Box(*s), pose, COLOR)
            elif o["kind"] == "sphere":
                self.scene.addSphereGeometry(name, "universe", Sphere(s[0]), pose, COLOR)
            elif o["kind"] == "cylinder":
                self.scene.addCylinderGeometry(name, "universe", Cylinder(s[0], s[1]), pose, COLOR)
            else:
                raise ValueError(f"obstacle {o['name']}: kind {o['kind']!r} is not supported")
            self.names.append(name)
        for i, a in enumerate(self.names):  # obstacles touching each other are no collision
            for b in self.names[i + 1 :]:
                self.scene.setCollisions(a, b, False)

    def _configuration(self, q) -> JointConfiguration:
        c = JointConfiguration()
        c.joint_names = self.joints
        c.positions = np.array(q, dtype=float)
        return c

    def solve(self, req: dict) -> dict:
        self._set_obstacles(req["obstacles"])
        self.scene.setRngSeed(int(req["seed"]))
        options = RRTOptions()
        options.group_name = GROUP
        options.rrt_connect = True
        options.max_planning_time = float(req["time_limit"])
        options.max_nodes = 1_000_000
        options.collision_check_step_size = float(req["step"])
        if req.get("range"):
            options.max_connection_distance = float(req["range"])
        rrt = RRT(self.scene, options)
        start, goal = self._configuration(req["start"]), self._configuration(req["goal"])
        t = time.perf_counter()
        path = rrt.plan(start, goal)
        plan_time = time.perf_counter() - t
        positions = [np.asarray(p, dtype=float).tolist() for p in path.positions]
        if not positions:
            return {"solved": False, "plan_time": plan_time, "shortcut_time": 0.0, "path": []}
        shortcutter = PathShortcutter(
            self.scene,
            PathShortcuttingOptions(
                group_name=GROUP,
                max_step_size=float(req["step"]),
                max_iters=int(req["shortcut_iters"]),
                seed=int(req["seed"]),
            ),
        )
        t = time.perf_counter()
        short = shortcutter.shortcut(path)
        shortcut_time = time.perf_counter() - t
        return {
            "solved": True,
            "plan_time": plan_time,
            "shortcut_time": shortcut_time,
            "path": [np.asarray(p, dtype=float).tolist() for p in short.positions],
        }


def main() -> int:
    worker = None
    for line in sys.stdin:
        req = json.loads(line)
        try:
            if "robot" in req:
                worker = Worker(req["robot"])
                out = {"ok": True}
            else:
                out = worker.solve(req)
        except Exception as e:  # reported to the benchmark, which records it
            out = {"error": repr(e)}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
