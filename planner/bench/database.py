"""The results database: SQLite in the Planner Arena schema, written one run per transaction.

Tables `experiments`, `plannerConfigs`, `runs`, `progress` and `enums` have the columns
OMPL's `ompl_benchmark_statistics.py` creates (run properties named as OMPL's
Benchmark names them, spaces as underscores, typed REAL / INTEGER / BOOLEAN / ENUM), so
the file opens in Planner Arena. One experiment is one problem set; one planner config
is one labelled configuration. Our own run columns: `problem_id`, `seed`,
`path_valid_rechecked`, `validity_checks` (and a few more); the returned paths and
failure reasons sit in `runDetails`, the spec in `benchMeta`.

A unique index on (experiment, planner config, problem, seed) makes a resumed
experiment skip what is done and never write a run twice.
"""

from __future__ import annotations

import contextlib
import json
import os
import pathlib
import platform
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from planner.bench.problems import ProblemSet
from planner.bench.runs import STATUS_ENUM, Outcome, RunKey, RunRecord
from planner.bench.spec import ExperimentSpec
from planner.errors import ResultsDatabaseError

# (column, type): OMPL's run properties first, then ours.
RUN_COLUMNS: tuple[tuple[str, str], ...] = (
    ("time", "REAL"),
    ("memory", "REAL"),
    ("status", "ENUM"),
    ("solved", "BOOLEAN"),
    ("approximate_solution", "BOOLEAN"),
    ("approx_goal_distance", "REAL"),
    ("solution_difference", "REAL"),
    ("solution_length", "REAL"),
    ("solution_smoothness", "REAL"),
    ("solution_clearance", "REAL"),
    ("solution_segments", "INTEGER"),
    ("correct_solution", "BOOLEAN"),
    ("correct_solution_strict", "BOOLEAN"),
    ("simplification_time", "REAL"),
    ("simplified_solution_length", "REAL"),
    ("simplified_solution_smoothness", "REAL"),
    ("simplified_solution_clearance", "REAL"),
    ("simplified_solution_segments", "INTEGER"),
    ("simplified_correct_solution", "BOOLEAN"),
    ("simplified_correct_solution_strict", "BOOLEAN"),
    ("valid_segment_fraction", "REAL"),
    ("graph_states", "INTEGER"),
    ("graph_motions", "INTEGER"),
    # ours
    ("problem_id", "VARCHAR(512)"),
    ("seed", "INTEGER"),
    ("path_valid_rechecked", "BOOLEAN"),
    ("validity_checks", "INTEGER"),
    ("solve_time", "REAL"),
    ("repaired_segments", "INTEGER"),
    ("wall_time", "REAL"),
)

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS experiments
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL, timelimit REAL,
    memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024),
    cpuinfo TEXT, date DATETIME, seed VARCHAR(24), setup TEXT);
