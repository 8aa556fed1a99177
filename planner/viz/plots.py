"""Joint velocities over time: an SVG for the playback page, a PNG with matplotlib.

Both read `TimedSamples` (`planner.viz.results.timed_samples`): a `Trajectory`, or the
`trajectory` of a `planner plan --json` file. Each joint's velocity is drawn as a share
of its limit, so every curve stays inside the +-1 band when the trajectory keeps its
limits.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from planner.errors import InvalidValue
from planner.viz.page import escape_html
from planner.viz.results import TimedSamples, timed_samples

COLORS = (
    "#1f77b4",
    "#ff7f0e",
    "#2ca02c",
    "#d62728",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#7f7f7f",
    "#bcbd22",
    "#17becf",
)
PLOT_SIZE = (760, 170)  # [px] of the SVG under the player
MARGIN = (44, 10, 10, 22)  # [px] left, right, top, bottom


def _ratios(samples: TimedSamples) -> tuple[np.ndarray, str]:
    """Velocities as shares of their limits (K, dof), or in joint units without limits."""
    if samples.max_velocity is not None:
        return samples.velocities / samples.max_velocity, "velocity / limit"
    return samples.velocities, "velocity [rad/s]"


def velocity_svg(samples: TimedSamples, size: Sequence[int] = PLOT_SIZE) -> str:
    """An inline SVG of the joint velocities over time, with a cursor line `#planner-cursor`."""
    w, h = int(size[0]), int(size[1])
    left, right, top, bottom = MARGIN
    pw, ph = w - left - right, h - top - bottom
    ratios, label = _ratios(samples)
    span = max(1.0, float(np.abs(ratios).max(initial=0.0))) if len(ratios) else 1.0
    duration = float(samples.time[-1]) if len(samples.time) else 0.0

    def x(t: np.ndarray) -> np.ndarray:
        return left + pw * (t / duration if duration > 0 else 0 * t)

    def y(v: np.ndarray) -> np.ndarray:
        return top + ph * (0.5 - 0.5 * v / span)

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="11">',
        f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="white" stroke="#999"/>',
    ]
    for v, dash in ((1.0, "4 3"), (-1.0, "4 3"), (0.0, "")):
        if samples.max_velocity is None and v != 0.0:
            continue
        yy = float(y(np.array(v)))
        out.append(
            f'<line x1="{left}" y1="{yy:.1f}" x2="{left + pw}" y2="{yy:.1f}" stroke="#bbb" '
            f'stroke-dasharray="{dash}"/>'
        )
    step = max(1, len(samples.time) // pw)  # about one point per pixel
    xs = x(samples.time[::step])
    for j in range(ratios.shape[1] if ratios.ndim == 2 else 0):
        pts = " ".join(f"{a:.1f},{b:.1f}" for a, b in zip(xs, y(ratios[::step, j]), strict=True))
        name = escape_html(samples.joint_names[j]) if j < len(samples.joint_names) else str(j)
        out.append(
            f'<polyline fill="none" stroke="{COLORS[j % len(COLORS)]}" stroke-width="1.3" '
            f'points="{pts}"><title>{name}</title></polyline>'
        )
    out.append(
        f'<text x="{left - 4}" y="{top + 9}" text-anchor="end">{span:.3g}</text>'
        f'<text x="{left - 4}" y="{top + ph}" text-anchor="end">{-span:.3g}</text>'
        f'<text x="{left}" y="{h - 6}">0 s</text>'
        f'<text x="{left + pw}" y="{h - 6}" text-anchor="end">{duration:.2f} s</text>'
        f'<text x="{left + pw / 2}" y="{h - 6}" text-anchor="middle">{escape_html(label)}</text>'
        f'<line id="planner-cursor" x1="{left}" y1="{top}" x2="{left}" y2="{top + ph}" '
        'stroke="black" stroke-width="1.5"/>',
    )
    out.append("</svg>")
    return "".join(out)


def save_velocity_plot(trajectory, png: str | os.PathLike, *, dt: float = 0.005) -> None:
    """Write a PNG of the joint velocities (as shares of their limits) of a trajectory.

    `trajectory` is a `Trajectory`, a `TimedSamples` or a `planner plan --json` mapping.
    """
    import matplotlib  # deferred: matplotlib takes most of a second to load

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samples = (
        trajectory if isinstance(trajectory, TimedSamples) else timed_samples(trajectory, dt=dt)
    )
    if samples is None:
        raise InvalidValue("velocity plot", "expected a Trajectory or a result with a trajectory")
    ratios, label = _ratios(samples)
    fig, ax = plt.subplots(figsize=(8, 3.2), dpi=100)
    try:
        for j in range(ratios.shape[1]):
            ax.plot(samples.time, ratios[:, j], lw=1.2, label=samples.joint_names[j])
        if samples.max_velocity is not None:
            for v in (-1.0, 1.0):
                ax.axhline(v, color="0.6", ls="--", lw=0.8)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(label)
        ax.set_xlim(0, float(samples.time[-1]) if len(samples.time) else 1.0)
        ax.legend(fontsize=7, ncol=4, loc="lower right")
        ax.grid(alpha=0.3)
        fig.tight_layout()
        folder = os.path.dirname(os.path.abspath(os.fspath(png)))
        os.makedirs(folder, exist_ok=True)
        fig.savefig(os.fspath(png))
    finally:
        plt.close(fig)


__all__ = ["COLORS", "save_velocity_plot", "velocity_svg"]
