"""Joint velocity, acceleration and jerk limits for time parameterisation, with MoveIt's scaling.

Where each limit comes from (MoveIt's rules, `docs/trajectories.md`):

- velocity: the URDF (`<limit velocity=...>`, read by Pinocchio into `model.velocityLimit`),
  unless a joint-limits entry overrides it (`has_velocity_limits: true`);
- acceleration and jerk: a MoveIt `joint_limits.yaml` or the scene's `limits:` block
  (`has_acceleration_limits`, `max_acceleration`, `has_jerk_limits`, `max_jerk`);
- where none is known, a documented default (`DEFAULT_ACCELERATION_TIME`, ...) that is
  reported, so that the CLI can say so on stderr;
- `max_velocity_scaling_factor` and `max_acceleration_scaling_factor` (MoveIt's names)
  multiply the velocity and the acceleration limits (jerk scales with acceleration, as
  in MoveIt's Ruckig smoothing).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from planner.errors import InvalidValue, JointNotFound
from planner.model.robot import Robot

# Defaults where no limit is known, as times so that they scale with the joint's speed:
DEFAULT_VELOCITY = 1.0  # [rad/s] or [m/s]: a joint whose URDF gives no positive velocity
DEFAULT_ACCELERATION_TIME = 0.5  # [s]: a_max = v_max / 0.5 s (full speed in half a second)
DEFAULT_JERK_TIME = 0.05  # [s]: j_max = a_max / 0.05 s (full acceleration in 50 ms)


@dataclass(frozen=True)
class JointLimitEntry:
    """One joint's entry of a MoveIt `joint_limits.yaml`; None where the entry gives nothing."""

    max_velocity: float | None = None  # [rad/s] or [m/s]
    max_acceleration: float | None = None  # [rad/s^2] or [m/s^2]
    max_jerk: float | None = None  # [rad/s^3] or [m/s^3]

    def __post_init__(self):
        for name in ("max_velocity", "max_acceleration", "max_jerk"):
            check_limit(getattr(self, name), name)

    def merged(self, other: JointLimitEntry) -> JointLimitEntry:
        """The values of `other` where it gives them, else this entry's."""
        return JointLimitEntry(
            other.max_velocity if other.max_velocity is not None else self.max_velocity,
            other.max_acceleration if other.max_acceleration is not None else self.max_acceleration,
            other.max_jerk if other.max_jerk is not None else self.max_jerk,
        )


def check_limit(value: float | None, what: str) -> None:
    """Raise `InvalidValue` unless `value` is None or a positive finite number."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
        raise InvalidValue(what, f"expected a positive number, got {value!r}")
    if not (value > 0 and math.isfinite(value)):
        raise InvalidValue(what, f"must be positive and finite, got {value!r}")


def check_scaling(value: float | None, what: str) -> float:
    """A MoveIt scaling factor: in (0, 1]; None or 0 mean 'not given' (1.0), as in MoveIt."""
    if value is None or (not isinstance(value, bool) and value == 0):
        return 1.0
    if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
        raise InvalidValue(what, f"expected a number in (0, 1], got {value!r}")
    if not 0 < value <= 1:
        raise InvalidValue(what, f"must be in (0, 1] (0: not given), got {value!r}")
    return float(value)


@dataclass(frozen=True)
class JointLimitsSpec:
    """Limits asked for by a joint-limits file, a scene or a request, before the robot is known.

    `entries` name joints; `velocity_scaling` and `acceleration_scaling` are MoveIt's
    `max_velocity_scaling_factor` and `max_acceleration_scaling_factor` (None: not given).
    """

    entries: Mapping[str, JointLimitEntry] = field(default_factory=dict)
    velocity_scaling: float | None = None
    acceleration_scaling: float | None = None
    source: str = ""  # where the entries come from, for messages

    def merged(self, other: JointLimitsSpec) -> JointLimitsSpec:
        """`other`'s entries and scaling factors on top of these (other wins)."""
        entries = dict(self.entries)
        for name, e in other.entries.items():
            entries[name] = entries[name].merged(e) if name in entries else e
        return JointLimitsSpec(
            entries,
            other.velocity_scaling if other.velocity_scaling is not None else self.velocity_scaling,
            (
                other.acceleration_scaling
                if other.acceleration_scaling is not None
                else self.acceleration_scaling
            ),
            " + ".join(s for s in (self.source, other.source) if s),
        )


