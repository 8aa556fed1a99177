"""The planner registry: planners by name, each with its typed settings and its runner.

A `PlannerSpec` says how the joint-space pipeline solves with a planner (its `runner`:
OMPL's planner, or the compiled RRT-Connect next to the collision kernels), which OMPL
class plans on a constraint manifold (`ompl_class`), its settings type and its defaults
scaled to the robot. The entries are registered in `planner.planning.registry`: adding a
planner is one `register_planner` call there (or in the user's code).

Every OMPL settings field left at `None` keeps OMPL's default. Ranges are in the planning
space's units ([rad] for revolute joints, L2 norm over the joint vector).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace
from typing import Any, Protocol, get_args, get_type_hints

from planner.errors import InvalidValue, PlannerNotFound, UnknownKey

NOT_OMPL = {"ompl": False}  # metadata of a settings field that is not an OMPL setter


@dataclass(frozen=True)
class PlannerSettings:
    """Base of every planner's settings."""

    def apply(self, planner: Any) -> None:
        """Call the OMPL setter of every field that is set (`range` -> `setRange`)."""
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None or not f.metadata.get("ompl", True):
                continue
            setter = "set" + "".join(part.capitalize() for part in f.name.split("_"))
            getattr(planner, _SETTER_NAMES.get(f.name, setter))(value)


_SETTER_NAMES = {
    "k_nearest": "setKNearest",
    "use_k_nearest": "setUseKNearest",
    "num_samples": "setNumSamples",
    "nearest_k": "setNearestK",
    "cache_cc": "setCacheCC",
    "extended_fmt": "setExtendedFMT",
}


@dataclass(frozen=True)
class TreeSettings(PlannerSettings):
    """Tree planners with a step size (AORRTC)."""

    range: float | None = None  # longest motion added to a tree [rad]


