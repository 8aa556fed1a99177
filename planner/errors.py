"""One exception root for the library; subclasses carry the data that names the problem."""

from __future__ import annotations

import reprlib
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

QUOTE_LIMIT = 200  # [characters] of a value quoted in a message


class _BoundedRepr(reprlib.Repr):
    """`reprlib.Repr` that prints numpy scalars as Python numbers and never builds a huge text.

    Work and length are bounded by the limits below, whatever the value holds: a nested
    alias expansion, a 1 MB string or an integer of 10,000 digits.
    """

    def __init__(self, limit: int):
        super().__init__()
        self.maxstring = self.maxother = limit
        self.maxlong = 40
        self.maxlevel = 3
        self.maxlist = self.maxtuple = self.maxset = self.maxfrozenset = 8
        self.maxdict = 6

    def repr1(self, x: Any, level: int) -> str:
        if isinstance(x, np.generic):
            x = x.item()
        elif isinstance(x, np.ndarray):
            if x.size > 64:
                return f"<array of shape {x.shape}>"
            x = x.tolist()
        if isinstance(x, int) and not isinstance(x, bool) and x.bit_length() > 128:
            return f"<integer of about {int(x.bit_length() * 0.30103) + 1} digits>"
        return super().repr1(x, level)


_REPR = _BoundedRepr(QUOTE_LIMIT)


def quote(value: Any, limit: int = QUOTE_LIMIT) -> str:
    """`repr(value)` for a message, cut to about `limit` characters (numpy scalars as numbers).

    Every message that quotes user input goes through here, so a huge or deeply nested
    value can neither flood the terminal nor take long to print.
    """
    return clip(_REPR.repr(value), limit)


def clip(text: object, limit: int = QUOTE_LIMIT) -> str:
    """`text` on one line, cut to `limit` characters with a note of how much was left out."""
    text = str(text)
    if "\n" in text or "\r" in text:
        text = " ".join(text.split())
    if len(text) <= limit:
        return text
    return f"{text[: limit - 20]}... ({len(text)} characters)"


class PlannerError(Exception):
    """Root of every error this library raises on purpose."""


class PlannerWarning(UserWarning):
    """Input that was accepted after a documented fix (a clamp, an ignored name): say so."""


def warn(message: str) -> None:
    """Emit a `PlannerWarning` (the CLI prints each as one line on stderr)."""
    warnings.warn(message, PlannerWarning, stacklevel=3)


class InputError(PlannerError):
    """The user's input is wrong (file, key, name, value): the CLI exits with code 2."""


def _names(known: Iterable[str], limit: int = 40) -> str:
    known = sorted(known)
    shown = ", ".join(clip(k, 60) for k in known[:limit])
    return shown + (f", ... ({len(known)} in all)" if len(known) > limit else "")


class SceneFileError(InputError):
    """A scene, request or spec file cannot be read or parsed."""

    def __init__(self, path: str, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class DuplicateKey(SceneFileError):
    """A YAML mapping gives the same key twice (YAML would keep the last one silently)."""

    def __init__(self, path: str, key: str, line: int, first_line: int):
        self.key = key
        self.line = line  # 1-based
        self.first_line = first_line
        super().__init__(
            path, f"key '{clip(key)}' given twice (lines {first_line} and {line}): keep one"
        )


class OutputPathError(InputError):
    """An output path (`--json`, `--html`, `--out`, ...) cannot be written: said before any work."""

    def __init__(self, option: str, path: str, reason: str):
        self.option = option
        self.path = path
        self.reason = reason
        super().__init__(f"{option} {clip(path)}: {reason}")


class UnknownKey(InputError):
    """A mapping holds a key this library does not know."""

    def __init__(self, key: str, where: str, known: Iterable[str]):
        self.key = key
        self.where = where
        self.known = sorted(known)
        super().__init__(f"unknown key '{clip(key)}' in {where}; known keys: {_names(self.known)}")


class MissingKey(InputError):
    """A mapping lacks a key that is required."""

    def __init__(self, key: str, where: str):
        self.key = key
        self.where = where
        super().__init__(f"missing key '{key}' in {where}")


class InvalidValue(InputError):
    """A value has the wrong type, shape or range."""

    def __init__(self, where: str, reason: str):
        self.where = where
        self.reason = reason
        super().__init__(f"{where}: {reason}")


class UnknownName(InputError):
    """A name (robot, joint, link, frame, group, planner, ...) is not known."""

    kind = "name"
    none_known = "nothing to choose from"

    def __init__(self, name: str, known: Iterable[str]):
        self.name = name
        self.known = sorted(known)
        listed = _names(self.known) if self.known else f"(none: {self.none_known})"
        super().__init__(f"unknown {self.kind} '{clip(name)}'; known: {listed}")


class RobotNotFound(UnknownName):
    """No robot of that name in example-robot-data's registry."""

    kind = "robot"


class JointNotFound(UnknownName):
    """No joint of that name in the robot model."""

    kind = "joint"


class FrameNotFound(UnknownName):
    """No frame (link) of that name in the robot model."""

    kind = "frame"


class GroupNotFound(UnknownName):
    """No planning group of that name in the SRDF."""

    kind = "group"
    none_known = "planning groups come from an SRDF; none was given, or it defines no group"


class PlannerNotFound(UnknownName):
    """No planner of that name in the registry."""

    kind = "planner"


class BackendNotFound(UnknownName):
    """No collision backend of that name."""

    kind = "collision backend"


class GoalUnreachable(InputError):
    """A pose goal lies outside the arm's workspace."""

    def __init__(self, frame: str, distance: float, reach: float):
        self.frame = frame
        self.distance = distance  # [m] beyond the reach
        self.reach = reach  # [m]
        super().__init__(
            f"pose goal for '{frame}' is outside the workspace: {distance:.3f} m beyond the "
            f"arm's reach of {reach:.3f} m from its first joint"
        )


class PlannerFailure(PlannerError):
    """OMPL refused or failed to run the planner (its message is kept)."""

    def __init__(self, planner: str, reason: str):
        self.planner = planner
        self.reason = reason
        super().__init__(f"planner {planner} failed: {reason}")


class MeshNotFound(InputError):
    """A mesh file referenced by a URDF or a scene does not exist."""

    def __init__(self, uri: str, owner: str, tried: Sequence[str] = ()):
        self.uri = uri
        self.owner = owner
        self.tried = list(tried)
        where = f" (looked in: {', '.join(self.tried)})" if self.tried else ""
        super().__init__(f"mesh '{uri}' of {owner} not found{where}")


class JointLimitViolation(InputError):
    """A configuration has a joint outside its limits."""

    def __init__(self, what: str, joint: str, value: float, lower: float, upper: float):
        self.what = what
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"{what}: joint '{joint}' = {float(value)!r} is outside its limits "
            f"[{float(lower)!r}, {float(upper)!r}]"
        )


