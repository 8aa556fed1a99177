"""The geometric path a trajectory follows: the certified polyline with circular blends.

At each interior waypoint the corner may be replaced by a circular arc tangent to both
segments (Kunz and Stilman, "Time-optimal trajectory generation for path following with
bounded acceleration and velocity", RSS 2012): the arc starts `l` before the corner and
ends `l` after it, with `l` at most half of either segment, and stays within
`deviation` [rad, joint-space L2] of the corner. Without an arc the path stops there.

The path is parameterised by joint-space arc length `s` [rad]. Its straight pieces are
pieces of the certified segments; the arcs are certified separately
(`planner.trajectory.certify`). An arc lies in the triangle of its two ends and the
corner, all three within the joint limits, so the arc is within them too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from planner.errors import InvalidValue
from planner.model.robot import Robot

COLLINEAR = 1e-6  # [rad] turns smaller than this are no corner (no arc, no stop)


@dataclass(frozen=True)
class Line:
    """q(s) = start + u (s - s0) for s in [s0, s0 + length]."""

    start: np.ndarray  # (dof,)
    u: np.ndarray  # (dof,) unit direction
    length: float  # [rad]


@dataclass(frozen=True)
class Arc:
    """q(s) = centre + r (x cos(phi) + y sin(phi)), phi = (s - s0) / r in [0, angle]."""

    centre: np.ndarray  # (dof,)
    x: np.ndarray  # (dof,) unit, from the centre to the arc's start
    y: np.ndarray  # (dof,) unit, the direction at the arc's start (the incoming segment's)
    radius: float  # [rad]
    angle: float  # [rad] turned along the arc
    corner: int  # index of the waypoint it replaces
    deviation: float  # [rad] distance of the arc's middle from the corner

    @property
    def length(self) -> float:
        """Arc length [rad]."""
        return self.radius * self.angle

    def position(self, sigma: npt.ArrayLike) -> np.ndarray:
        """Q (K, dof) at arc lengths `sigma` (K,) from the arc's start."""
        phi = np.asarray(sigma, dtype=float)[:, None] / self.radius
        return self.centre + self.radius * (self.x * np.cos(phi) + self.y * np.sin(phi))

    def tangent_bound(self, sa=0.0, sb=None) -> np.ndarray:
        """Max of |dq_i/ds| over arc lengths [sa, sb] (default: the whole arc).

        Scalars give (dof,), arrays (n,) of interval ends give (n, dof).
        """
        sb = self.length if sb is None else sb
        return _cos_bound(self.y, -self.x, sa / self.radius, sb / self.radius)

    def curvature_bound(self, sa=0.0, sb=None) -> np.ndarray:
        """Max of |d2q_i/ds2| = |x_i cos + y_i sin| / r over arc lengths [sa, sb]."""
        sb = self.length if sb is None else sb
        return _cos_bound(self.x, self.y, sa / self.radius, sb / self.radius) / self.radius


def _cos_bound(a: np.ndarray, b: np.ndarray, phi0, phi1) -> np.ndarray:
    """Max over phi in [phi0, phi1] of |a cos(phi) + b sin(phi)|, per coordinate (exact).

    `a`, `b` are (dof,); `phi0`, `phi1` scalars or (n,) arrays (then the result is (n, dof)).
    """
    scalar = np.ndim(phi0) == 0 and np.ndim(phi1) == 0
    phi0 = np.atleast_1d(np.asarray(phi0, dtype=float))[:, None]
    angle = np.atleast_1d(np.asarray(phi1, dtype=float))[:, None] - phi0
    c0, s0 = np.cos(phi0), np.sin(phi0)
    a, b = a * c0 + b * s0, b * c0 - a * s0  # the same function of phi - phi0
    amp = np.hypot(a, b)
    phase = np.arctan2(b, a)  # a cos + b sin = amp cos(phi - phase)
    ends = np.maximum(np.abs(a), np.abs(a * np.cos(angle) + b * np.sin(angle)))
    # the peak |cos| = 1 is inside the range if phase or phase + pi (mod 2 pi) is
    inside = (np.mod(phase, 2 * math.pi) <= angle) | (np.mod(phase + math.pi, 2 * math.pi) <= angle)
    out = np.where(inside, amp, ends)
    return out[0] if scalar else out


