"""Kinematics: FK and Jacobians, IK, null-space motion, IK families."""

from planner.kinematics.families import FamilySampler, FamilySettings, IkFamily, ik_families
from planner.kinematics.ik import METHODS, IkResult, IkSettings, IkSolver, solve_ik
from planner.kinematics.jacobian import (
    finite_difference_jacobian,
    geometric_jacobian,
    manipulability,
)
from planner.kinematics.kinematics import Kinematics
from planner.kinematics.linalg import damped_least_squares, newton_correction, pseudo_inverse

__all__ = [
    "METHODS",
    "FamilySampler",
    "FamilySettings",
    "IkFamily",
    "IkResult",
    "IkSettings",
    "IkSolver",
    "Kinematics",
    "damped_least_squares",
    "finite_difference_jacobian",
    "geometric_jacobian",
    "ik_families",
    "manipulability",
    "newton_correction",
    "pseudo_inverse",
    "solve_ik",
]