@dataclass(frozen=True)
class Limits:
    """Per-joint limits (dof,) in the robot's joint order, scaling applied; all positive."""

    joint_names: tuple[str, ...]
    velocity: np.ndarray  # (dof,) [rad/s] or [m/s]
    acceleration: np.ndarray  # (dof,) [rad/s^2] or [m/s^2]
    jerk: np.ndarray  # (dof,) [rad/s^3] or [m/s^3]
    defaulted_acceleration: tuple[str, ...] = ()  # joints whose acceleration is the default
    defaulted_jerk: tuple[str, ...] = ()
    defaulted_velocity: tuple[str, ...] = ()
    velocity_scaling: float = 1.0
    acceleration_scaling: float = 1.0

    def __post_init__(self):
        n = len(self.joint_names)
        for name in ("velocity", "acceleration", "jerk"):
            a = np.array(getattr(self, name), dtype=float).reshape(-1)
            if a.shape != (n,):
                raise InvalidValue(f"{name} limits", f"expected {n} values, got {a.size}")
            bad = ~(np.isfinite(a) & (a > 0))
            if bad.any():
                j = self.joint_names[int(np.flatnonzero(bad)[0])]
                raise InvalidValue(
                    f"{name} limit of joint '{j}'", f"must be positive and finite, got {a[bad][0]}"
                )
            a.flags.writeable = False
            object.__setattr__(self, name, a)

    @property
    def dof(self) -> int:
        """Number of joints."""
        return len(self.joint_names)

    def defaults_message(self) -> str:
        """One line naming the joints whose limits are defaults ('' if none)."""
        parts = []
        if self.defaulted_velocity:
            parts.append(
                f"no URDF velocity limit for {', '.join(self.defaulted_velocity)}: using "
                f"{DEFAULT_VELOCITY:g} rad/s"
            )
        if self.defaulted_acceleration:
            parts.append(
                f"no acceleration limit for {', '.join(self.defaulted_acceleration)}: using "
                f"max_velocity / {DEFAULT_ACCELERATION_TIME:g} s"
            )
        return "; ".join(parts)


def urdf_velocity_limits(robot: Robot) -> np.ndarray:
    """Velocity limits (dof,) of the planning joints from the model (the URDF's `velocity=`).

    Non-positive or non-finite values (a URDF without a velocity) come back as NaN.
    """
    model = robot.model
    out = np.full(robot.dof, np.nan)
    for i, name in enumerate(robot.joint_names):
        jm = model.joints[model.getJointId(name)]
        v = float(model.velocityLimit[jm.idx_v])
        if math.isfinite(v) and v > 0:
            out[i] = v
    return out


def robot_limits(robot: Robot, spec: JointLimitsSpec | None = None) -> Limits:
    """The limits of `robot`'s planning joints: URDF velocities, `spec`'s entries, defaults.

    Entries for joints the robot does not have raise `JointNotFound` (locked joints of
    the robot are accepted and ignored: a MoveIt file lists every joint).
    """
    spec = spec or JointLimitsSpec()
    index = {n: i for i, n in enumerate(robot.joint_names)}
    for name in spec.entries:
        if name not in index and name not in robot.locked and name not in robot.urdf.joints:
            raise JointNotFound(name, robot.joint_names)
    v = urdf_velocity_limits(robot)
    a = np.full(robot.dof, np.nan)
    j = np.full(robot.dof, np.nan)
    for name, e in spec.entries.items():
        if name not in index:
            continue
        i = index[name]
        v[i] = e.max_velocity if e.max_velocity is not None else v[i]
        a[i] = e.max_acceleration if e.max_acceleration is not None else a[i]
        j[i] = e.max_jerk if e.max_jerk is not None else j[i]
    names = robot.joint_names
    no_v, no_a, no_j = np.isnan(v), np.isnan(a), np.isnan(j)
    v = np.where(no_v, DEFAULT_VELOCITY, v)
    a = np.where(no_a, v / DEFAULT_ACCELERATION_TIME, a)
    j = np.where(no_j, a / DEFAULT_JERK_TIME, j)
    sv = check_scaling(spec.velocity_scaling, "max_velocity_scaling_factor")
    sa = check_scaling(spec.acceleration_scaling, "max_acceleration_scaling_factor")
    return Limits(
        tuple(names),
        v * sv,
        a * sa,
        j * sa,
        defaulted_acceleration=tuple(n for n, d in zip(names, no_a, strict=True) if d),
        defaulted_jerk=tuple(n for n, d in zip(names, no_j, strict=True) if d),
        defaulted_velocity=tuple(n for n, d in zip(names, no_v, strict=True) if d),
        velocity_scaling=sv,
        acceleration_scaling=sa,
    )


__all__ = [
    "DEFAULT_ACCELERATION_TIME",
    "DEFAULT_JERK_TIME",
    "DEFAULT_VELOCITY",
    "JointLimitEntry",
    "JointLimitsSpec",
    "Limits",
    "check_limit",
    "check_scaling",
    "robot_limits",
    "urdf_velocity_limits",
]