@dataclass(frozen=True)
class BlendedPath:
    """Lines and arcs, alternating: line, (arc), line, ...; `knots` [rad] where each begins."""

    pieces: tuple[Line | Arc, ...]
    knots: np.ndarray  # (len(pieces) + 1,) arc length at each piece's start, and the end
    waypoints: np.ndarray  # (N, dof) the polyline, continuous joints unwrapped
    stops: tuple[int, ...]  # interior waypoints where the path has a corner but no arc

    @property
    def length(self) -> float:
        """Total arc length [rad]."""
        return float(self.knots[-1])

    @property
    def arcs(self) -> list[Arc]:
        """The blends."""
        return [p for p in self.pieces if isinstance(p, Arc)]

    def position(self, s: np.ndarray) -> np.ndarray:
        """Q (K, dof) at arc lengths `s` (K,)."""
        return self.evaluate(s)[0]

    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, dq/ds, d2q/ds2), each (K, dof), at arc lengths `s` (K,)."""
        s = np.clip(np.asarray(s, dtype=float).reshape(-1), 0.0, self.length)
        k = np.clip(np.searchsorted(self.knots, s, side="right") - 1, 0, len(self.pieces) - 1)
        dof = self.waypoints.shape[1]
        q, dq, ddq = (np.empty((len(s), dof)) for _ in range(3))
        for i in np.unique(k):
            sel = k == i
            p = self.pieces[i]
            sigma = s[sel] - self.knots[i]
            if isinstance(p, Line):
                q[sel] = p.start + sigma[:, None] * p.u
                dq[sel] = p.u
                ddq[sel] = 0.0
            else:
                phi = sigma[:, None] / p.radius
                c, sn = np.cos(phi), np.sin(phi)
                q[sel] = p.centre + p.radius * (p.x * c + p.y * sn)
                dq[sel] = -p.x * sn + p.y * c
                ddq[sel] = -(p.x * c + p.y * sn) / p.radius
        return q, dq, ddq


def unwrap(robot: Robot, path: np.ndarray) -> np.ndarray:
    """The path (N, dof) with continuous joints unwrapped (each step the shorter way)."""
    path = np.asarray(path, dtype=float)
    if len(path) < 2 or not robot.space.continuous.any():
        return path.copy()
    steps = robot.space.difference(path[:-1], path[1:])
    return np.vstack([path[:1], path[0] + np.cumsum(steps, axis=0)])


def distinct_waypoints(path: np.ndarray, tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints (M, dof) without repeats (steps of at most `tol` [rad]), and their rows.

    The last row is always the goal itself.
    """
    keep = [0]
    for i in range(1, len(path)):
        if np.linalg.norm(path[i] - path[keep[-1]]) > tol:
            keep.append(i)
    if len(keep) > 1 and keep[-1] != len(path) - 1:
        keep[-1] = len(path) - 1  # the goal is kept exactly
    rows = np.array(keep)
    return path[rows], rows


def corner_arc(
    q_prev: np.ndarray,
    q: np.ndarray,
    q_next: np.ndarray,
    deviation: float,
    corner: int,
    *,
    max_reach: float = math.inf,
) -> Arc | None:
    """The blend at corner `q` within `deviation` [rad] of it (None: collinear or no room).

    The arc starts and ends at most `max_reach` [rad] from the corner, and at most half
    of either segment's length.
    """
    d1, d2 = q - q_prev, q_next - q
    l1, l2 = float(np.linalg.norm(d1)), float(np.linalg.norm(d2))
    u1, u2 = d1 / l1, d2 / l2
    angle = math.acos(min(1.0, max(-1.0, float(u1 @ u2))))
    if angle < COLLINEAR or angle > math.pi - 1e-6 or deviation <= 0 or max_reach <= 0:
        return None
    half = 0.5 * angle
    ell = min(0.5 * l1, 0.5 * l2, max_reach, deviation * math.sin(half) / (1.0 - math.cos(half)))
    radius = ell / math.tan(half)
    if not radius > 0:
        return None
    bisector = u2 - u1
    centre = q + bisector / np.linalg.norm(bisector) * (radius / math.cos(half))
    start = q - ell * u1
    x = (start - centre) / radius
    x /= np.linalg.norm(x)
    dev = radius * (1.0 / math.cos(half) - 1.0)
    return Arc(centre, x, u1.copy(), radius, angle, corner, dev)


def blended_path(waypoints: np.ndarray, arcs: list[Arc | None]) -> BlendedPath:
    """Lines between the waypoints (N, dof) and `arcs[i]` (None: no blend) at corner i.

    Each arc must be `corner_arc` of its corner (it then fits in half of either segment).
    """
    w = np.asarray(waypoints, dtype=float)
    if w.ndim != 2 or len(w) < 2:
        raise InvalidValue("path", f"needs at least 2 distinct waypoints, got shape {w.shape}")
    if len(arcs) != len(w):
        raise InvalidValue("arcs", f"expected one entry per waypoint ({len(w)}), got {len(arcs)}")
    pieces: list[Line | Arc] = []
    stops = []
    for i in range(len(w) - 1):
        a, b = w[i], w[i + 1]
        u = (b - a) / np.linalg.norm(b - a)
        arc_in, arc_out = arcs[i] if i > 0 else None, arcs[i + 1] if i + 1 < len(w) - 1 else None
        start = a + u * reach(arc_in) if arc_in is not None else a
        end = b - u * reach(arc_out) if arc_out is not None else b
        if arc_in is not None:
            pieces.append(arc_in)
        elif 0 < i and _turns(w[i - 1], a, b):
            stops.append(i)
        # kept even when the arcs on both sides take the whole segment (length 0): the
        # time law needs a line between any two junctions
        pieces.append(Line(start, u, float(max((end - start) @ u, 0.0))))
    knots = np.r_[0.0, np.cumsum([p.length for p in pieces])]
    return BlendedPath(tuple(pieces), knots, w, tuple(stops))


def reach(arc: Arc) -> float:
    """How far before and after its corner an arc starts and ends [rad]."""
    return arc.radius * math.tan(0.5 * arc.angle)


def _turns(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> bool:
    """True if the polyline a-b-c turns at b by more than `COLLINEAR`."""
    u1, u2 = b - a, c - b
    cos = float(u1 @ u2 / (np.linalg.norm(u1) * np.linalg.norm(u2)))
    return math.acos(min(1.0, max(-1.0, cos))) >= COLLINEAR


__all__ = [
    "COLLINEAR",
    "Arc",
    "BlendedPath",
    "Line",
    "blended_path",
    "corner_arc",
    "distinct_waypoints",
    "reach",
    "unwrap",
]
