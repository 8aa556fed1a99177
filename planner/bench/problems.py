"""Problem sets: a spec's sources expanded into problem references, and a worker's loader.

The coordinator only lists files (`expand_sources`); a worker builds the problems
(`ProblemLoader`), each robot once per source and the last few problems with their
collision checkers cached, so consecutive runs of one problem reuse them.
"""

from __future__ import annotations

import dataclasses
import glob
import os
import re
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from planner.bench.spec import ExperimentSpec, ProblemSource, RobotRef
from planner.collision import CollisionChecker
from planner.errors import InvalidValue
from planner.io.mbm import MbmSuite
from planner.io.problems import Overrides, ProblemInput, read_problem
from planner.kinematics.kinematics import Kinematics
from planner.planning import JointGoal, Problem
from planner.planning.goals import PoseGoal
from planner.planning.session import PlanningSession
from planner.planning.settings import MotionCheckSettings

_SCENE_FILE = re.compile(r"scene(\d+)\.ya?ml$")


@dataclass(frozen=True)
class ProblemRef:
    """Where one problem's files are; enough for any worker to build it."""

    problem_set: str
    problem_id: str  # unique within the experiment, e.g. "box_panda/0007"
    kind: str  # its format in `planner.io.problems`: "scene" (native) or "moveit"
    scene: str  # native scene file, or MoveIt PlanningScene YAML
    request: str = ""  # MoveIt MotionPlanRequest YAML
    mbm_root: str = ""  # MotionBenchMaker folder holding the robot (moveit problems)
    robot: RobotRef | None = None  # explicit robot (moveit problems outside the MBM layout)


@dataclass(frozen=True)
class ProblemSet:
    """Problems reported together (a Planner Arena experiment)."""

    name: str
    problems: tuple[ProblemRef, ...]
    description: str


def expand_sources(spec: ExperimentSpec) -> list[ProblemSet]:
    """Every problem set of the spec, in spec order; raise if a source matches nothing."""
    sets: list[ProblemSet] = []
    for i, source in enumerate(spec.sources):
        sets.extend(_EXPAND[source.kind](source, f"problems[{i}]"))
    names = [s.name for s in sets]
    for n in names:
        if names.count(n) > 1:
            raise InvalidValue(
                "problems", f"two problem sets are named '{n}': give sources a `name`"
            )
    return sets


def _matches(patterns: tuple[str, ...], want_dir: bool, where: str) -> list[str]:
    out: list[str] = []
    for p in patterns:
        found = sorted(m for m in glob.glob(p) if os.path.isdir(m) == want_dir)
        if not found:
            what = "folder" if want_dir else "file"
            raise InvalidValue(where, f"'{p}' matches no {what}")
        out.extend(f for f in found if f not in out)
    return out


def _moveit_sets(source: ProblemSource, where: str) -> list[ProblemSet]:
    folders = _matches(source.patterns, True, f"{where}.moveit")
    sets = []
    for folder in folders:
        indices = sorted(
            int(m.group(1)) for f in os.listdir(folder) if (m := _SCENE_FILE.search(f))
        )
        if not indices:
            raise InvalidValue(f"{where}.moveit", f"no sceneNNNN.yaml in {folder}")
        if source.indices is not None:
            missing = [k for k in source.indices if k not in indices]
            if missing:
                raise InvalidValue(f"{where}.indices", f"no problem {missing[0]} in {folder}")
            indices = list(source.indices)
        if source.limit is not None:
            indices = indices[: source.limit]
        mbm_root = ""
        if source.robot is None:
            mbm_root = os.path.dirname(os.path.dirname(folder))
            if not glob.glob(os.path.join(mbm_root, "*.urdf")):
                raise InvalidValue(
                    f"{where}.robot",
                    f"{folder} is not in the MotionBenchMaker layout (no URDF in {mbm_root}): "
                    "give the source a `robot: {urdf: ...}`",
                )
        base = os.path.basename(folder)
        name = (
            base
            if source.name is None
            else (source.name if len(folders) == 1 else f"{source.name}-{base}")
        )
        refs = []
        for k in indices:
            scene = _pair_file(folder, "scene", k)
            request = _pair_file(folder, "request", k)
            if not os.path.isfile(request):
                raise InvalidValue(f"{where}.moveit", f"{scene} has no {os.path.basename(request)}")
            refs.append(
                ProblemRef(
                    name, f"{base}/{k:04d}", "moveit", scene, request, mbm_root, source.robot
                )
            )
        sets.append(ProblemSet(name, tuple(refs), f"MoveIt scene/request pairs in {folder}"))
    return sets


