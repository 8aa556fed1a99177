"""OMPL glue, in one place: spaces, callbacks, seeding, solve blocks, goal regions.

State conversion, callbacks that never raise, seeding and log level, OMPL's messages
collected and explained, the solve block
shared by every planner set-up, the sampled goal region and the constrained spaces.

Nothing outside this package touches an `ob.State`; everything else speaks numpy.
"""

from planner.planning.ompl.callbacks import Callbacks, MotionValidator, validity_function
from planner.planning.ompl.constrained import ConstrainedSetup, chart_radius
from planner.planning.ompl.goals import SampledGoalRegion
from planner.planning.ompl.joint import JointSpaceSetup, plan_segment
from planner.planning.ompl.messages import OmplLog, explain
from planner.planning.ompl.seed import ompl_log_level, seed_ompl
from planner.planning.ompl.setup import OmplSetup
from planner.planning.ompl.spaces import JointSpace, real_vector_space

__all__ = [
    "Callbacks",
    "ConstrainedSetup",
    "JointSpace",
    "JointSpaceSetup",
    "MotionValidator",
    "OmplLog",
    "OmplSetup",
    "SampledGoalRegion",
    "chart_radius",
    "explain",
    "ompl_log_level",
    "plan_segment",
    "real_vector_space",
    "seed_ompl",
    "validity_function",
]
