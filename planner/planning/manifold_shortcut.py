"""Shortcuts and corner cutting on a constraint manifold: chords projected back, pieces re-checked.

A path on a manifold cannot be shortened by a straight chord: the chord leaves the
manifold. Here a shortcut between two points anywhere on the path (partial shortcuts:
Geraerts and Overmars, "Creating high-quality paths for motion planning", IJRR 2007)
follows the discrete geodesic between them instead, the chord walked in small steps and
each step projected back by the same Jacobian projection the planner uses (Kingston, Moll
and Kavraki, "Exploring implicit spaces for constrained sampling-based planning", IJRR
2019, Sec. 4). The two points themselves are projected too, since a point on a straight
segment between two states is on the manifold only up to the segment's residual.
Corner cutting (Chaikin, "An algorithm for high-speed curve generation", CGIP 1974) moves
a corner's two quarter points onto the manifold the same way.

Nothing is accepted on trust: every new piece, the geodesic's and the two joining the
old path alike, passes the checks of the caller (`ManifoldChecks`: in the constrained
pipeline, the residual of every constraint sampled along the straight piece, midpoints
projected in where it is too large, and the collision certificate of the piece), and a
candidate that fails any of them leaves the path as it was.

The work is set by path quality, not by the clock, as in `planner.planning.shortcut`: a
candidate is checked only if its chord would shorten the path by at least `min_gain` of
its length (a geodesic is never shorter than its chord), and the shortcuts stop after
`patience` attempts in a row without a gain, or after `max_attempts`. The caller's
generator, seeded by the plan's seed, makes the result deterministic.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planner.errors import InvalidValue, quote

SNAP = 1e-9  # [rad] a point this close to a vertex is that vertex


class ManifoldChecks(Protocol):
    """What the shortcuts need from the manifold and the collision checks."""

    n: int  # joints: x[:n] is the configuration, x[n:] slack variables (not measured)

    def project(self, x: np.ndarray) -> bool:
        """Move x onto the manifold in place; True on success."""
        ...

    def screen(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        """A cheap test that may reject the shortcut xa -> xb before its geodesic is walked.

        False only; a True proves nothing (the geodesic is checked in full after it).
        """
        ...

    def piece(self, xa: np.ndarray, xb: np.ndarray) -> list[np.ndarray] | None:
        """States to insert so that every straight piece of xa -> xb passes; None if not."""
        ...

    def geodesic(
        self, xa: np.ndarray, xb: np.ndarray, max_length: float
    ) -> list[np.ndarray] | None:
        """Checked states of the geodesic xa -> xb, both ends included; None if it fails.

        None too (early, before its checks) once it is longer than `max_length` [rad].
        """
        ...


@dataclass(frozen=True)
class ManifoldShortcutSettings:
    """Knobs of `shorten`."""

    max_attempts: int = 100  # random shortcuts at most
    patience: int = 20  # stop after this many attempts in a row that gained nothing
    min_gain: float = 0.003  # of the path's length: a shortcut whose chord gains less is skipped
    smoothing_passes: int = 0  # corner-cutting passes after the shortcuts
    min_turn: float = 0.2  # [rad] corners turning less than this are not cut

    def __post_init__(self):
        for name in ("max_attempts", "patience", "smoothing_passes"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise InvalidValue(
                    f"manifold shortcut setting '{name}'",
                    f"must be an integer >= 0, got {quote(v)}",
                )
        for name in ("min_gain", "min_turn"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
                raise InvalidValue(
                    f"manifold shortcut setting '{name}'", f"must be a number >= 0, got {quote(v)}"
                )


@dataclass(frozen=True)
class ShortenStats:
    """What `shorten` did: attempts, candidates checked, accepted, and the lengths [rad]."""

    attempts: int
    checked: int
    shortcuts: int
    corners: int
    length_before: float
    length_after: float


def _arc(q: np.ndarray) -> np.ndarray:
    """Cumulative joint-space lengths (N,) of the states q (N, n)."""
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))])


def _length(q: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(q, axis=0), axis=1).sum()) if len(q) > 1 else 0.0


def _point_at(path: np.ndarray, cum: np.ndarray, s: float) -> tuple[int, np.ndarray, float]:
    """(segment k, the point at arc length s on path[k] -> path[k+1], its parameter t)."""
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(path) - 2))
    seg = cum[k + 1] - cum[k]
    t = 0.0 if seg <= 0.0 else float(np.clip((s - cum[k]) / seg, 0.0, 1.0))
    return k, path[k] + t * (path[k + 1] - path[k]), t


def _joined(checks: ManifoldChecks, a: np.ndarray, b: np.ndarray, out: list[np.ndarray]) -> bool:
    """Append the checked piece a -> b (without a) to `out`; False if it fails."""
    extra = checks.piece(a, b)
    if extra is None:
        return False
    out += extra
    out.append(b)
    return True


def _end(
    checks: ManifoldChecks, path: np.ndarray, k: int, p: np.ndarray, t: float
) -> tuple[int, np.ndarray | None]:
    """The shortcut's end at parameter t of segment k: a vertex, or p projected (None: failed).

    Returns (the index of the vertex the end is, or -1, the end on the manifold).
    """
    d = float(np.linalg.norm((path[k + 1] - path[k])[: checks.n]))
    if t * d <= SNAP:
        return k, path[k]
    if (1.0 - t) * d <= SNAP:
        return k + 1, path[k + 1]
    x = p.copy()
    return -1, (x if checks.project(x) else None)


def _shortcut_once(
    checks: ManifoldChecks,
    path: np.ndarray,
    cum: np.ndarray,
    s1: float,
    s2: float,
    min_gain: float,
) -> tuple[np.ndarray | None, bool]:
    """(the path with the shortcut s1 -> s2, or None; True if the candidate was checked)."""
    n = checks.n
    k1, p1, t1 = _point_at(path, cum, s1)
    k2, p2, t2 = _point_at(path, cum, s2)
    if k2 <= k1:
        return None, False  # one segment: already straight
    v1, y1 = _end(checks, path, k1, p1, t1)
    v2, y2 = _end(checks, path, k2, p2, t2)
    if y1 is None or y2 is None:
        return None, False
    # the old path between the vertices around the ends, and a lower bound of the new one
    a, b = k1 if v1 < 0 else v1, k2 + 1 if v2 < 0 else v2
    if b - a < 2:
        return None, False
    old = cum[b] - cum[a]
    bound = float(
        np.linalg.norm((y1 - path[a])[:n])
        + np.linalg.norm((y2 - y1)[:n])
        + np.linalg.norm((path[b] - y2)[:n])
    )
    if old - bound < min_gain:
        return None, False
    if not checks.screen(y1, y2):
        return None, True
    new: list[np.ndarray] = [path[a]]
    if v1 < 0 and not _joined(checks, path[a], y1, new):
        return None, True
    # the geodesic may be at most what the old path spends between the two ends
    ends = float(np.linalg.norm((y1 - path[a])[:n]) + np.linalg.norm((path[b] - y2)[:n]))
    geo = checks.geodesic(y1, y2, old - min_gain - ends)
    if geo is None:
        return None, True
    new += geo[1:]
    if v2 < 0 and not _joined(checks, y2, path[b], new):
        return None, True
    if _length(np.array(new)[:, :n]) >= old - min_gain:
        return None, True
    return np.vstack([path[:a], np.array(new), path[b + 1 :]]), True


def _cut_corners(
    checks: ManifoldChecks,
    path: np.ndarray,
    settings: ManifoldShortcutSettings,
    expired: Callable[[], bool],
) -> tuple[np.ndarray, int]:
    """Corner cutting on the manifold: a sharp corner's quarter points projected and joined."""
    n = checks.n
    cut = 0
    for _ in range(settings.smoothing_passes):
        out = [path[0]]
        i = 1
        changed = False
        while i < len(path) - 1:
            prev, x, nxt = out[-1], path[i], path[i + 1]
            u, w = (x - prev)[:n], (nxt - x)[:n]
            nu, nw = float(np.linalg.norm(u)), float(np.linalg.norm(w))
            turn = (
                0.0
                if nu <= SNAP or nw <= SNAP
                else float(np.arccos(np.clip(u.dot(w) / (nu * nw), -1.0, 1.0)))
            )
            if turn < settings.min_turn or expired():
                out.append(x)
                i += 1
                continue
            qa = x + 0.25 * (prev - x)
            qb = x + 0.25 * (nxt - x)
            piece: list[np.ndarray] = []
            if (
                checks.project(qa)
                and checks.project(qb)
                and _joined(checks, prev, qa, piece)
                and _joined(checks, qa, qb, piece)
                and _joined(checks, qb, nxt, piece)
                and _length(np.array([prev, *piece])[:, :n]) < nu + nw
            ):
                out += piece[:-1]  # nxt is appended as the next corner or the last state
                cut += 1
                changed = True
            else:
                out.append(x)
            i += 1
        out.append(path[-1])
        path = np.array(out)
        if not changed:
            break
    return path, cut


