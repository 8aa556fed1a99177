"""Time laws s(t) along a blended path: time-optimal, or jerk-limited between stops (Ruckig).

A law is piecewise cubic: phase k starts at `t[k]` with arc length `s0[k]`, path speed
`v0[k]`, path acceleration `a0[k]` and constant path jerk `j[k]`.

**Time-optimal (acceleration-limited).** On a line with direction `u`, `dq/dt = u ds/dt`:
joint limits bound the path speed by `V = min_i v_i / |u_i|` and the path acceleration by
`A = min_i a_i / |u_i|`, exactly; a line is run bang-coast-bang (accelerate at `A`, cruise
at `V`, decelerate at `A`). An arc is cut into pieces of at most `ARC_STEP`, each run at
a constant path acceleration `u`, so that `x = (ds/dt)^2` is linear in s there. With
`T_i`, `C_i` the largest `|q'_i|`, `|q''_i|` over the piece (exact), joint i's
acceleration `q'_i u + q''_i x` stays within `T_i |u| + C_i max(x)` and its speed within
`T_i sqrt(max x)`: the piece keeps the limits at every instant if
`T_i |u| + C_i max(x_start, x_end) <= a_i` and `T_i^2 max(x) <= v_i^2`. Speeds at the
nodes come from one forward and one backward pass; on a piece the bound solves in closed
form (`x_far <= (x + 2 L a_i / T_i) / (1 + 2 L C_i / T_i)`), as on a line
(`x_far <= x + 2 A L`). This is TOPP by reachability (Pham and Pham, "A new approach to
time-optimal path parameterization based on reachability analysis", 2018) with bounds
that hold over each interval instead of at grid points: the limits hold at every
instant, not only at samples; the law tends to the time-optimal one as `ARC_STEP` shrinks.

**Jerk-limited.** The path stops at every corner; each line is a rest-to-rest motion of
its arc length computed by Ruckig (its open-source state-to-state mode, one degree of
freedom) with `V`, `A` and `J = min_i j_i / |u_i|`. The robot stays on the line.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory

from planner.errors import PlannerError
from planner.trajectory.limits import Limits
from planner.trajectory.path import COLLINEAR, Arc, BlendedPath, Line


@dataclass(frozen=True)
class TimeLaw:
    """Piecewise-cubic s(t): phase k from `t[k]` to `t[k+1]`."""

    t: np.ndarray  # (M+1,) [s] phase starts, and the end
    s0: np.ndarray  # (M,) [rad] arc length at each phase start
    v0: np.ndarray  # (M,) [rad/s] path speed at each phase start
    a0: np.ndarray  # (M,) [rad/s^2] path acceleration at each phase start
    j: np.ndarray  # (M,) [rad/s^3] path jerk within each phase

    @property
    def duration(self) -> float:
        """[s]."""
        return float(self.t[-1])

    def evaluate(self, t: np.ndarray) -> tuple[np.ndarray, ...]:
        """(s, ds/dt, d2s/dt2, d3s/dt3) at times `t` (K,), clamped to [0, duration]."""
        t = np.clip(np.asarray(t, dtype=float).reshape(-1), 0.0, self.duration)
        k = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.s0) - 1)
        tau = t - self.t[k]
        j, a, v = self.j[k], self.a0[k], self.v0[k]
        s = self.s0[k] + tau * (v + tau * (a / 2 + tau * j / 6))
        return s, v + tau * (a + tau * j / 2), a + tau * j, j.copy()


class _Phases:
    """Collects phases (duration, s0, v0, a0, j) into a `TimeLaw`."""

    def __init__(self):
        self.rows: list[tuple[float, float, float, float, float]] = []

    def add(self, dt: float, s0: float, v0: float, a0: float, j: float = 0.0) -> None:
        """Append a phase of `dt` [s] (phases of no duration are dropped)."""
        if dt > 0:
            self.rows.append((dt, s0, v0, a0, j))

    def law(self, length: float) -> TimeLaw:
        """The phases as a `TimeLaw` (a resting one for a path of no length)."""
        if not self.rows:  # a path of zero length: one empty phase
            return TimeLaw(np.zeros(2), np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
        r = np.array(self.rows)
        t = np.r_[0.0, np.cumsum(r[:, 0])]
        return TimeLaw(t, r[:, 1], r[:, 2], r[:, 3], r[:, 4])


def line_bounds(u: np.ndarray, limit: np.ndarray) -> float:
    """min_i limit_i / |u_i|: the path-rate bound that keeps every joint within `limit`."""
    moving = np.abs(u) > 1e-15
    return float(np.min(limit[moving] / np.abs(u[moving])))


ARC_STEP = 0.02  # [rad] of arc length per interval of an arc's time law


@dataclass(frozen=True)
class _Intervals:
    """The path cut for timing: whole lines, arcs in steps of at most `ARC_STEP`.

    Interval k spans arc lengths [s[k], s[k] + length[k]]. `P[k]`, `Q[k]` (dof,) give the
    largest speed^2 at one end from `x` at the other: `min_i (x + P_i) / (1 + Q_i)`; on a
    line `P = 2 A L`, `Q = 0` (one column, the others inf); on an arc piece
    `P_i = 2 L a_i / T_i`, `Q_i = 2 L C_i / T_i` with `T_i`, `C_i` the largest |q'_i|,
    |q''_i| there. `cap[k]` bounds (ds/dt)^2 on the interval; `node_cap` the speeds^2 at
    the k+1 nodes (0 at the ends and where two lines meet at an angle).
    """

    s: np.ndarray
    length: np.ndarray
    is_line: np.ndarray
    A: np.ndarray  # path acceleration bound on lines (0 on arc pieces)
    V: np.ndarray  # path speed bound on lines (0 on arc pieces)
    P: np.ndarray
    Q: np.ndarray
    cap: np.ndarray
    node_cap: np.ndarray


def _arc_rows(arc: Arc, s0: float, limits: Limits) -> tuple[np.ndarray, ...]:
    """(s, length, P, Q, cap) of an arc's pieces, each (n,) or (n, dof)."""
    n = max(1, math.ceil(arc.length / ARC_STEP))
    edges = np.linspace(0.0, arc.length, n + 1)
    T = arc.tangent_bound(edges[:-1], edges[1:])
    C = arc.curvature_bound(edges[:-1], edges[1:])
    L = np.diff(edges)[:, None]
    moving = T > 1e-15
    Tm = np.where(moving, T, 1.0)
    P = np.where(moving, 2.0 * L * limits.acceleration / Tm, np.inf)
    Q = np.where(moving, 2.0 * L * C / Tm, 0.0)
    with np.errstate(divide="ignore"):
        cap = np.minimum(
            np.min(np.where(moving, limits.velocity**2 / Tm**2, np.inf), axis=1),
            np.min(
                np.where(C > 1e-15, limits.acceleration / np.maximum(C, 1e-300), np.inf), axis=1
            ),
        )
    return s0 + edges[:-1], L[:, 0], P, Q, cap


