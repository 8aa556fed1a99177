"""Reports from a results database: a Markdown summary table and the plots a paper would show.

Per problem set and planner configuration: solve rate, the independent re-check pass
rate, median and 95th-percentile planning time of the solved runs, median length of the
returned paths. Plots (PNG, matplotlib): planning-time box plots on a log axis, solve
rate against time limit (the fraction of runs solved within t, for every t up to the
run's limit), path-length box plots.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from planner.bench.database import ResultRow, read_meta, read_results
from planner.bench.runs import Outcome
from planner.errors import ResultsDatabaseError

ALL = "all"  # the pseudo problem set that pools every set
FAILED = tuple(o.label for o in Outcome if o.failed)  # crashed, killed, error


@dataclass(frozen=True)
class SummaryRow:
    """One line of the summary table (times [s], lengths [rad])."""

    problem_set: str
    planner: str
    runs: int
    solved: int
    rechecked_valid: int  # solved runs whose path passed the independent re-check
    rechecked: int  # solved runs that were re-checked
    median_time: float
    p95_time: float
    median_length: float
    failed: int  # crashed, killed or errored
    invalid_input: int

    @property
    def solve_rate(self) -> float:
        """Solved runs / runs."""
        return self.solved / self.runs if self.runs else 0.0


@dataclass(frozen=True)
class ReportFiles:
    """What `write_report` wrote."""

    markdown: str
    plots: tuple[str, ...]
    rows: tuple[SummaryRow, ...]


def _stat(values: Sequence[float], q: float) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def summarise(results: Sequence[ResultRow]) -> list[SummaryRow]:
    """Summary rows per (problem set, planner), then per planner over every set."""
    sets = list(dict.fromkeys(r.key.problem_set for r in results))
    planners = list(dict.fromkeys(r.key.planner for r in results))
    rows = []
    for s in [*sets, ALL] if len(sets) > 1 else sets:
        for p in planners:
            rs = [r for r in results if r.key.planner == p and (s == ALL or r.key.problem_set == s)]
            if not rs:
                continue
            solved = [r for r in rs if r.solved]
            times = [r.time for r in solved if r.time is not None]
            lengths = [r.path_length for r in solved if r.path_length is not None]
            checked = [r for r in solved if r.path_valid is not None]
            rows.append(
                SummaryRow(
                    s,
                    p,
                    len(rs),
                    len(solved),
                    sum(bool(r.path_valid) for r in checked),
                    len(checked),
                    _stat(times, 50),
                    _stat(times, 95),
                    _stat(lengths, 50),
                    sum(r.outcome in FAILED for r in rs),
                    sum(r.outcome == Outcome.INVALID_INPUT.label for r in rs),
                )
            )
    return rows


def _fmt_time(t: float) -> str:
    if not np.isfinite(t):
        return "-"
    return f"{t * 1e3:.1f} ms" if t < 1 else f"{t:.2f} s"


def markdown_table(rows: Sequence[SummaryRow]) -> str:
    """The summary as a Markdown table."""
    head = (
        "| problem set | planner | runs | solved | solve rate | re-check pass | median time | "
        "p95 time | median path length | failed | invalid input |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        recheck = f"{r.rechecked_valid}/{r.rechecked}" if r.rechecked else "-"
        length = f"{r.median_length:.2f} rad" if np.isfinite(r.median_length) else "-"
        name = f"**{r.problem_set}**" if r.problem_set == ALL else r.problem_set
        lines.append(
            f"| {name} | {r.planner} | {r.runs} | {r.solved} | {100 * r.solve_rate:.1f} % | "
            f"{recheck} | "
            f"{_fmt_time(r.median_time)} | {_fmt_time(r.p95_time)} | {length} | {r.failed} | "
            f"{r.invalid_input} |"
        )
    return "\n".join(lines) + "\n"


def _grid(n: int) -> tuple[Figure, list[Axes]]:
    """A figure with `n` panels, four to a row (a `Figure` of its own: no pyplot state)."""
    cols = min(4, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(3.6 * cols, 3.2 * rows))
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _panels(results: Sequence[ResultRow]) -> tuple[list[str], list[str]]:
    sets = list(dict.fromkeys(r.key.problem_set for r in results))
    planners = list(dict.fromkeys(r.key.planner for r in results))
    return ([*sets, ALL] if len(sets) > 1 else sets), planners


def _select(results: Sequence[ResultRow], s: str, p: str) -> list[ResultRow]:
    return [r for r in results if r.key.planner == p and (s == ALL or r.key.problem_set == s)]


def _boxplot(
    results: Sequence[ResultRow],
    value: Callable[[ResultRow], float | None],
    ylabel: str,
    title: str,
    path: str,
    *,
    log: bool,
) -> None:
    panels, planners = _panels(results)
    fig, axes = _grid(len(panels))
    for ax, s in zip(axes, panels, strict=True):
        data = []
        for p in planners:
            v = [x for r in _select(results, s, p) if r.solved and (x := value(r)) is not None]
            data.append([x for x in v if not log or x > 0] or [np.nan])
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(planners) + 1), planners, rotation=30, ha="right", fontsize=8)
        if all(np.isnan(d).all() for d in data):
            ax.text(0.5, 0.5, "no solved runs", ha="center", va="center", transform=ax.transAxes)
        elif log:
            ax.set_yscale("log")
        ax.set_title(s, fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, axis="y", which="both", alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _solve_rate_plot(results: Sequence[ResultRow], path: str) -> None:
    panels, planners = _panels(results)
    fig, axes = _grid(len(panels))
    for ax, s in zip(axes, panels, strict=True):
        sel = [r for r in results if s == ALL or r.key.problem_set == s]
        positive = [r.time for r in sel if r.solved and r.time and r.time > 0]
        limit = max(r.timelimit for r in sel)
        lo = min([*positive, limit]) / 2
        t = np.geomspace(max(lo, 1e-4), limit, 200)
        for p in planners:
            rs = _select(results, s, p)
            times = np.array([r.time for r in rs if r.solved and r.time is not None])
            rate = [(times <= x).sum() / len(rs) for x in t]
            ax.plot(t, rate, label=p)
        ax.set_xscale("log")
        ax.set_ylim(0, 1.02)
        ax.set_title(s, fontsize=9)
        ax.set_xlabel("time limit [s]", fontsize=8)
        ax.set_ylabel("solved fraction", fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Solve rate vs time limit")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def write_report(db_path: str, out_dir: str) -> ReportFiles:
    """Write `report.md` and the PNG plots for the database into `out_dir`."""
    results = read_results(db_path)
    meta = read_meta(db_path)
    if not results:
        raise ResultsDatabaseError(db_path, "holds no runs yet")
    os.makedirs(out_dir, exist_ok=True)
    plots = {
        "time_boxplot.png": "Planning time of solved runs (log scale)",
        "solve_rate_vs_time.png": "Solve rate vs time limit",
        "path_length.png": "Length of the returned paths",
    }
    files = {k: os.path.join(out_dir, k) for k in plots}
    _boxplot(
        results,
        lambda r: r.time,
        "planning time [s]",
        plots["time_boxplot.png"],
        files["time_boxplot.png"],
        log=True,
    )
    _solve_rate_plot(results, files["solve_rate_vs_time.png"])
    _boxplot(
        results,
        lambda r: r.path_length,
        "path length [rad]",
        plots["path_length.png"],
        files["path_length.png"],
        log=False,
    )
    rows = summarise(results)
    failures = [r for r in results if r.outcome in FAILED]
    lines = [
        f"# Benchmark report: {meta.get('spec_name', '?')}",
        "",
        f"Database `{os.path.abspath(db_path)}`, spec `{meta.get('spec_path', '?')}`, "
        f"{len(results)} runs. Times are planning times (solve, verification and repair) of the "
        "solved runs; path lengths are of the returned (simplified) paths, joint-space L2; "
        "re-check pass counts the solved paths that passed the independent re-check.",
        "",
        markdown_table(rows),
        *[f"![{title}]({name})\n" for name, title in plots.items()],
    ]
    if failures:
        lines += ["## Failed runs", ""]
        lines += [
            f"- {r.key.problem_set} / {r.key.problem_id} / {r.key.planner} / seed {r.key.seed}: "
            f"{r.outcome}: {r.message}"
            for r in failures[:100]
        ]
        if len(failures) > 100:
            lines.append(f"- ... and {len(failures) - 100} more")
        lines.append("")
    md = os.path.join(out_dir, "report.md")
    with open(md, "w", encoding="utf-8") as f:
        f.write("\n".join(lines))
    return ReportFiles(md, tuple(files.values()), tuple(rows))