def shorten(
    path: np.ndarray,
    checks: ManifoldChecks,
    settings: ManifoldShortcutSettings,
    rng: np.random.Generator,
    expired: Callable[[], bool] = lambda: False,
) -> tuple[np.ndarray, ShortenStats]:
    """`path` (N, n + m), on the manifold and checked, shortened by partial geodesic shortcuts.

    Then `smoothing_passes` of corner cutting. Every state of the result is one of the
    path's or a projected, checked one; every straight piece between consecutive states
    passed `checks.piece` (or was a piece of the input).
    """
    path = np.asarray(path, dtype=float)
    n = checks.n
    before = _length(path[:, :n])
    attempts = checked = accepted = 0
    stall = 0
    while attempts < settings.max_attempts and stall < settings.patience and len(path) > 2:
        if expired():
            break
        attempts += 1
        stall += 1
        cum = _arc(path[:, :n])
        total = float(cum[-1])
        if total <= 0.0:
            break
        s1, s2 = np.sort(rng.uniform(0.0, total, 2))
        shorter, tried = _shortcut_once(
            checks, path, cum, float(s1), float(s2), settings.min_gain * total
        )
        checked += tried
        if shorter is not None:
            path = shorter
            accepted += 1
            stall = 0
    corners = 0
    if settings.smoothing_passes and len(path) > 2:
        path, corners = _cut_corners(checks, path, settings, expired)
    stats = ShortenStats(attempts, checked, accepted, corners, before, _length(path[:, :n]))
    return path, stats


__all__ = ["ManifoldChecks", "ManifoldShortcutSettings", "ShortenStats", "shorten"]
