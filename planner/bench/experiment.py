"""Running an experiment: the grid of runs, minus those already in the database, on an executor."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from planner.bench.database import ResultsDB
from planner.bench.executors import RunStarted, make_executor
from planner.bench.problems import ProblemSet, expand_sources
from planner.bench.progress import Progress
from planner.bench.runs import Outcome, RunKey, RunRecord, RunTask
from planner.bench.spec import ExperimentSpec

# Runs whose problem could not be planned as given: named in the summary, never counted silently.
INVALID_OUTCOMES = frozenset({Outcome.INVALID_INPUT, Outcome.INVALID_START, Outcome.INVALID_GOAL})


@dataclass(frozen=True)
class ExperimentSummary:
    """What one `run_experiment` call did."""

    total: int  # runs in the grid
    already_done: int  # found in the database and skipped
    written: int  # written by this call
    solved: int  # of those written
    failed: int  # of those written: crashed, killed or errored
    wall_time: float  # [s]
    invalid: int = 0  # of those written: invalid input, start or goal
    first_invalid: str = ""  # the message of the first of them


def run_tasks(spec: ExperimentSpec, sets: list[ProblemSet]) -> list[RunTask]:
    """Every run of the grid: problem sets x problems x planner configs x seeds, in that order."""
    tasks = []
    for s in sets:
        for ref in s.problems:
            for config in spec.planners:
                settings_by_seed = {seed: spec.plan_settings(config, seed) for seed in spec.seeds}
                for seed in spec.seeds:
                    tasks.append(
                        RunTask(
                            key=RunKey(s.name, ref.problem_id, config.label, seed),
                            problem=ref,
                            settings=settings_by_seed[seed],
                            goal=spec.goal,
                            recheck=spec.recheck,
                            hard_limit=spec.hard_limit(config),
                            clearance=spec.clearance,
                        )
                    )
    return tasks


def batches(tasks: list[RunTask], workers: int) -> list[list[RunTask]]:
    """Runs grouped by problem (a worker reuses what it built), split so every worker gets work."""
    by_problem: dict[str, list[RunTask]] = {}
    for t in tasks:
        by_problem.setdefault(t.problem.problem_set + "/" + t.problem.problem_id, []).append(t)
    groups = list(by_problem.values())
    pieces = max(1, math.ceil(2 * workers / len(groups))) if groups else 1
    out: list[list[RunTask]] = []
    for g in groups:
        size = math.ceil(len(g) / pieces)
        out.extend(g[i : i + size] for i in range(0, len(g), size))
    return out


def run_experiment(
    spec: ExperimentSpec,
    out: str,
    *,
    workers: int | None = None,
    executor: str = "local",
    address: str | None = None,
    progress: bool = True,
    on_record: Callable[[RunRecord], None] | None = None,
    on_started: Callable[[RunStarted], None] | None = None,
) -> ExperimentSummary:
    """Run the spec's grid into the database `out`, skipping the runs it already holds.

    Each record is committed as soon as it arrives, so an interrupted experiment loses
    only the runs in flight, and calling this again with the same spec resumes it.
    """
    t0 = time.monotonic()
    sets = expand_sources(spec)
    ex = make_executor(executor, workers, address)
    db = ResultsDB(out, spec, sets)
    try:
        done = db.done_keys()
        grid = run_tasks(spec, sets)
        todo = [t for t in grid if t.key not in done]
        bar = Progress(len(grid), len(grid) - len(todo), enabled=progress)
        written = solved = failed = invalid = 0
        first_invalid = ""

        def record(rec: RunRecord) -> None:
            nonlocal written, solved, failed, invalid, first_invalid
            if db.add(rec):
                written += 1
                solved += rec.solved
                failed += rec.outcome.failed
                if rec.outcome in INVALID_OUTCOMES:
                    invalid += 1
                    first_invalid = first_invalid or f"{rec.key.problem_id}: {rec.message}"
            bar.update(rec)
            if on_record is not None:
                on_record(rec)

        bar.show()
        ex.execute(batches(todo, ex.workers or ex.default_workers()), record, on_started)
        bar.show(final=True)
    finally:
        db.close()
        ex.shutdown()
    return ExperimentSummary(
        len(grid),
        len(grid) - len(todo),
        written,
        solved,
        failed,
        time.monotonic() - t0,
        invalid,
        first_invalid,
    )
