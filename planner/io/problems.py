"""One reader of planning problems, backed by a registry of input formats.

The command line, the viewer and batch experiments all read their problems through
`read_problem`. A format is one registry entry (`ProblemFormat`): whether it reads a
given `ProblemInput`, and how. The formats, tried in order:

- `scene`: a native scene file (docs/scene-format.md);
- `moveit`: a MoveIt `PlanningScene` + `MotionPlanRequest` with the robot's URDF (and
  SRDF), or a MotionBenchMaker folder that holds the robot;
- `moveit-scene`: a `PlanningScene` alone with the robot's URDF: its robot state is the
  start (no goal: for auditing paths, `planner verify`).

A new format is a `ProblemFormat` passed to `register_format` (docs/architecture.md,
"Where to add ...").
"""

from __future__ import annotations

import glob
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from planner.errors import InvalidValue
from planner.io.moveit import (
    problem_from_moveit,
    read_motion_plan_request,
    read_planning_scene,
    request_settings,
    robot_for_request,
)
from planner.io.moveit.problem import robot_in_scene
from planner.io.scene import load_scene, plan_settings
from planner.model.robot import Robot
from planner.planning.problem import JointGoal, Problem
from planner.planning.settings import PlanSettings
from planner.trajectory.limits import JointLimitsSpec, check_scaling


@dataclass(frozen=True)
class ProblemInput:
    """What a user names to plan: files, and the robot when the files do not name it."""

    scene: str | None = None  # a native scene, or a MoveIt PlanningScene
    request: str | None = None  # a MoveIt MotionPlanRequest
    urdf: str | None = None
    srdf: str | None = None
    group: str | None = None  # planning group (default: the request's)
    package_dirs: tuple[str, ...] = ()  # folders for package:// URIs
    mbm_root: str | None = None  # a MotionBenchMaker folder holding the robot's URDF/SRDF
    robot: Robot | None = None  # a robot built already (batch runs reuse theirs)
    name: str = ""  # the problem's name (default: from the files)

    def __post_init__(self):
        object.__setattr__(self, "package_dirs", tuple(self.package_dirs))


@dataclass(frozen=True)
class Overrides:
    """What the user asks for beyond the files (None: what the files say)."""

    planner: str | None = None
    time_limit: float | None = None  # [s]
    seed: int | None = None
    simplify: bool | None = None
    check_budget: int | None = None  # collision checks the solve may spend
    backend: str | None = None
    timed: bool = False  # a trajectory will be made (MoveIt's scaling factors are used)
    # False: the caller brings its own settings (a batch experiment's spec), so the files'
    # planner requests are not read (nor warned about); `LoadedProblem.settings` is default
    read_settings: bool = True


@dataclass(frozen=True)
class LoadedProblem:
    """A problem, the planner settings its files ask for, and their trajectory limits.

    `limits`: a scene's `limits:` block (a joint-limits file given besides wins over it);
    `scaling`: a MoveIt request's scaling factors (they win over such a file). `has_goal`
    is False for inputs that give only a start (a scene without a request).
    """

    problem: Problem
    settings: PlanSettings
    limits: JointLimitsSpec = field(default_factory=JointLimitsSpec)
    scaling: JointLimitsSpec = field(default_factory=JointLimitsSpec)
    has_goal: bool = True
    format: str = ""


@dataclass(frozen=True)
class ProblemFormat:
    """A registry entry: its name, which inputs it reads, and how."""

    name: str
    accepts: Callable[[ProblemInput], bool]
    read: Callable[[ProblemInput, Overrides], LoadedProblem]
    describe: str = ""  # what to give, for the error when nothing accepts an input


FORMATS: list[ProblemFormat] = []


def register_format(fmt: ProblemFormat, *, first: bool = False) -> ProblemFormat:
    """Add a format to the registry (tried before the others with `first`)."""
    if any(f.name == fmt.name for f in FORMATS):
        raise InvalidValue("problem format", f"'{fmt.name}' is registered already")
    FORMATS.insert(0 if first else len(FORMATS), fmt)
    return fmt


def problem_format(name: str) -> ProblemFormat:
    """The registered format of that name."""
    for f in FORMATS:
        if f.name == name:
            return f
    raise InvalidValue("problem format", f"unknown '{name}'; known: {[f.name for f in FORMATS]}")


def read_problem(
    source: ProblemInput | str,
    overrides: Overrides | None = None,
    *,
    format: str | None = None,
) -> LoadedProblem:
    """The problem `source` names (a file name is a `ProblemInput(scene=...)`).

    The first registered format that accepts it reads it, or the format named `format`.
    """
    if isinstance(source, str | os.PathLike):
        source = ProblemInput(scene=os.fspath(source))
    overrides = overrides or Overrides()
    if format is not None:
        fmt = problem_format(format)
    else:
        found = next((f for f in FORMATS if f.accepts(source)), None)
        if found is None:
            wanted = "; or ".join(f.describe for f in FORMATS if f.describe)
            raise InvalidValue("arguments", f"need {wanted}")
        fmt = found
    return replace(fmt.read(source, overrides), format=fmt.name)


# -- the formats -------------------------------------------------------------------------


SCENE_SUFFIXES = (".yaml", ".yml")


