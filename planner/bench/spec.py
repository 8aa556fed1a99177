"""The experiment spec: problem sources x planner configurations x seeds, read from YAML.

See `docs/bench-spec.md`. Every mapping is checked against its known keys; paths are
relative to the spec file's folder.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

from planner.collision import backend as collision_backend
from planner.errors import InvalidValue, MissingKey
from planner.io.yamlio import check_keys as _check_keys
from planner.io.yamlio import integer, load_document, positive, text
from planner.planning import MotionCheckSettings, PlanSettings
from planner.planning.planners import PlannerSettings, planner_spec, settings_from_mapping
from planner.planning.settings import MAX_SEED, checked_time_limit

SPEC_KEYS = {
    "name",
    "description",
    "problems",
    "planners",
    "seeds",
    "repeats",
    "seed",
    "time_limit",
    "simplify",
    "simplify_time",
    "check_budget",
    "goal",
    "motion",
    "recheck",
    "clearance",
    "grace",
}
SOURCE_KEYS = {"moveit", "scenes", "name", "limit", "indices", "robot"}
ROBOT_KEYS = {"urdf", "srdf", "package_dirs", "group"}
PLANNER_KEYS = {"planner", "label", "settings", "time_limit"}
RECHECK_KEYS = {"step", "backend"}
MOTION_KEYS = {f.name for f in fields(MotionCheckSettings)}
GOAL_KINDS = ("joint", "pose")
MAX_REPEATS = 100_000  # seeds per run of the grid


@dataclass(frozen=True)
class RobotRef:
    """A robot for MoveIt problems outside the MotionBenchMaker layout (absolute paths)."""

    urdf: str
    srdf: str | None = None
    package_dirs: tuple[str, ...] = ()
    group: str | None = None  # default: each request's group_name


@dataclass(frozen=True)
class ProblemSource:
    """One entry of `problems:`: folders of MoveIt scene/request pairs, or native scene files."""

    kind: str  # "moveit" or "scenes"
    patterns: tuple[str, ...]  # absolute paths or globs
    name: str | None = None  # problem-set name (default: folder name, or "scenes")
    limit: int | None = None  # first N problems of each folder
    indices: tuple[int, ...] | None = None  # problem numbers of each folder
    robot: RobotRef | None = None  # default: the MBM layout (<root>/*.urdf, <root>/problems/*)


@dataclass(frozen=True)
class PlannerConfig:
    """One planner configuration; `label` names it in the database and the report."""

    label: str
    planner: str
    settings: PlannerSettings
    time_limit: float  # [s]

    def settings_text(self, spec: ExperimentSpec) -> str:
        """`plannerConfigs.settings` in OMPL's format: `name = value` lines, each closed by `;`."""
        values: dict[str, Any] = {
            f.name: getattr(self.settings, f.name) for f in fields(self.settings)
        }
        values.update(
            time_limit=self.time_limit,
            simplify=spec.simplify,
            simplify_time=spec.simplify_time,
            check_budget=spec.check_budget,
            goal=spec.goal,
        )
        for f in fields(spec.motion):
            values[f"motion.{f.name}"] = getattr(spec.motion, f.name)
        return "".join(f"{k} = {v}\n;" for k, v in sorted(values.items()))


@dataclass(frozen=True)
class RecheckSettings:
    """The independent re-check of every returned path (`planner.planning.verify.recheck_path`)."""

    enabled: bool = True
    step: float = 0.005  # [rad] L2 joint-space step
    backend: str = "python-fcl"


@dataclass(frozen=True)
class ExperimentSpec:
    """A parsed spec: what to plan, with what, how often."""

    name: str
    path: str  # the spec file
    sources: tuple[ProblemSource, ...]
    planners: tuple[PlannerConfig, ...]
    seeds: tuple[int, ...]
    time_limit: float = 10.0  # [s] per run, unless a planner overrides it
    simplify: bool = True
    simplify_time: float = 1.0  # [s]
    check_budget: int | None = None  # collision checks per run (None: the time limit only)
    goal: str = "joint"  # "joint" or "pose"
    motion: MotionCheckSettings = MotionCheckSettings()
    recheck: RecheckSettings = RecheckSettings()
    clearance: bool = False  # measure path clearance (distance queries: costs about a plan)
    grace: float = 10.0  # [s] past time_limit + simplify_time before a run is killed
    fingerprint: str = ""  # sha256 of the spec's canonical JSON: resume needs the same spec
    description: str = ""

    def plan_settings(self, config: PlannerConfig, seed: int) -> PlanSettings:
        """The `plan()` settings of one run."""
        return PlanSettings(
            planner=config.planner,
            time_limit=config.time_limit,
            seed=seed,
            simplify=self.simplify,
            simplify_time=self.simplify_time,
            check_budget=self.check_budget,
            planner_settings=config.settings,
            motion=self.motion,
        )

    def hard_limit(self, config: PlannerConfig) -> float:
        """[s] wall time after which a run is killed and recorded as failed."""
        return config.time_limit + (self.simplify_time if self.simplify else 0.0) + self.grace