@dataclass(frozen=True)
class Exploration:
    """How the compiled RRT-Connect (`planner.planning.rrt_connect`) departs from OMPL's.

    - `tree_ratio` > 0 balances the trees: the tree just extended is extended again while
      the other holds at least (1 + tree_ratio) times its states (VAMP's rule). A goal
      in a pocket (a hand between shelf boards) gets the attention it needs instead of
      the start tree growing by thousands of states around it: on the MBM Fetch, 66
      instead of 61 of the 67 valid problems, median 60 instead of 122 ms
      (docs/benchmarks.md). 0 alternates the trees, as OMPL's RRT-Connect does.
    - `direct`: the straight motion start -> goal is tried first.
    - `grow_connect`: the connect step grows the tree just extended along the straight
      line to the other tree's state nearest the new one (VAMP's), instead of the other
      tree towards the new state (OMPL's).
    """

    tree_ratio: float = 1.0
    direct: bool = False
    grow_connect: bool = False

    def __post_init__(self):
        r = self.tree_ratio
        if isinstance(r, bool) or not isinstance(r, int | float) or not 0 <= r < math.inf:
            raise InvalidValue(
                "exploration setting 'tree_ratio'", f"must be >= 0 and finite, got {r!r}"
            )
        for name in ("direct", "grow_connect"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidValue(
                    f"exploration setting '{name}'",
                    f"expected true or false, got {getattr(self, name)!r}",
                )


# OMPL's RRT-Connect: trees alternate, the other tree connects towards the new state
OMPL_EXPLORATION = Exploration(tree_ratio=0.0)


@dataclass(frozen=True)
class RRTConnectSettings(PlannerSettings):
    """RRT-Connect.

    `plan()` without planner settings scales the range to the robot: the range whose
    expected point motion (`planner.model.reach.expected_point_motion`) is
    `POINT_MOTION_RANGE`, 1.5 rad for the Panda. 1.5 rad was the fastest of 1.0 / 1.5 /
    2.0 / OMPL's default (0.2 x the space extent) on the MBM Panda problems; the MBM
    Fetch (larger reach) planned about 2x faster at 1.0-1.25 rad than at 1.5
    (docs/benchmarks.md).

    `compiled`: with a checker that has compiled decisions (the sphere hierarchy) it runs
    compiled next to the kernels (no Python call per motion, `rrt_connect`), to a joint
    goal or to a pose goal's sampled configurations; False: OMPL's RRT-Connect.
    `exploration`: the compiled planner's departures from OMPL's (`Exploration`).
    """

    range: float | None = 1.5  # longest motion added to a tree [rad]; None: OMPL's default
    compiled: bool = field(default=True, metadata=NOT_OMPL)
    exploration: Exploration = field(default_factory=Exploration, metadata=NOT_OMPL)

    def __post_init__(self):
        if not isinstance(self.compiled, bool):
            raise InvalidValue(
                "RRTConnect setting 'compiled'", f"expected true or false, got {self.compiled!r}"
            )
        if not isinstance(self.exploration, Exploration):
            raise InvalidValue(
                "RRTConnect setting 'exploration'",
                f"expected an Exploration, got {self.exploration!r}",
            )


POINT_MOTION_RANGE = 2.2  # [m] expected robot point motion of one RRT-Connect extension


@dataclass(frozen=True)
class RRTSettings(PlannerSettings):
    """RRT: step size and goal bias."""

    range: float | None = None  # [rad]
    goal_bias: float | None = None  # probability of sampling the goal, in [0, 1]


@dataclass(frozen=True)
class RRTstarSettings(PlannerSettings):
    """RRT* family (RRT*, Informed RRT*, SORRT*)."""

    range: float | None = None  # [rad]
    goal_bias: float | None = None
    rewire_factor: float | None = None
    k_nearest: bool | None = None  # k-nearest instead of radius rewiring
    delay_cc: bool | None = None  # delay collision checks until a neighbour is chosen
    tree_pruning: bool | None = None


@dataclass(frozen=True)
class BITstarSettings(PlannerSettings):
    """BIT*: batch size and rewiring."""

    samples_per_batch: int | None = None
    rewire_factor: float | None = None
    use_k_nearest: bool | None = None
    pruning: bool | None = None
    stop_on_soln_improvement: bool | None = None


@dataclass(frozen=True)
class PRMSettings(PlannerSettings):
    """PRM and PRM*: roadmap connection."""

    max_nearest_neighbors: int | None = None  # PRM only; PRM* chooses k itself

    def apply(self, planner: Any) -> None:
        """PRM* ignores the neighbour count (it is set by the asymptotic rule)."""
        if self.max_nearest_neighbors is not None:
            planner.setMaxNearestNeighbors(self.max_nearest_neighbors)


@dataclass(frozen=True)
class KPIECESettings(PlannerSettings):
    """KPIECE family (KPIECE1, BKPIECE1, LBKPIECE1)."""

    range: float | None = None  # [rad]
    border_fraction: float | None = None
    min_valid_path_fraction: float | None = None


@dataclass(frozen=True)
class KPIECE1Settings(KPIECESettings):
    """KPIECE1 adds a goal bias."""

    goal_bias: float | None = None


@dataclass(frozen=True)
class FMTSettings(PlannerSettings):
    """FMT* and BFMT*: number of samples and neighbourhood."""

    num_samples: int | None = None
    radius_multiplier: float | None = None
    nearest_k: bool | None = None
    cache_cc: bool | None = None
    heuristics: bool | None = None
    extended_fmt: bool | None = None


class JointSpaceRunner(Protocol):
    """How the joint-space pipeline solves with a planner (`planner.planning.joint_runners`).

    `solve(job)` returns the raw path (N, dof) from the start to a goal, or None;
    `certify(job, raw)` returns (the path with every segment certified or re-planned, or
    None; the number of segments re-planned).
    """

    def solve(self, job: Any) -> Any:
        """The raw path of the job's problem, or None."""
        ...

    def certify(self, job: Any, raw: Any) -> tuple[Any, int]:
        """(the certified path or None, segments re-planned)."""
        ...


@dataclass(frozen=True)
class PlannerSpec:
    """A registry entry: how a planner runs, its settings type, and what it promises."""

    name: str
    runner: JointSpaceRunner
    settings_type: type[PlannerSettings]
    optimizing: bool  # asymptotically optimal: uses the whole time limit
    multi_query: bool = False
    informed: bool = False  # informed sampling: OMPL supports it in real-vector spaces only
    ompl_class: Callable[[Any], Any] | None = None  # OMPL's planner (constraint manifolds)
    # settings for a robot when the request gives none (e.g. a range scaled to its reach)
    defaults: Callable[[Any], PlannerSettings] | None = None
    # its graph can be read after a solve (BIT*'s `getPlannerData` keeps a reference inside
    # OMPL that nothing releases: a leak nanobind reports at exit, reproduced with BIT*
    # alone on a 2-D space)
    graph: bool = True

    def settings_for(self, robot: Any, given: PlannerSettings | None) -> PlannerSettings:
        """The request's settings, else the defaults for `robot`, else the type's."""
        if given is not None:
            return given
        return self.defaults(robot) if self.defaults is not None else self.settings_type()

    def manifold_settings(self, given: PlannerSettings | None) -> PlannerSettings:
        """Settings on a constraint manifold: the request's, else with OMPL's range.

        On the manifold a long extension costs little more than a short one
        (interpolation walks to the sample anyway): 1.5 rad was slower than 3
        (scripts/bench_constrained.py).
        """
        if given is not None:
            return given
        settings = self.settings_type()
        if "range" in {f.name for f in fields(settings)}:
            settings = replace(settings, **{"range": None})  # a field of some settings types only
        return settings


PLANNERS: dict[str, PlannerSpec] = {}


def register_planner(spec: PlannerSpec) -> PlannerSpec:
    """Add a planner to the registry (its name must be new)."""
    if spec.name in PLANNERS:
        raise InvalidValue("planner registry", f"'{spec.name}' is registered already")
    PLANNERS[spec.name] = spec
    return spec


def planner_spec(name: str) -> PlannerSpec:
    """The registry entry of a planner; raise `PlannerNotFound` listing the known names."""
    if name not in PLANNERS:
        raise PlannerNotFound(name, PLANNERS)
    return PLANNERS[name]


def _setting(name: str, key: str, value: Any, kind: Any) -> Any:
    """A scene file's value for settings field `key` of type `kind`, checked."""
    where = f"planner {name} setting '{key}'"
    kinds = get_args(kind) or (kind,)
    if Exploration in kinds:
        if not isinstance(value, Mapping):
            raise InvalidValue(
                where, f"expected a mapping (tree_ratio, direct, grow_connect), got {value!r}"
            )
        known = {f.name for f in fields(Exploration)}
        for k in value:
            if k not in known:
                raise UnknownKey(k, where, known)
        return Exploration(**value)
    if bool in kinds:
        if not isinstance(value, bool):
            raise InvalidValue(where, f"expected true or false, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidValue(where, f"expected a number, got {value!r}")
    return value


def settings_from_mapping(name: str, values: Mapping[str, Any] | None) -> PlannerSettings:
    """Typed settings of planner `name` from a plain mapping (a scene file's `settings:`)."""
    spec = planner_spec(name)
    values = dict(values or {})
    hints = get_type_hints(spec.settings_type)
    known = {f.name for f in fields(spec.settings_type)}
    for k in values:
        if k not in known:
            raise UnknownKey(k, f"settings of planner {name}", known)
    typed = {k: _setting(name, k, v, hints[k]) for k, v in values.items()}
    return spec.settings_type(**typed)


def allocate(name: str, si: Any, settings: PlannerSettings | None = None) -> Any:
    """OMPL's planner of that name on space information `si`, with settings applied."""
    spec = planner_spec(name)
    if spec.ompl_class is None:
        raise InvalidValue(f"planner {name}", "is not an OMPL planner (it has no OMPL class)")
    planner = spec.ompl_class(si)
    settings = settings or spec.settings_type()
    if not isinstance(settings, spec.settings_type):
        raise InvalidValue(
            f"planner {name}",
            f"settings must be {spec.settings_type.__name__}, got {type(settings).__name__}",
        )
    settings.apply(planner)
    return planner