class StateInCollision(InputError):
    """A start or goal configuration is in collision; `pairs` names the colliding bodies."""

    def __init__(self, what: str, pairs: Sequence[tuple[str, str]]):
        self.what = what
        self.pairs = list(dict.fromkeys(tuple(p) for p in pairs))  # a body may have two geometries
        names = "; ".join(f"{a} <-> {b}" for a, b in self.pairs[:6])
        more = f" (+{len(self.pairs) - 6} more)" if len(self.pairs) > 6 else ""
        super().__init__(f"{what} is in collision: {names}{more}")


class GoalKindUnavailable(InputError):
    """A goal kind is asked for that this installation cannot plan to yet."""

    def __init__(self, kind: str, reason: str):
        self.kind = kind
        self.reason = reason
        super().__init__(f"{kind} goals are not available yet ({reason})")


class ResultsDatabaseError(InputError):
    """A results database cannot be used: not a bench database, or written by another spec."""

    def __init__(self, path: str, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class ExecutorUnavailable(InputError):
    """An executor is asked for whose engine is not installed or not reachable."""

    def __init__(self, name: str, reason: str):
        self.name = name
        self.reason = reason
        super().__init__(f"executor '{name}' is not available: {reason}")


class IkMethodNotFound(UnknownName):
    """No inverse-kinematics method of that name in the registry."""

    kind = "IK method"


class NoIkSolution(PlannerError):
    """No configuration reaches the target within the tolerance and the budgets.

    `time` [s] is the time budget; `iterations`, if given, the iteration budget.
    """

    def __init__(
        self, frame: str, error: float, tolerance: float, time: float, iterations: int | None = None
    ):
        self.frame = frame
        self.error = error
        self.tolerance = tolerance
        self.time = time
        self.iterations = iterations
        within = f"{time * 1e3:.1f} ms" + (
            "" if iterations is None else f" or {iterations} iterations"
        )
        super().__init__(
            f"no IK solution for frame '{frame}' within {within} "
            f"(best error {error:.3g} > tolerance {tolerance:.3g})"
        )


class ResultFileError(InputError):
    """A result file (`planner plan --json` output) cannot be read or does not fit the robot."""

    def __init__(self, path: str, reason: str):
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class RunNotFound(InputError):
    """A results database holds no run of that id; carries the ids it does hold."""

    def __init__(self, db: str, run_id: int, count: int, lowest: int | None, highest: int | None):
        self.db = db
        self.run_id = run_id
        self.count = count
        self.lowest = lowest
        self.highest = highest
        held = f"{count} runs, ids {lowest} to {highest}" if count else "no runs"
        super().__init__(f"{db}: no run {run_id} ({held})")


class ConstraintNotSatisfied(InputError):
    """A start or goal is farther off a task-space constraint than its tolerance, by `residual`."""

    def __init__(self, what: str, constraint: str, residual: float, tolerance: float):
        self.what = what
        self.constraint = constraint
        self.residual = residual
        self.tolerance = tolerance
        super().__init__(
            f"{what} is off the constraint '{constraint}' by {residual:.4g} "
            f"(tolerance {tolerance:.4g}, {residual - tolerance:.4g} too far): "
            "move it onto the constraint or widen the tolerance"
        )