def _cut(path: BlendedPath, limits: Limits) -> _Intervals:
    """Cut `path` into timing intervals with their bounds (see `_Intervals`)."""
    dof = limits.dof
    parts: list[tuple[np.ndarray, ...]] = []  # (s, length, is_line, A, V, P, Q, cap)
    node_cap = [0.0]
    prev: Line | None = None
    for p, s0 in zip(path.pieces, path.knots[:-1], strict=True):
        if isinstance(p, Line):
            V = line_bounds(p.u, limits.velocity)
            A = line_bounds(p.u, limits.acceleration)
            if prev is not None and not _collinear(prev, p):
                node_cap[-1] = 0.0  # two lines at an angle: stop there
            P = np.full((1, dof), np.inf)
            P[0, 0] = 2.0 * A * p.length
            one = np.ones(1)
            parts.append((s0 * one, p.length * one, one > 0, A * one, V * one, P,
                          np.zeros((1, dof)), V * V * one))  # fmt: skip
            node_cap.append(np.inf)
            prev = p
            continue
        s, L, P, Q, cap = _arc_rows(p, float(s0), limits)
        zero = np.zeros(len(s))
        parts.append((s, L, zero > 0, zero, zero, P, Q, cap))
        node_cap.extend([np.inf] * len(s))
        prev = None
    node_cap[-1] = 0.0
    s, L, is_line, line_A, line_V, P, Q, cap = (
        np.concatenate([part[i] for part in parts]) for i in range(8)
    )
    nodes = np.array(node_cap)
    nodes[:-1] = np.minimum(nodes[:-1], cap)
    nodes[1:] = np.minimum(nodes[1:], cap)
    return _Intervals(s, L, is_line, line_A, line_V, P, Q, cap, nodes)