CREATE TABLE IF NOT EXISTS plannerConfigs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums
    (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs
    (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    {", ".join(f"{c} {t}" for c, t in RUN_COLUMNS)},
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress
    (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE UNIQUE INDEX IF NOT EXISTS runs_problem_planner_seed
    ON runs (experimentid, plannerid, problem_id, seed);
CREATE TABLE IF NOT EXISTS runDetails
    (runid INTEGER PRIMARY KEY, outcome VARCHAR(32), message TEXT, worker VARCHAR(256),
    joint_names TEXT, path TEXT,
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS benchMeta (key VARCHAR(64) PRIMARY KEY, value TEXT);
"""

PLANNER_PREFIX = "geometric_"  # as OMPL's Benchmark names geometric planners


def open_database(path: str, *, writable: bool = False) -> sqlite3.Connection:
    """The one way bench code opens a results database.

    Read-only (the default) needs the file to exist (`ResultsDatabaseError` otherwise)
    and never creates or changes it. `writable` creates the file if needed and gives an
    autocommit connection (the caller writes explicit transactions) with foreign keys on.
    SQLite errors from the queries are left to the caller, which knows what it was reading.
    """
    if writable:
        conn = sqlite3.connect(path, isolation_level=None)
        conn.execute("PRAGMA foreign_keys = ON")
        return conn
    if not os.path.isfile(path):
        raise ResultsDatabaseError(path, "file not found")
    # A URI, so SQLite opens it read-only; as_uri() escapes '?', '#' and '%' in the name.
    uri = pathlib.Path(os.path.abspath(path)).as_uri() + "?mode=ro"
    return sqlite3.connect(uri, uri=True)


@contextlib.contextmanager
def reading(path: str) -> Iterator[sqlite3.Connection]:
    """A read-only connection, closed afterwards; SQLite errors inside say which file."""
    conn = open_database(path)
    try:
        yield conn
    except sqlite3.DatabaseError as e:
        raise ResultsDatabaseError(path, f"not a planner bench database ({e})") from None
    finally:
        conn.close()


def read_meta(path: str) -> dict[str, str]:
    """The `benchMeta` table: the spec's fingerprint, name, path and text."""
    with reading(path) as conn:
        return dict(conn.execute("SELECT key, value FROM benchMeta"))


def _version() -> str:
    try:
        return f"OMPL {version('ompl')} (planner {version('planner')})"
    except PackageNotFoundError:
        return "OMPL 0.0.0"


def _cpuinfo() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            models = [line.split(":", 1)[1].strip() for line in f if line.startswith("model name")]
    except OSError:
        models = []
    name = models[0] if models else platform.processor()
    return f"{name} x {os.cpu_count()}"


class ResultsDB:
    """A results database opened for one spec: creates it, or checks it belongs to the spec."""

    def __init__(self, path: str, spec: ExperimentSpec, sets: Iterable[ProblemSet]):
        self.path = path
        with open(spec.path, encoding="utf-8") as f:
            self._spec_text = f.read()
        try:
            self.conn = open_database(path, writable=True)
            new = self._check_belongs(spec)
            with self._transaction():
                if new:
                    for statement in _SCHEMA.split(";"):
                        if statement.strip():
                            self.conn.execute(statement)
                    self._write_meta(spec)
                    self.conn.executemany(
                        "INSERT INTO enums VALUES (?, ?, ?)",
                        [("status", i, d) for i, d in enumerate(STATUS_ENUM)],
                    )
                self.experiment_ids = {s.name: self._experiment(spec, s) for s in sets}
                self.planner_ids = {
                    c.label: self._planner(PLANNER_PREFIX + c.label, c.settings_text(spec))
                    for c in spec.planners
                }
        except sqlite3.DatabaseError as e:
            raise ResultsDatabaseError(path, f"not a usable SQLite database ({e})") from None

    @contextlib.contextmanager
    def _transaction(self) -> Iterator[None]:
        """BEGIN ... COMMIT, or ROLLBACK if the block raises."""
        self.conn.execute("BEGIN IMMEDIATE")
        try:
            yield
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise
        self.conn.execute("COMMIT")

    def _check_belongs(self, spec: ExperimentSpec) -> bool:
        """True if the file is new (no tables); raise if it holds anything but this spec's runs."""
        tables = {
            r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
        }
        if not tables:
            return True
        if "benchMeta" not in tables:
            raise ResultsDatabaseError(
                self.path, "not a planner bench database (no benchMeta table)"
            )
        meta = dict(self.conn.execute("SELECT key, value FROM benchMeta"))
        if meta.get("spec_fingerprint") != spec.fingerprint:
            raise ResultsDatabaseError(
                self.path,
                f"holds results of another spec ('{meta.get('spec_name')}' from "
                f"{meta.get('spec_path')}); "
                "resume with that spec unchanged, or write to a new --out",
            )
        return False

    def _write_meta(self, spec: ExperimentSpec) -> None:
        meta = {
            "spec_fingerprint": spec.fingerprint,
            "spec_name": spec.name,
            "spec_path": spec.path,
            "spec_text": self._spec_text,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        }
        self.conn.executemany("INSERT INTO benchMeta VALUES (?, ?)", meta.items())

    def _experiment(self, spec: ExperimentSpec, s: ProblemSet) -> int:
        row = self.conn.execute("SELECT id FROM experiments WHERE name = ?", (s.name,)).fetchone()
        if row:
            return int(row[0])
        setup = f"{s.description}\n\nspec {spec.path}:\n{self._spec_text}"
        cur = self.conn.execute(
            "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, "
            "hostname, cpuinfo, date, seed, setup) VALUES (?, 0, ?, 0, ?, ?, ?, ?, ?, ?, ?)",
            (
                s.name,
                max(c.time_limit for c in spec.planners),
                len(s.problems) * len(spec.seeds),
                _version(),
                socket.gethostname(),
                _cpuinfo(),
                time.strftime("%Y-%m-%dT%H:%M:%S"),
                ",".join(str(x) for x in spec.seeds)[:24],
                setup,
            ),
        )
        assert cur.lastrowid is not None  # set by every INSERT
        return cur.lastrowid

    def _planner(self, name: str, settings: str) -> int:
        row = self.conn.execute(
            "SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?", (name, settings)
        ).fetchone()
        if row:
            return int(row[0])
        cur = self.conn.execute(
            "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (name, settings)
        )
        assert cur.lastrowid is not None  # set by every INSERT
        return cur.lastrowid

    def done_keys(self) -> set[RunKey]:
        """Keys of the runs already recorded (whatever their outcome)."""
        sets = {v: k for k, v in self.experiment_ids.items()}
        planners = {v: k for k, v in self.planner_ids.items()}
        out = set()
        for e, p, pid, seed in self.conn.execute(
            "SELECT experimentid, plannerid, problem_id, seed FROM runs"
        ):
            if e in sets and p in planners:
                out.add(RunKey(sets[e], pid, planners[p], int(seed)))
        return out

    def add(self, rec: RunRecord) -> bool:
        """Write one run in its own transaction; False if that run was already there."""
        values = _run_values(rec)
        cols = ["experimentid", "plannerid", *values]
        row = [
            self.experiment_ids[rec.key.problem_set],
            self.planner_ids[rec.key.planner],
            *values.values(),
        ]
        with self._transaction():
            cur = self.conn.execute(
                f"INSERT INTO runs ({', '.join(cols)}) VALUES ({', '.join('?' * len(cols))}) "
                "ON CONFLICT DO NOTHING",
                row,
            )
            if cur.rowcount == 0:
                return False
            path = rec.path.tolist() if rec.path.size else []
            self.conn.execute(
                "INSERT INTO runDetails VALUES (?, ?, ?, ?, ?, ?)",
                (
                    cur.lastrowid,
                    rec.outcome.label,
                    rec.message,
                    rec.worker,
                    json.dumps(list(rec.joint_names)),
                    json.dumps(path),
                ),
            )
            self.conn.execute(
                "UPDATE experiments SET totaltime = totaltime + ? WHERE id = ?",
                (rec.wall_time or 0.0, self.experiment_ids[rec.key.problem_set]),
            )
        return True

    def close(self) -> None:
        """Close the connection (every written run is already committed)."""
        self.conn.close()


def _run_values(rec: RunRecord) -> dict[str, object]:
    solved = rec.outcome is Outcome.SOLVED
    return {
        "time": rec.time,
        "memory": rec.memory,
        "status": rec.outcome.status,
        "solved": int(solved),
        "approximate_solution": 0 if solved else None,
        "approx_goal_distance": 0.0 if solved else None,
        "solution_difference": 0.0 if solved else None,
        "solution_length": rec.solution_length,
        "solution_smoothness": rec.solution_smoothness,
        "solution_clearance": rec.solution_clearance,
        "solution_segments": rec.solution_segments,
        "correct_solution": 1 if solved else None,  # verified by plan() at its fine step
        "correct_solution_strict": None,
        "simplification_time": rec.simplify_time,
        "simplified_solution_length": rec.simplified_length,
        "simplified_solution_smoothness": rec.simplified_smoothness,
        "simplified_solution_clearance": rec.simplified_clearance,
        "simplified_solution_segments": rec.simplified_segments,
        "simplified_correct_solution": 1 if solved else None,
        "simplified_correct_solution_strict": None
        if rec.path_valid is None
        else int(rec.path_valid),
        "valid_segment_fraction": None,
        "graph_states": rec.graph_states,
        "graph_motions": rec.graph_motions,
        "problem_id": rec.key.problem_id,
        "seed": rec.key.seed,
        "path_valid_rechecked": None if rec.path_valid is None else int(rec.path_valid),
        "validity_checks": rec.validity_checks,
        "solve_time": rec.solve_time,
        "repaired_segments": rec.repaired_segments,
        "wall_time": rec.wall_time,
    }


@dataclass(frozen=True)
class ResultRow:
    """One stored run, read back for reports and comparisons."""

    key: RunKey
    outcome: str
    solved: bool
    time: float | None
    simplification_time: float | None
    path_length: float | None  # of the returned (simplified) path
    path_valid: bool | None
    validity_checks: int | None
    timelimit: float
    message: str
    path: np.ndarray  # (N, dof)


def read_results(path: str) -> list[ResultRow]:
    """Every run of a results database: problem sets and planners in spec order."""
    with reading(path) as conn:
        rows = conn.execute(
            """SELECT e.name, r.problem_id, p.name, r.seed, d.outcome, r.solved, r.time,
                      r.simplification_time, r.simplified_solution_length, r.path_valid_rechecked,
                      r.validity_checks, e.timelimit, d.message, d.path
               FROM runs r JOIN experiments e ON r.experimentid = e.id
               JOIN plannerConfigs p ON r.plannerid = p.id
               LEFT JOIN runDetails d ON d.runid = r.id
               ORDER BY e.id, p.id, r.problem_id, r.seed"""
        ).fetchall()
    out = []
    for (
        set_name,
        pid,
        planner,
        seed,
        outcome,
        solved,
        t,
        st,
        length,
        valid,
        checks,
        tl,
        msg,
        path_json,
    ) in rows:
        label = planner[len(PLANNER_PREFIX) :] if planner.startswith(PLANNER_PREFIX) else planner
        out.append(
            ResultRow(
                RunKey(set_name, pid, label, int(seed)),
                outcome or "",
                bool(solved),
                t,
                st,
                length,
                None if valid is None else bool(valid),
                checks,
                float(tl),
                msg or "",
                np.array(json.loads(path_json or "[]"), dtype=float),
            )
        )
    return out
