"""One run read back from a results database (`planner bench`): its path and its problem.

What `read_run` reads: runs(id, problem_id, experimentid, plannerid), experiments(id,
name), plannerConfigs(id, name), runDetails(runid, outcome, joint_names, path) with the
joint names and the path as JSON; `problem_of_run` also reads the spec from
benchMeta(key, value) (keys spec_text, spec_path). The database is opened read-only.
"""

from __future__ import annotations

import json
import os
import sqlite3
from dataclasses import dataclass
from typing import Any

import numpy as np

from planner.bench.database import open_database
from planner.bench.problems import ProblemLoader, expand_sources
from planner.bench.spec import spec_from_mapping
from planner.errors import InvalidValue, ResultsDatabaseError, RunNotFound
from planner.io.scene import load_scene
from planner.io.yamlio import loads_yaml
from planner.planning.problem import Problem


@dataclass(frozen=True)
class StoredRun:
    """One run read back from a results database (`planner bench`): its problem and path."""

    run_id: int
    problem_set: str  # experiments.name
    problem_id: str  # runs.problem_id, unique within the problem set
    planner: str = ""  # plannerConfigs.name
    outcome: str = ""  # runDetails.outcome
    joint_names: tuple[str, ...] | None = None
    path: np.ndarray | None = None  # (N, dof); None if the run returned no path


_RUN_QUERY = """
SELECT r.id, r.problem_id, e.name, p.name, d.outcome, d.joint_names, d.path
FROM runs r LEFT JOIN experiments e ON r.experimentid = e.id
LEFT JOIN plannerConfigs p ON r.plannerid = p.id
LEFT JOIN runDetails d ON d.runid = r.id
WHERE r.id = ?
"""


def read_run(db_path: str | os.PathLike, run_id: int) -> StoredRun:
    """Read run `run_id` of a results database written by `planner bench`."""
    db_path = os.fspath(db_path)
    con = open_database(db_path)
    try:
        row = con.execute(_RUN_QUERY, (int(run_id),)).fetchone()
        if row is None:
            count, lo, hi = con.execute("SELECT COUNT(*), MIN(id), MAX(id) FROM runs").fetchone()
            raise RunNotFound(db_path, int(run_id), count, lo, hi)
    except sqlite3.DatabaseError as e:
        raise ResultsDatabaseError(db_path, f"not a planner results database ({e})") from None
    finally:
        con.close()
    rid, problem_id, problem_set, planner, outcome, names, path = row
    where = f"{db_path}: run {rid}"
    names = _json_column(names, f"{where}: joint names")
    path = _json_column(path, f"{where}: path")
    return StoredRun(
        run_id=int(rid),
        problem_set=str(problem_set or ""),
        problem_id=str(problem_id or ""),
        planner=str(planner or ""),
        outcome=str(outcome or ""),
        joint_names=tuple(str(n) for n in names) if names else None,
        path=np.array(path, dtype=float) if path else None,
    )


def _json_column(value: Any, where: str) -> Any:
    """A JSON column's value (None for NULL or empty)."""
    if value is None or value == "":
        return None
    try:
        return json.loads(value)
    except (TypeError, ValueError) as e:
        raise InvalidValue(where, f"not JSON ({e})") from None


def problem_of_run(db_path: str | os.PathLike, run: StoredRun) -> Problem:
    """The problem a stored run planned for.

    Rebuilt from the experiment spec kept in the database (`benchMeta`): its problem
    sources are expanded as `planner bench` expanded them and the run's problem set and
    problem id looked up. A database without a spec may name a native scene file as the
    problem id (absolute, or relative to the database's folder).
    """
    db_path = os.fspath(db_path)
    meta = _bench_meta(db_path)
    if "spec_text" not in meta:
        return _scene_problem(db_path, run)
    spec_path = meta.get("spec_path", db_path)
    stored = loads_yaml(meta["spec_text"], f"{db_path}: the stored spec of {spec_path}")
    spec = spec_from_mapping(stored, spec_path)
    for problem_set in expand_sources(spec):
        if problem_set.name != run.problem_set:
            continue
        for ref in problem_set.problems:
            if ref.problem_id == run.problem_id:
                return ProblemLoader(cache_size=1).problem(ref, spec.goal)
    raise ResultsDatabaseError(
        db_path,
        f"run {run.run_id}: problem '{run.problem_id}' of set "
        f"'{run.problem_set}' is not in the stored spec's problems",
    )


def _bench_meta(db_path: str) -> dict[str, str]:
    """The database's `benchMeta` table as a mapping (empty if it has none)."""
    con = open_database(db_path)
    try:
        return dict(con.execute("SELECT key, value FROM benchMeta"))
    except sqlite3.DatabaseError:
        return {}
    finally:
        con.close()


def _scene_problem(db_path: str, run: StoredRun) -> Problem:
    """The problem of a run whose problem id is a native scene file (no stored spec)."""
    scene = run.problem_id
    if scene and not os.path.isabs(scene):
        scene = os.path.join(os.path.dirname(os.path.abspath(db_path)), scene)
    if not os.path.isfile(scene):
        raise ResultsDatabaseError(
            db_path,
            f"run {run.run_id}: no experiment spec (benchMeta) "
            f"and problem '{run.problem_id}' is not a scene file",
        )
    return load_scene(scene).problem


__all__ = ["StoredRun", "problem_of_run", "read_run"]