def _speeds(iv: _Intervals) -> np.ndarray:
    """Speed^2 at every node: the node caps, then a forward and a backward pass.

    From `x` at one end of interval k, the other end reaches at most
    `min_i (x + P_i) / (1 + Q_i)`: on a line `x + 2 A L`; on an arc piece, per joint,
    `T_i |u| + C_i x_far <= a_i` with `u = (x_far - x) / (2 L)`.
    """
    x = iv.node_cap.copy()
    P, Q1 = iv.P, 1.0 + iv.Q
    n = len(iv.length)
    for k in range(n):  # forward: what can be reached from the start
        x[k + 1] = min(x[k + 1], float(((x[k] + P[k]) / Q1[k]).min()))
    for k in range(n - 1, -1, -1):  # backward: what can still stop at the goal
        x[k] = min(x[k], float(((x[k + 1] + P[k]) / Q1[k]).min()))
    return np.maximum(x, 0.0)


def _collinear(a: Line, b: Line) -> bool:
    """True if b goes on in a's direction (turns below `COLLINEAR`): no stop between them."""
    return bool(a.u @ b.u >= math.cos(COLLINEAR))


def _line_phases(ph: _Phases, s0: float, L: float, v0: float, v1: float, V: float, A: float):
    """Bang-coast-bang from speed v0 to v1 over length L: accelerate, cruise, decelerate."""
    vp = min(V, math.sqrt(max(A * L + 0.5 * (v0 * v0 + v1 * v1), 0.0)))
    vp = max(vp, v0, v1)
    d1 = (vp * vp - v0 * v0) / (2 * A)
    d3 = (vp * vp - v1 * v1) / (2 * A)
    d2 = max(L - d1 - d3, 0.0)
    ph.add((vp - v0) / A, s0, v0, A)
    ph.add(d2 / vp if vp > 0 else 0.0, s0 + d1, vp, 0.0)
    ph.add((vp - v1) / A, s0 + d1 + d2, vp, -A)


def time_optimal_law(path: BlendedPath, limits: Limits) -> TimeLaw:
    """The fastest s(t) along `path` under the interval bounds (module docstring)."""
    iv = _cut(path, limits)
    x = _speeds(iv)
    v = np.sqrt(x)
    ph = _Phases()
    for k in range(len(iv.length)):
        L = float(iv.length[k])
        if iv.is_line[k]:
            _line_phases(ph, float(iv.s[k]), L, float(v[k]), float(v[k + 1]), iv.V[k], iv.A[k])
            continue
        if v[k] + v[k + 1] <= 0:
            raise PlannerError(f"the time law stops inside a blend at s = {iv.s[k]:.6g} rad")
        ph.add(2 * L / (v[k] + v[k + 1]), float(iv.s[k]), float(v[k]), (x[k + 1] - x[k]) / (2 * L))
    return ph.law(path.length)


def _ruckig_line(length: float, V: float, A: float, J: float) -> Trajectory:
    """Ruckig's time-optimal rest-to-rest motion over `length` (one degree of freedom)."""
    inp = InputParameter(1)
    inp.current_position = [0.0]
    inp.target_position = [length]
    inp.max_velocity = [V]
    inp.max_acceleration = [A]
    inp.max_jerk = [J]
    traj = Trajectory(1)
    result = Ruckig(1).calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise PlannerError(f"Ruckig could not compute a line of {length:.6g} rad: {result}")
    return traj


def jerk_limited_law(path: BlendedPath, limits: Limits) -> TimeLaw:
    """Rest-to-rest Ruckig motions along each line of `path` (which must have no arcs)."""
    if path.arcs:
        raise PlannerError("the jerk-limited law needs a path that stops at its corners")
    ph = _Phases()
    s = 0.0
    for ln in path.pieces:
        assert isinstance(ln, Line)  # no arcs: checked above
        V = line_bounds(ln.u, limits.velocity)
        A = line_bounds(ln.u, limits.acceleration)
        J = line_bounds(ln.u, limits.jerk)
        prof = _ruckig_line(ln.length, V, A, J).profiles[0][0]
        for k in range(7):
            ph.add(prof.t[k], s + prof.p[k], prof.v[k], prof.a[k], prof.j[k])
        s += ln.length
    return ph.law(path.length)


__all__ = ["ARC_STEP", "TimeLaw", "jerk_limited_law", "line_bounds", "time_optimal_law"]
