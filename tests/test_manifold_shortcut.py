"""Shortcuts on a manifold: shorter, on the manifold, never through an obstacle, deterministic."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

from planner.collision import make_checker
from planner.errors import InvalidValue
from planner.io.scene import load_scene, plan_settings
from planner.planning import plan
from planner.planning.manifold_shortcut import ManifoldShortcutSettings, shorten
from planner.planning.settings import ConstrainedSettings
from tests.conftest import SCENES, bounded
from tests.test_constraints_planning import assert_path_on_manifold_and_free

TOL = 0.01  # residual tolerance of the circle's straight pieces
STEP = 0.05  # geodesic step


class Circle:
    """The unit circle in the plane (a 1-manifold) with a forbidden arc of angles.

    Straight pieces are checked like the constrained pipeline checks them: the residual
    sampled along the piece (a projected midpoint inserted where it is too large) and no
    sampled state inside the obstacle.
    """

    n = 2

    def __init__(self, blocked: tuple[float, float]):
        self.blocked = blocked
        self.pieces = 0

    def project(self, x: np.ndarray) -> bool:
        r = float(np.linalg.norm(x))
        if r < 1e-9:
            return False
        x /= r
        return True

    def free(self, p: np.ndarray) -> bool:
        a = float(np.arctan2(p[1], p[0]))
        return not self.blocked[0] <= a <= self.blocked[1]

    def residual_ok(self, xa: np.ndarray, xb: np.ndarray) -> bool:
        t = np.linspace(0.0, 1.0, 21)[:, None]
        p = xa + t * (xb - xa)
        return bool(np.all(np.abs(np.linalg.norm(p, axis=1) - 1.0) <= TOL))

    def piece(self, xa, xb, depth=0):
        self.pieces += 1
        t = np.linspace(0.0, 1.0, 21)[:, None]
        if not all(self.free(p) for p in xa + t * (xb - xa)):
            return None
        if self.residual_ok(xa, xb):
            return []
        if depth >= 8:
            return None
        xm = 0.5 * (xa + xb)
        if not self.project(xm):
            return None
        left = self.piece(xa, xm, depth + 1)
        right = None if left is None else self.piece(xm, xb, depth + 1)
        return None if right is None else [*left, xm, *right]

    def screen(self, xa, xb):
        return True

    def geodesic(self, xa, xb, max_length):
        out = [xa]
        x = xa.copy()
        walked = 0.0
        while np.linalg.norm(xb - x) > STEP:
            y = x + STEP * (xb - x) / np.linalg.norm(xb - x)
            if not self.project(y) or np.linalg.norm(xb - y) >= np.linalg.norm(xb - x):
                return None
            walked += float(np.linalg.norm(y - x))
            if walked + np.linalg.norm(xb - y) > max_length:
                return None
            extra = self.piece(out[-1], y)
            if extra is None:
                return None
            out += [*extra, y]
            x = y
        extra = self.piece(out[-1], xb)
        return None if extra is None else [*out, *extra, xb]


def arc(*angles: float) -> np.ndarray:
    """States on the circle from angle to angle, STEP / 2 apart, through every angle given."""
    out = [angles[0]]
    for a, b in zip(angles[:-1], angles[1:], strict=True):
        k = max(1, int(np.ceil(abs(b - a) / (STEP / 2))))
        out += list(np.linspace(a, b, k + 1)[1:])
    return np.column_stack([np.cos(out), np.sin(out)])


def length(path: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


def assert_checked(circle: Circle, path: np.ndarray) -> None:
    """Every state on the circle and free; every straight piece within TOL and free."""
    assert np.allclose(np.linalg.norm(path, axis=1), 1.0, atol=1e-9)
    for xa, xb in zip(path[:-1], path[1:], strict=True):
        assert circle.residual_ok(xa, xb)
        t = np.linspace(0.0, 1.0, 21)[:, None]
        assert all(circle.free(p) for p in xa + t * (xb - xa))


def test_shortcuts_shorten_a_detour_and_keep_every_piece_on_the_manifold():
    circle = Circle(blocked=(2.5, 2.7))
    path = arc(0.0, -0.6, 0.9, 0.2, 1.6)  # 0 -> pi/2 with two detours
    out, stats = shorten(path, circle, ManifoldShortcutSettings(), np.random.default_rng(0))
    assert stats.length_before == pytest.approx(length(path))
    assert stats.length_after == pytest.approx(length(out))
    assert stats.shortcuts > 0 and stats.checked >= stats.shortcuts
    assert length(out) < 0.6 * length(path)  # 4.4 rad of detours, 1.6 direct
    assert length(out) >= 1.6 * 0.99  # never shorter than the shortest arc (its chords)
    np.testing.assert_array_equal(out[0], path[0])
    np.testing.assert_array_equal(out[-1], path[-1])
    assert_checked(circle, out)


def test_shortcuts_never_cross_the_obstacle_the_long_way_round():
    circle = Circle(blocked=(0.6, 0.9))  # the short arc 0 -> pi/2 is blocked
    path = arc(0.0, -1.0, -0.5, -2.5, -2.0, -4.7)  # the long way, with detours
    out, _ = shorten(
        path, circle, ManifoldShortcutSettings(max_attempts=300), np.random.default_rng(1)
    )
    assert_checked(circle, out)
    long_way = 2 * np.pi - 1.6
    assert length(out) < length(path)
    assert length(out) >= long_way * 0.99


def test_same_seed_same_path_and_the_budget_is_set_by_quality():
    path = arc(0.0, -0.6, 0.9, 0.2, 1.6)
    runs = [
        shorten(path, Circle((2.5, 2.7)), ManifoldShortcutSettings(), np.random.default_rng(5))
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    settings = ManifoldShortcutSettings(patience=3, max_attempts=1000)
    _, stats = shorten(path, Circle((2.5, 2.7)), settings, np.random.default_rng(5))
    # stops 3 attempts after the last gain, far below max_attempts
    assert stats.attempts < 1000
    none, stats = shorten(
        path, Circle((2.5, 2.7)), ManifoldShortcutSettings(max_attempts=0), np.random.default_rng(5)
    )
    assert stats.attempts == 0
    np.testing.assert_array_equal(none, path)


def test_corner_cutting_on_the_manifold_shortens_and_stays_checked():
    circle = Circle(blocked=(2.5, 2.7))
    path = arc(0.0, 0.8, 0.3, 1.2)
    coarse = path[::6]  # corners a few steps apart
    coarse = np.vstack([coarse, path[-1]])
    settings = ManifoldShortcutSettings(max_attempts=0, smoothing_passes=2, min_turn=0.05)
    out, stats = shorten(coarse, circle, settings, np.random.default_rng(0))
    assert stats.corners > 0
    assert length(out) < length(coarse)
    assert_checked(circle, out)


@pytest.mark.parametrize(
    "knob", [{"max_attempts": -1}, {"patience": 1.5}, {"min_gain": -0.1}, {"min_turn": "x"}]
)
def test_bad_knobs_are_clear_errors(knob):
    with pytest.raises(InvalidValue, match=next(iter(knob))):
        ManifoldShortcutSettings(**knob)
    with pytest.raises(InvalidValue, match="shortcut"):
        ConstrainedSettings(shortcut_patience=-2)


def test_glass_path_shortened_on_the_manifold_within_tolerance_and_free():
    spec = load_scene(os.path.join(SCENES, "panda_glass_upright.yaml"))
    checker = make_checker(spec.robot, spec.world)
    lengths = {}
    for name, knobs in {"none": {"shortcut_attempts": 0}, "shortcuts": {}}.items():
        base = plan_settings(spec, seed=2)
        cset = ConstrainedSettings(space="Atlas", projection="plain", **knobs)
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no OMPL note expected on this scene
            r = plan(spec.problem, bounded(base, constrained=cset), checker=checker)
        assert r.solved, r.message
        assert r.constrained.within_tolerance
        assert_path_on_manifold_and_free(spec.problem, r.path)
        lengths[name] = r.path_length
    assert lengths["shortcuts"] < 0.9 * lengths["none"]
