"""example-robot-data's robots by name: where their URDF, SRDF and meshes are installed."""

from __future__ import annotations

import importlib.metadata
import os
from dataclasses import dataclass

from planner.errors import RobotNotFound


@dataclass(frozen=True)
class RobotSource:
    """Where a robot's files are: URDF, optional SRDF, folders for `package://` URIs."""

    urdf: str
    srdf: str | None = None
    package_dirs: tuple[str, ...] = ()
    default_group: str | None = None
    default_joints: tuple[str, ...] = ()


def erd_share_dir() -> str:
    """The `share` folder of the installed example-robot-data package."""
    dist = importlib.metadata.distribution("example-robot-data")
    return str(dist.locate_file("cmeel.prefix/share"))


# example-robot-data's arms, by name: (urdf, srdf, default SRDF group, default joints).
_ERD_ROBOTS: dict[str, tuple[str, str | None, str | None, tuple[str, ...]]] = {
    "panda": ("panda_description/urdf/panda.urdf", "panda_description/srdf/panda.srdf", "arm", ()),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "xarm_description/srdf/xarm7.srdf", "xarm7", ()),
    "kinova": (
        "kinova_description/robots/kinova.urdf",
        "kinova_description/srdf/kinova.srdf",
        "end_effector",
        (),
    ),
    "ur5": (
        "ur_description/urdf/ur5_robot.urdf",
        "ur_description/srdf/ur5.srdf",
        None,
        (),
    ),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", None, None, ()),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", None, None, ()),
    "z1": ("z1_description/urdf/z1.urdf", "z1_description/srdf/z1.srdf", None, ()),
    "pr2": (
        "pr2_description/urdf/pr2.urdf",
        "pr2_description/srdf/pr2.srdf",
        "right_arm",
        (),
    ),
    "tiago": (
        "tiago_description/robots/tiago.urdf",
        None,
        None,
        ("torso_lift_joint",) + tuple(f"arm_{i}_joint" for i in range(1, 8)),
    ),
    "baxter": (
        "baxter_description/urdf/baxter.urdf",
        "baxter_description/srdf/baxter_manipulation.srdf",
        None,
        tuple(f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")),
    ),
}


def erd_robot_names() -> list[str]:
    """Names of the example-robot-data robots this library knows by name."""
    return sorted(_ERD_ROBOTS)


def erd_robot(name: str) -> RobotSource:
    """Files of an example-robot-data robot known by name (`panda`, `xarm7`, `kinova`, ...)."""
    if name not in _ERD_ROBOTS:
        raise RobotNotFound(name, _ERD_ROBOTS)
    share = erd_share_dir()
    robots = os.path.join(share, "example-robot-data", "robots")
    urdf, srdf, group, joints = _ERD_ROBOTS[name]
    return RobotSource(
        urdf=os.path.join(robots, urdf),
        srdf=os.path.join(robots, srdf) if srdf else None,
        package_dirs=(share,),
        default_group=group,
        default_joints=joints,
    )


__all__ = ["RobotSource", "erd_robot", "erd_robot_names", "erd_share_dir"]
