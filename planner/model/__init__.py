"""Robot models (URDF/SRDF or DH tables, reduced to a planning group), configuration spaces."""

from planner.model.configuration_space import ConfigurationSpace, Joint
from planner.model.dh import DhRow, DhTable, dh_forward_kinematics, robot_from_dh
from planner.model.erd import RobotSource, erd_robot, erd_robot_names
from planner.model.robot import Robot

__all__ = [
    "ConfigurationSpace",
    "DhRow",
    "DhTable",
    "Joint",
    "Robot",
    "RobotSource",
    "dh_forward_kinematics",
    "erd_robot",
    "erd_robot_names",
    "robot_from_dh",
]