def _given(path: str | None, what: str) -> str:
    """The file `path` of a format's input, or a clear error when the input does not name it."""
    if path is None:
        raise InvalidValue("arguments", f"need {what}")
    return path


def _native_accepts(s: ProblemInput) -> bool:
    if not s.scene or s.request or s.urdf or s.mbm_root or s.robot:
        return False
    return s.scene.lower().endswith(SCENE_SUFFIXES)


def _native_read(s: ProblemInput, o: Overrides) -> LoadedProblem:
    spec = load_scene(_given(s.scene, "a scene file"))
    settings = plan_settings(
        spec,
        planner=o.planner,
        time_limit=o.time_limit,
        seed=o.seed,
        simplify=o.simplify,
        check_budget=o.check_budget,
        backend=o.backend,
    )
    problem = spec.problem if not s.name else replace(spec.problem, name=s.name)
    return LoadedProblem(problem, settings, spec.limits or JointLimitsSpec())


def _robot(s: ProblemInput, request=None) -> Robot:
    """The robot of a MoveIt input: given, from the URDF, or from the MBM folder."""
    if s.robot is not None:
        return s.robot
    urdf, srdf = s.urdf, s.srdf
    if urdf is None and s.mbm_root:
        urdfs = sorted(glob.glob(os.path.join(s.mbm_root, "*.urdf")))
        srdfs = sorted(glob.glob(os.path.join(s.mbm_root, "*.srdf")))
        if not urdfs:
            raise InvalidValue("robot", f"no URDF in {s.mbm_root}")
        urdf, srdf = urdfs[0], srdfs[0] if srdfs else None
    urdf = _given(urdf, "a robot (a URDF, an MBM folder or a Robot)")
    dirs = s.package_dirs or ((s.mbm_root,) if s.mbm_root else ())
    if request is not None:
        return robot_for_request(request, urdf, srdf, group=s.group, package_dirs=dirs)
    return Robot(urdf, srdf, group=s.group, package_dirs=list(dirs))


def _request_scaling(value: float | None, name: str) -> float | None:
    """A request's factor: None when absent or 0 (MoveIt: use the default)."""
    if value is None or value == 0:
        return None
    return check_scaling(value, f"motion plan request: {name}_scaling_factor")


def _moveit_accepts(s: ProblemInput) -> bool:
    return bool(s.scene and s.request and (s.urdf or s.mbm_root or s.robot))


def _moveit_read(s: ProblemInput, o: Overrides) -> LoadedProblem:
    request_file = _given(s.request, "a MotionPlanRequest file")
    request = read_motion_plan_request(request_file)
    scene = read_planning_scene(_given(s.scene, "a PlanningScene file"))
    name = s.name or os.path.basename(request_file)
    problem = problem_from_moveit(_robot(s, request), scene, request, name=name)
    if not o.read_settings:
        return LoadedProblem(problem, PlanSettings())
    settings = request_settings(
        request,
        planner=o.planner,
        time_limit=o.time_limit,
        seed=o.seed,
        simplify=True if o.simplify is None else o.simplify,
        check_budget=o.check_budget,
        backend=o.backend,
        timed=o.timed,
    )
    scaling = JointLimitsSpec(
        velocity_scaling=_request_scaling(request.max_velocity_scaling_factor, "max_velocity"),
        acceleration_scaling=_request_scaling(
            request.max_acceleration_scaling_factor, "max_acceleration"
        ),
        source=request_file,
    )
    return LoadedProblem(problem, settings, scaling=scaling)


def _moveit_scene_accepts(s: ProblemInput) -> bool:
    return bool(s.scene and not s.request and (s.urdf or s.mbm_root or s.robot))


def _moveit_scene_read(s: ProblemInput, o: Overrides) -> LoadedProblem:
    """A scene without a request: its robot state is start and goal (to audit paths in)."""
    scene_file = _given(s.scene, "a PlanningScene file")
    scene = read_planning_scene(scene_file)
    robot = _robot(s)
    start = robot.space.neutral()
    if scene.joint_names:
        start = robot.space.configuration_from_names(
            scene.joint_names, scene.joint_positions, "scene robot_state", ignore_unknown=True
        )
    robot = robot_in_scene(robot, scene, None, start)
    name = s.name or os.path.basename(scene_file)
    problem = Problem(robot, scene.world, start, JointGoal(start), name=name)
    given = (
        ("planner", o.planner),
        ("seed", o.seed),
        ("time_limit", o.time_limit),
        ("check_budget", o.check_budget),
    )
    kwargs: dict[str, Any] = {k: v for k, v in given if v is not None}
    return LoadedProblem(problem, PlanSettings(**kwargs), has_goal=False)


register_format(ProblemFormat("scene", _native_accepts, _native_read, "SCENE (a native scene)"))
register_format(
    ProblemFormat(
        "moveit",
        _moveit_accepts,
        _moveit_read,
        "--urdf, --moveit-scene and --moveit-request (a MoveIt scene and request)",
    )
)
register_format(ProblemFormat("moveit-scene", _moveit_scene_accepts, _moveit_scene_read))


__all__ = [
    "FORMATS",
    "LoadedProblem",
    "Overrides",
    "ProblemFormat",
    "ProblemInput",
    "problem_format",
    "read_problem",
    "register_format",
]
