"""What keeps start and goal apart on a constraint manifold when no path was found.

Sampling-based planners are only probabilistically complete, so a time-out is no proof.
What can be reported within a small budget is evidence: two explorations on the manifold,
one from the start and one from the goal (random steps projected back onto the manifold,
kept when the state is valid and the straight segment to it passes the coarse collision
check: the constrained C-space sampled near each end, as in Kingston, Moll and Kavraki,
"Exploring implicit spaces for constrained sampling-based planning", IJRR 2019, Sec. 4),
and for every rejected step its cause: the projection failed (the constraint's tolerance
cannot be met there), a joint limit stopped the projection, or a collision (with the pair
that collides). If the two explorations meet, start and goal are connected and the
planner ran out of time; otherwise the causes say what bounds the component of each end.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from planner.planning.manifold import Projector


@dataclass(frozen=True)
class EndExploration:
    """The constrained C-space reached from one end, and what blocked the rest."""

    end: str  # "start" or "goal"
    reached: int  # states of the exploration, the end included
    spread: float  # [rad] largest joint-space distance of a reached state from the end
    blocked: dict[str, int] = field(default_factory=dict)  # cause -> rejected steps

    def summary(self) -> str:
        """One line: reached states, spread and the main causes."""
        total = sum(self.blocked.values())
        causes = ", ".join(
            f"{cause} {100 * k / total:.0f}%"
            for cause, k in sorted(self.blocked.items(), key=lambda kv: -kv[1])[:3]
        )
        return f"from the {self.end} {self.reached} states within {self.spread:.2f} rad" + (
            f", blocked by {causes}" if causes else ""
        )


@dataclass(frozen=True)
class ObstacleProbe:
    """The same problem planned again without one obstacle, on a short budget."""

    obstacle: str
    solved: bool
    seconds: float  # the probe's wall time

    def summary(self) -> str:
        """One clause: what the probe found."""
        if self.solved:
            return (
                f"without {self.obstacle} a constrained path exists (planned in "
                f"{self.seconds:.2f} s): {self.obstacle} separates start and goal"
            )
        return f"without {self.obstacle} still no path in {self.seconds:.2f} s"


@dataclass(frozen=True)
class Separation:
    """The evidence: both explorations, whether they met, and the obstacle probes."""

    start: EndExploration
    goal: EndExploration
    connected: bool  # an explored start state reached an explored goal state
    probes: tuple[ObstacleProbe, ...] = ()

    def message(self) -> str:
        """The evidence, and what to change, in one sentence per part."""
        if self.connected:
            return (
                "start and goal are connected on the manifold (a sampled path joins them): "
                "the planner ran out of time; raise the time limit"
            )
        probes = "".join(f"; {p.summary()}" for p in self.probes)
        return (
            f"no sampled path joins start and goal: {self.start.summary()}; "
            f"{self.goal.summary()}{probes} (evidence, not a proof)"
        )

    def blocking_obstacles(self, obstacles: set[str]) -> list[str]:
        """The obstacles named by the explorations' collisions, most rejections first."""
        count: Counter = Counter()
        for end in (self.start, self.goal):
            for cause, k in end.blocked.items():
                pair = cause.removeprefix("collision ")  # "a-b", the names sorted
                if pair == cause:
                    continue
                for name in obstacles:  # names may hold "-" themselves
                    if pair.startswith(name + "-") or pair.endswith("-" + name):
                        count[name] += k
        return [name for name, _ in sorted(count.items(), key=lambda kv: (-kv[1], kv[0]))]


def _cause(
    q_free: np.ndarray,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    joint_names: list[str],
    colliding: Callable[[np.ndarray], list[tuple[str, str]]],
    projected: bool,
) -> str:
    if not projected:
        return "tolerance"
    stopped = np.flatnonzero((q <= lower + 1e-9) | (q >= upper - 1e-9))
    if stopped.size and np.any((q_free < lower) | (q_free > upper)):
        return f"joint limit {joint_names[int(stopped[0])]}"
    pairs = colliding(q)
    if pairs:
        return "collision " + "-".join(sorted(pairs[0]))
    return "collision along the segment"


def explore_separation(
    projector: Projector,
    xs: np.ndarray,
    xg: np.ndarray,
    *,
    valid: Callable[[np.ndarray], bool],
    segment_valid: Callable[[np.ndarray, np.ndarray], bool],
    colliding: Callable[[np.ndarray], list[tuple[str, str]]],
    joint_names: list[str],
    steps: int = 200,
    step: float = 0.3,
    seed: int = 0,
    expired: Callable[[], bool] = lambda: False,
) -> Separation:
    """Explore `steps` random steps from each end on the manifold; see the module docstring.

    Work is bounded by `steps` (per end) and `expired()`; the result is deterministic for
    a seed when `expired` never fires.
    """
    M = projector.manifold
    n = M.n
    rng = np.random.default_rng(seed)
    lower, upper = M.lower[:n], M.upper[:n]
    trees = {"start": [np.array(xs, dtype=float)], "goal": [np.array(xg, dtype=float)]}
    blocked: dict[str, Counter] = {"start": Counter(), "goal": Counter()}
    connected = False
    for _ in range(steps):
        if connected or expired():
            break
        for end, other in (("start", "goal"), ("goal", "start")):
            tree = trees[end]
            x0 = tree[int(rng.integers(len(tree)))]
            d = rng.normal(size=M.ambient_dim)
            d[n:] = 0.0
            x_free = x0 + step * d / np.linalg.norm(d)
            x = x_free.copy()
            ok = projector.newton(x)
            if ok and valid(x[:n]) and segment_valid(x0[:n], x[:n]):
                tree.append(x)
                Y = np.array(trees[other])
                dist = np.linalg.norm(Y[:, :n] - x[:n], axis=1)
                k = int(np.argmin(dist))
                if dist[k] <= step and segment_valid(x[:n], Y[k, :n]):
                    connected = True
                    break
                continue
            cause = _cause(x_free[:n], x[:n], lower, upper, joint_names, colliding, ok)
            blocked[end][cause] += 1

    def summary(end: str, x_end: np.ndarray) -> EndExploration:
        X = np.array(trees[end])
        spread = float(np.linalg.norm(X[:, :n] - x_end[:n], axis=1).max())
        return EndExploration(end, len(X), spread, dict(blocked[end]))

    return Separation(summary("start", xs), summary("goal", xg), connected)


__all__ = ["EndExploration", "ObstacleProbe", "Separation", "explore_separation"]
