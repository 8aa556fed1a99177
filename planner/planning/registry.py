"""The planners this library knows, by name: one `register_planner` entry each.

Each entry says how the joint-space pipeline runs the planner (`joint_runners`), its
typed settings (`planners`), the OMPL class it plans with on constraint manifolds, and
what it promises (asymptotically optimal, multi-query, informed sampling). A planner of
the user's own is one more `register_planner(PlannerSpec(...))` call.
"""

from __future__ import annotations

import ompl.geometric as og

from planner.planning.joint_runners import CompiledRRTConnect, OmplRunner, rrt_connect_defaults
from planner.planning.planners import (
    PLANNERS,
    BITstarSettings,
    FMTSettings,
    KPIECE1Settings,
    KPIECESettings,
    PlannerSpec,
    PRMSettings,
    RRTConnectSettings,
    RRTSettings,
    RRTstarSettings,
    TreeSettings,
    register_planner,
)


def _ompl(name, ompl_class, settings_type, optimizing, **promises) -> PlannerSpec:
    return PlannerSpec(
        name, OmplRunner(ompl_class), settings_type, optimizing, ompl_class=ompl_class, **promises
    )


_ENTRIES = (
    _ompl("RRT", og.RRT, RRTSettings, False),
    PlannerSpec(
        "RRTConnect",
        CompiledRRTConnect(),
        RRTConnectSettings,
        False,
        ompl_class=og.RRTConnect,
        defaults=rrt_connect_defaults,
    ),
    _ompl("RRTstar", og.RRTstar, RRTstarSettings, True),
    _ompl("AORRTC", og.AORRTC, TreeSettings, True, informed=True),
    _ompl("InformedRRTstar", og.InformedRRTstar, RRTstarSettings, True, informed=True),
    _ompl("SORRTstar", og.SORRTstar, RRTstarSettings, True, informed=True),
    _ompl("BITstar", og.BITstar, BITstarSettings, True, informed=True, graph=False),
    _ompl("PRM", og.PRM, PRMSettings, False, multi_query=True),
    _ompl("PRMstar", og.PRMstar, PRMSettings, True, multi_query=True),
    _ompl("FMT", og.FMT, FMTSettings, False),
    _ompl("BFMT", og.BFMT, FMTSettings, False),
    _ompl("KPIECE1", og.KPIECE1, KPIECE1Settings, False),
    _ompl("BKPIECE1", og.BKPIECE1, KPIECESettings, False),
    _ompl("LBKPIECE1", og.LBKPIECE1, KPIECESettings, False),
)

for _spec in _ENTRIES:
    register_planner(_spec)

__all__ = ["PLANNERS", "register_planner"]
