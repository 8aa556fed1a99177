"""The planner registry: OMPL geometric planners by name, each with typed settings.

Every settings field left at `None` keeps OMPL's default. Ranges are in the planning
space's units ([rad] for revolute joints, L2 norm over the joint vector).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from typing import Any

import ompl.geometric as og

from planner.errors import InvalidValue, PlannerNotFound, UnknownKey


@dataclass(frozen=True)
class PlannerSettings:
    """Base of every planner's settings."""

    def apply(self, planner: Any) -> None:
        """Call the OMPL setter of every field that is set (`range` -> `setRange`)."""
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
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
class RRTConnectSettings(PlannerSettings):
    """RRT-Connect.

    `plan()` without planner settings scales the range to the robot: the range whose
    expected point motion (`motion.expected_point_motion`) is `POINT_MOTION_RANGE`,
    1.5 rad for the Panda. 1.5 rad was the fastest of 1.0 / 1.5 / 2.0 / OMPL's default
    (0.2 x the space extent) on the MBM Panda problems; the MBM Fetch (larger reach)
    planned about 2x faster at 1.0-1.25 rad than at 1.5 (docs/benchmarks.md).
    """

    range: float | None = 1.5  # longest motion added to a tree [rad]; None: OMPL's default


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


@dataclass(frozen=True)
class PlannerSpec:
    """A registry entry: the OMPL class, its settings type, and what it promises."""

    name: str
    allocate: Callable[[Any], Any]
    settings_type: type[PlannerSettings]
    optimizing: bool  # asymptotically optimal: uses the whole time limit
    multi_query: bool = False
    informed: bool = False  # informed sampling: OMPL supports it in real-vector spaces only


_SPECS = [
    PlannerSpec("RRT", og.RRT, RRTSettings, False),
    PlannerSpec("RRTConnect", og.RRTConnect, RRTConnectSettings, False),
    PlannerSpec("RRTstar", og.RRTstar, RRTstarSettings, True),
    PlannerSpec("AORRTC", og.AORRTC, TreeSettings, True, informed=True),
    PlannerSpec("InformedRRTstar", og.InformedRRTstar, RRTstarSettings, True, informed=True),
    PlannerSpec("SORRTstar", og.SORRTstar, RRTstarSettings, True, informed=True),
    PlannerSpec("BITstar", og.BITstar, BITstarSettings, True, informed=True),
    PlannerSpec("PRM", og.PRM, PRMSettings, False, multi_query=True),
    PlannerSpec("PRMstar", og.PRMstar, PRMSettings, True, multi_query=True),
    PlannerSpec("FMT", og.FMT, FMTSettings, False),
    PlannerSpec("BFMT", og.BFMT, FMTSettings, False),
    PlannerSpec("KPIECE1", og.KPIECE1, KPIECE1Settings, False),
    PlannerSpec("BKPIECE1", og.BKPIECE1, KPIECESettings, False),
    PlannerSpec("LBKPIECE1", og.LBKPIECE1, KPIECESettings, False),
]

PLANNERS: dict[str, PlannerSpec] = {s.name: s for s in _SPECS}


def planner_spec(name: str) -> PlannerSpec:
    """The registry entry of a planner; raise `PlannerNotFound` listing the known names."""
    if name not in PLANNERS:
        raise PlannerNotFound(name, PLANNERS)
    return PLANNERS[name]


def settings_from_mapping(name: str, values: Mapping[str, Any] | None) -> PlannerSettings:
    """Typed settings of planner `name` from a plain mapping (a scene file's `settings:`)."""
    spec = planner_spec(name)
    values = dict(values or {})
    known = {f.name: f for f in fields(spec.settings_type)}
    for k in values:
        if k not in known:
            raise UnknownKey(k, f"settings of planner {name}", known)
    for k, v in values.items():
        if isinstance(v, bool) or not isinstance(v, int | float):
            if not isinstance(v, bool):
                raise InvalidValue(f"planner {name} setting '{k}'", f"expected a number, got {v!r}")
    return spec.settings_type(**values)


def allocate(name: str, si: Any, settings: PlannerSettings | None = None) -> Any:
    """An OMPL planner of that name on space information `si`, with settings applied."""
    spec = planner_spec(name)
    planner = spec.allocate(si)
    settings = settings or spec.settings_type()
    if not isinstance(settings, spec.settings_type):
        raise InvalidValue(
            f"planner {name}",
            f"settings must be {spec.settings_type.__name__}, got {type(settings).__name__}",
        )
    settings.apply(planner)
    return planner