def _pair_file(folder: str, stem: str, index: int) -> str:
    for ext in (".yaml", ".yml"):
        p = os.path.join(folder, f"{stem}{index:04d}{ext}")
        if os.path.isfile(p):
            return p
    return os.path.join(folder, f"{stem}{index:04d}.yaml")


def _scene_sets(source: ProblemSource, where: str) -> list[ProblemSet]:
    files = _matches(source.patterns, False, f"{where}.scenes")
    if source.limit is not None:
        files = files[: source.limit]
    stems = [os.path.splitext(os.path.basename(f))[0] for f in files]
    name = source.name or (stems[0] if len(files) == 1 else "scenes")
    ids = [
        s if stems.count(s) == 1 else os.path.relpath(f) for s, f in zip(stems, files, strict=True)
    ]
    refs = tuple(ProblemRef(name, pid, "scene", f) for pid, f in zip(ids, files, strict=True))
    return [ProblemSet(name, refs, "native scenes: " + ", ".join(files))]


# a spec source's key -> the problem sets it names (their problems' format: `ProblemRef.kind`)
_EXPAND = {"moveit": _moveit_sets, "scenes": _scene_sets}


def tip_pose_goal(problem: Problem) -> PoseGoal:
    """The robot's tip frame pose at the problem's goal configuration (default tolerances)."""
    robot, goal = problem.robot, problem.goal
    if not isinstance(goal, JointGoal):
        raise InvalidValue("goal", f"problem {problem.name} has a {type(goal).__name__}")
    T_world_tip = Kinematics(robot).frame_pose(goal.q, robot.tip_frame)
    return PoseGoal(robot.tip_frame, T_world_tip)


def with_goal_kind(problem: Problem, kind: str) -> Problem:
    """The problem with its goal expressed as `kind` ("joint" keeps a joint goal as it is)."""
    if not isinstance(problem.goal, JointGoal):
        if kind == "pose":
            return problem  # already a task-space goal
        raise InvalidValue(
            "goal", f"problem {problem.name} has a {type(problem.goal).__name__}, not a joint goal"
        )
    if kind == "joint":
        return problem
    return dataclasses.replace(problem, goal=tip_pose_goal(problem))


class ProblemLoader:
    """Builds problems inside a worker; robots once per source, recent problems cached."""

    def __init__(self, cache_size: int = 4):
        self.cache_size = cache_size
        self._suites: dict[str, Any] = {}
        self._problems: OrderedDict[str, dict[str, Any]] = OrderedDict()

    def problem(self, ref: ProblemRef, goal: str) -> Problem:
        """The problem of `ref` with its goal as `goal` ("joint" or "pose")."""
        entry = self._entry(ref)
        key = f"goal:{goal}"
        if key not in entry:
            entry[key] = with_goal_kind(entry["problem"], goal)
        return entry[key]

    def session(self, ref: ProblemRef) -> PlanningSession:
        """The planning session of the problem's robot and world (cached with the problem).

        Its checkers are built once per kind of motion checks, as `plan()` would build
        them (the sphere hierarchy by default).
        """
        entry = self._entry(ref)
        if "session" not in entry:
            entry["session"] = PlanningSession.of(entry["problem"])
        return entry["session"]

    def checker(self, ref: ProblemRef, motion: MotionCheckSettings) -> CollisionChecker:
        """The session's collision checker for these motion checks (`PlanningSession`)."""
        return self.session(ref).checker(motion)

    def _entry(self, ref: ProblemRef) -> dict[str, Any]:
        key = f"{ref.kind}:{ref.scene}:{ref.request}"
        if key in self._problems:
            self._problems.move_to_end(key)
            return self._problems[key]
        entry = {"problem": self._build(ref)}
        self._problems[key] = entry
        while len(self._problems) > self.cache_size:
            self._problems.popitem(last=False)
        return entry

    def _build(self, ref: ProblemRef) -> Problem:
        """Read through `planner.io.read_problem`, in the format `ref.kind` names."""
        robot = None
        if ref.mbm_root:  # one robot per MBM folder, for all its problems
            if ref.mbm_root not in self._suites:
                self._suites[ref.mbm_root] = MbmSuite(ref.mbm_root)
            robot = self._suites[ref.mbm_root].robot
        r = ref.robot
        source = ProblemInput(
            scene=ref.scene,
            request=ref.request or None,
            urdf=None if r is None else r.urdf,
            srdf=None if r is None else r.srdf,
            group=None if r is None else r.group,
            package_dirs=() if r is None else tuple(r.package_dirs),
            robot=robot,
            name=ref.problem_id,
        )
        return read_problem(source, Overrides(read_settings=False), format=ref.kind).problem