def load_spec(path: str | os.PathLike) -> ExperimentSpec:
    """Read an experiment spec file (see `docs/bench-spec.md`)."""
    return load_document(path, spec_from_mapping)


def spec_from_mapping(d: Mapping[str, Any], path: str) -> ExperimentSpec:
    """An `ExperimentSpec` from a spec file's mapping; `path` locates relative paths."""
    _check_keys(d, SPEC_KEYS, "spec")
    base = os.path.dirname(os.path.abspath(path))
    for k in ("problems", "planners"):
        if k not in d:
            raise MissingKey(k, "spec")
    time_limit = checked_time_limit(d.get("time_limit", 10.0), "time_limit")
    simplify = _bool(d.get("simplify", True), "simplify")
    goal = d.get("goal", "joint")
    if goal not in GOAL_KINDS:
        raise InvalidValue("goal", f"expected one of {', '.join(GOAL_KINDS)}, got {goal!r}")
    sources = _list(d["problems"], "problems")
    planners = _list(d["planners"], "planners")
    return ExperimentSpec(
        name=str(d.get("name") or os.path.splitext(os.path.basename(path))[0]),
        path=os.path.abspath(path),
        sources=tuple(_source(s, i, base) for i, s in enumerate(sources)),
        planners=_planners(planners, time_limit),
        seeds=_seeds(d),
        time_limit=time_limit,
        simplify=simplify,
        simplify_time=positive(d.get("simplify_time", 1.0), "simplify_time"),
        check_budget=None
        if d.get("check_budget") is None
        else integer(d["check_budget"], "check_budget", minimum=1),
        goal=goal,
        motion=_motion(d.get("motion")),
        recheck=_recheck(d.get("recheck", True)),
        clearance=_bool(d.get("clearance", False), "clearance"),
        grace=positive(d.get("grace", 10.0), "grace"),
        fingerprint=hashlib.sha256(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest(),
        description=text(d.get("description") or "", "description"),
    )


def _list(v: Any, where: str) -> list[Any]:
    if not isinstance(v, list) or not v:
        raise InvalidValue(where, f"expected a non-empty list, got {v!r}")
    return v


def _bool(v: Any, where: str) -> bool:
    if not isinstance(v, bool):
        raise InvalidValue(where, f"expected true or false, got {v!r}")
    return v


def _resolve(p: Any, base: str, where: str) -> str:
    if not isinstance(p, str) or not p:
        raise InvalidValue(where, f"expected a path, got {p!r}")
    p = os.path.expanduser(p)
    return p if os.path.isabs(p) else os.path.normpath(os.path.join(base, p))


def _source(s: Any, i: int, base: str) -> ProblemSource:
    where = f"problems[{i}]"
    _check_keys(s, SOURCE_KEYS, where)
    kinds = [k for k in ("moveit", "scenes") if k in s]
    if len(kinds) != 1:
        raise InvalidValue(
            where,
            "needs exactly one of `moveit` (folders of scene/request pairs) "
            "or `scenes` (native scene files)",
        )
    kind = kinds[0]
    raw = s[kind]
    patterns = raw if isinstance(raw, list) else [raw]
    if not patterns:
        raise InvalidValue(f"{where}.{kind}", "expected a path, a glob or a list of them")
    resolved = tuple(_resolve(p, base, f"{where}.{kind}") for p in patterns)
    limit = integer(s["limit"], f"{where}.limit", minimum=1) if "limit" in s else None
    indices = None
    if "indices" in s:
        if kind != "moveit":
            raise InvalidValue(f"{where}.indices", "only for `moveit` sources")
        idx = s["indices"]
        if not isinstance(idx, list) or not idx:
            raise InvalidValue(
                f"{where}.indices", f"expected a list of problem numbers, got {idx!r}"
            )
        indices = tuple(integer(v, f"{where}.indices", minimum=0) for v in idx)
    robot = None
    if "robot" in s:
        if kind != "moveit":
            raise InvalidValue(
                f"{where}.robot", "only for `moveit` sources (native scenes name their robot)"
            )
        r = s["robot"]
        _check_keys(r, ROBOT_KEYS, f"{where}.robot")
        if "urdf" not in r:
            raise MissingKey("urdf", f"{where}.robot")
        pkgs = r.get("package_dirs") or []
        if not isinstance(pkgs, list):
            raise InvalidValue(
                f"{where}.robot.package_dirs", f"expected a list of folders, got {pkgs!r}"
            )
        robot = RobotRef(
            urdf=_resolve(r["urdf"], base, f"{where}.robot.urdf"),
            srdf=_resolve(r["srdf"], base, f"{where}.robot.srdf") if r.get("srdf") else None,
            package_dirs=tuple(_resolve(p, base, f"{where}.robot.package_dirs") for p in pkgs),
            group=str(r["group"]) if r.get("group") else None,
        )
    name = s.get("name")
    if name is not None and (not isinstance(name, str) or not name or "/" in name):
        raise InvalidValue(f"{where}.name", f"expected a name without '/', got {name!r}")
    return ProblemSource(kind, resolved, name, limit, indices, robot)


def _planners(entries: list[Any], time_limit: float) -> tuple[PlannerConfig, ...]:
    configs: list[PlannerConfig] = []
    for i, p in enumerate(entries):
        where = f"planners[{i}]"
        if isinstance(p, str):
            p = {"planner": p}
        _check_keys(p, PLANNER_KEYS, where)
        if "planner" not in p:
            raise MissingKey("planner", where)
        name = str(p["planner"])
        planner_spec(name)  # PlannerNotFound lists the known names
        values = p.get("settings") or {}
        if not isinstance(values, Mapping):
            raise InvalidValue(f"{where}.settings", f"expected a mapping, got {values!r}")
        settings = settings_from_mapping(name, values)
        label = p.get("label")
        if label is None:
            label = name + (
                "(" + ", ".join(f"{k}={v}" for k, v in sorted(values.items())) + ")"
                if values
                else ""
            )
        if not isinstance(label, str) or not label.strip():
            raise InvalidValue(f"{where}.label", f"expected a non-empty name, got {label!r}")
        tl = (
            checked_time_limit(p["time_limit"], f"{where}.time_limit")
            if "time_limit" in p
            else time_limit
        )
        configs.append(PlannerConfig(label, name, settings, tl))
    labels = [c.label for c in configs]
    for label in labels:
        if labels.count(label) > 1:
            raise InvalidValue(
                "planners",
                f"two configurations are labelled '{label}': give each a "
                "distinct `label` (or distinct settings)",
            )
    return tuple(configs)


def _seeds(d: Mapping[str, Any]) -> tuple[int, ...]:
    if "seeds" in d and ("repeats" in d or "seed" in d):
        raise InvalidValue(
            "seeds", "give either `seeds` or `repeats` (with an optional first `seed`)"
        )
    if "seeds" in d:
        seeds = _list(d["seeds"], "seeds")
        out = tuple(integer(s, "seeds", minimum=0, maximum=MAX_SEED) for s in seeds)
        if len(set(out)) != len(out):
            raise InvalidValue("seeds", f"repeated seed in {list(out)}")
        return out
    first = integer(d.get("seed", 0), "seed", minimum=0, maximum=MAX_SEED)
    n = integer(d.get("repeats", 1), "repeats", minimum=1, maximum=MAX_REPEATS)
    if first + n - 1 > MAX_SEED:
        raise InvalidValue("seed", f"seed + repeats - 1 must be at most 2**63 - 1 = {MAX_SEED}")
    return tuple(range(first, first + n))


def _motion(v: Any) -> MotionCheckSettings:
    if v is None:
        return MotionCheckSettings()
    _check_keys(v, MOTION_KEYS, "motion")
    collision_backend(v.get("backend", "coal"))  # BackendNotFound lists the known names
    return MotionCheckSettings(**dict(v))


def _recheck(v: Any) -> RecheckSettings:
    if isinstance(v, bool):
        return RecheckSettings(enabled=v)
    _check_keys(v, RECHECK_KEYS, "recheck")
    name = v.get("backend", "python-fcl")
    collision_backend(name)  # BackendNotFound lists the known names
    return RecheckSettings(True, positive(v.get("step", 0.005), "recheck.step"), name)
