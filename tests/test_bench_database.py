"""The results database: OMPL's own Planner Arena schema, one transaction per run, no duplicates."""

from __future__ import annotations

import ast
import dataclasses
import glob
import os
import shutil
import sqlite3
import textwrap

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.tools as ot
import pytest

from planner.bench import expand_sources, load_spec
from planner.bench.database import ResultsDB, read_results
from planner.bench.experiment import run_tasks
from planner.bench.problems import ProblemLoader
from planner.bench.report import FAILED, summarise, write_report
from planner.bench.runs import OUTCOME_OF_STATUS, STATUS_ENUM, Outcome, RunRecord, execute_run
from planner.cli import main
from planner.errors import ResultsDatabaseError
from planner.planning import PlanStatus
from tests.conftest import ROOT

DATA = os.path.join(ROOT, "tests", "data")


def columns(conn: sqlite3.Connection, table: str) -> dict[str, str]:
    return {row[1]: row[2] for row in conn.execute(f"PRAGMA table_info({table})")}


@pytest.fixture(scope="module")
def ompl_reference_db(tmp_path_factory) -> str:
    """A database written by OMPL itself: ompl.tools.Benchmark, then readBenchmarkLog."""
    space = ob.RealVectorStateSpace(2)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0.0)
    bounds.setHigh(1.0)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: s[0] < 0.4 or s[0] > 0.6 or s[1] > 0.8)
    start, goal = space.allocState(), space.allocState()
    start[0], start[1], goal[0], goal[1] = 0.1, 0.1, 0.9, 0.1
    ss.setStartAndGoalStates(start, goal)
    bench = ot.Benchmark(ss, "reference")
    bench.addPlanner(og.RRTConnect(ss.getSpaceInformation()))
    request = ot.Request(0.5, 256.0, 2)
    request.displayProgress = False
    request.saveConsoleOutput = False  # else OMPL writes a .console file into the cwd
    bench.benchmark(request)
    folder = tmp_path_factory.mktemp("ompl")
    log, db = str(folder / "ref.log"), str(folder / "ref.db")
    bench.saveResultsToFile(log)
    ot.readBenchmarkLog(db, [log], False)
    return db


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    folder = tmp_path_factory.mktemp("spec")
    path = folder / "spec.yaml"
    path.write_text(
        textwrap.dedent(f"""\
        name: db-test
        problems:
          - scenes: {DATA}/bench_table.yaml
          - scenes: {DATA}/bench_blocked_start.yaml
        planners: [RRTConnect, {{planner: RRTConnect, settings: {{range: 0.5}}}}]
        seeds: [0, 1]
        time_limit: 2
        simplify_time: 0.3
        clearance: true
        """)
    )
    return load_spec(str(path))


@pytest.fixture(scope="module")
def records(spec):
    """Real records: the spec's tasks executed in this process (no workers)."""
    loader = ProblemLoader()
    return [execute_run(t, loader) for t in run_tasks(spec, expand_sources(spec))]


@pytest.fixture(scope="module")
def filled_db(tmp_path_factory, spec, records) -> str:
    path = str(tmp_path_factory.mktemp("db") / "results.db")
    db = ResultsDB(path, spec, expand_sources(spec))
    for r in records:
        assert db.add(r)
    db.close()
    return path


def test_schema_holds_what_ompl_writes(ompl_reference_db, filled_db):
    ref = sqlite3.connect(ompl_reference_db)
    ours = sqlite3.connect(filled_db)
    for table in ("experiments", "plannerConfigs", "runs", "progress", "enums"):
        theirs = columns(ref, table)
        mine = columns(ours, table)
        assert theirs, table
        missing = {c: t for c, t in theirs.items() if mine.get(c) != t}
        assert not missing, f"{table}: OMPL's columns missing or typed differently: {missing}"
    # Planner Arena reads runs.columns[3:] as attributes, experiments.columns[12:] as parameters
    assert list(columns(ours, "runs"))[:3] == ["id", "experimentid", "plannerid"]
    assert list(columns(ours, "experiments")) == list(columns(ref, "experiments"))
    ref_enum = ref.execute("SELECT value, description FROM enums WHERE name = 'status'").fetchall()
    assert [d for _, d in sorted(ref_enum)][:8] == list(STATUS_ENUM[:8])
    for ours_col in ("problem_id", "seed", "path_valid_rechecked", "validity_checks"):
        assert ours_col in columns(ours, "runs")


def test_ompl_views_run_on_our_database(filled_db, tmp_path):
    copy = str(tmp_path / "copy.db")
    shutil.copy(filled_db, copy)
    ot.computeViews(copy, False)
    conn = sqlite3.connect(copy)
    best = conn.execute(
        "SELECT e.name, avg_solved FROM bestPlannerConfigsPerExperiment b JOIN experiments e"
        " ON e.id = b.experimentid"
    ).fetchall()
    assert sorted(best) == [("bench_blocked_start", 0.0)] * 2 + [("bench_table", 1.0)] * 2
    names = {n for (n,) in conn.execute("SELECT name FROM plannerConfigs")}
    assert names == {"geometric_RRTConnect", "geometric_RRTConnect(range=0.5)"}


def test_records_round_trip(filled_db, records):
    rows = {r.key: r for r in read_results(filled_db)}
    assert len(rows) == len(records) == 8
    for rec in records:
        row = rows[rec.key]
        assert row.solved == rec.solved and row.outcome == rec.outcome.label
        np.testing.assert_array_equal(row.path, rec.path if rec.path.size else np.zeros((0,)))
        if rec.key.problem_id == "bench_blocked_start":
            assert rec.outcome is Outcome.INVALID_START and "start is in collision" in row.message
        else:
            assert rec.solved and row.path_valid is True and row.time > 0
            assert row.path.shape[1] == 7 and row.validity_checks > 0
    conn = sqlite3.connect(filled_db)
    status = dict(conn.execute("SELECT problem_id, status FROM runs"))
    assert status == {"bench_table": 6, "bench_blocked_start": 1}
    assert conn.execute("SELECT runcount, timelimit FROM experiments").fetchall() == [(2, 2.0)] * 2
    clearances = conn.execute(
        "SELECT solution_clearance, simplified_solution_clearance, solution_smoothness FROM runs"
        " WHERE solved"
    ).fetchall()
    assert len(clearances) == 4 and all(a > 0 and b > 0 and s >= 0 for a, b, s in clearances)


def test_a_run_is_written_once(filled_db, spec, records, tmp_path):
    copy = str(tmp_path / "again.db")
    shutil.copy(filled_db, copy)
    db = ResultsDB(copy, spec, expand_sources(spec))
    assert db.done_keys() == {r.key for r in records}
    assert not db.add(records[0])
    db.close()
    assert sqlite3.connect(copy).execute("SELECT COUNT(*) FROM runs").fetchone() == (8,)
    assert sqlite3.connect(copy).execute("SELECT COUNT(*) FROM runDetails").fetchone() == (8,)


def test_another_spec_or_file_is_refused(filled_db, spec, tmp_path):
    other = tmp_path / "other.yaml"
    other.write_text(open(spec.path).read().replace("seeds: [0, 1]", "seeds: [0, 1, 2]"))
    with pytest.raises(ResultsDatabaseError, match="holds results of another spec"):
        ResultsDB(filled_db, load_spec(str(other)), [])
    plain = str(tmp_path / "plain.db")
    sqlite3.connect(plain).execute("CREATE TABLE t (x)")
    with pytest.raises(ResultsDatabaseError, match="not a planner bench database"):
        ResultsDB(plain, spec, [])
    junk = tmp_path / "junk.db"
    junk.write_text("not sqlite at all " * 100)
    with pytest.raises(ResultsDatabaseError, match="not a usable SQLite database"):
        ResultsDB(str(junk), spec, [])


def test_report_tables_and_plots(filled_db, records, tmp_path):
    files = write_report(filled_db, str(tmp_path / "report"))
    text = open(files.markdown).read()
    rows = {(r.problem_set, r.planner): r for r in summarise(read_results(filled_db))}
    table = rows[("bench_table", "RRTConnect")]
    solved = [
        r for r in records if r.key.problem_id == "bench_table" and r.key.planner == "RRTConnect"
    ]
    assert (table.runs, table.solved, table.rechecked_valid) == (2, 2, 2)
    assert table.median_time == pytest.approx(np.median([r.time for r in solved]))
    assert rows[("bench_blocked_start", "RRTConnect")].solved == 0
    assert "| bench_table | RRTConnect | 2 | 2 | 100.0 % | 2/2 |" in text
    assert "| bench_blocked_start | RRTConnect | 2 | 0 | 0.0 % | - |" in text
    assert "| **all** | RRTConnect | 4 | 2 | 50.0 % |" in text
    for png in files.plots:
        with open(png, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
        assert os.path.getsize(png) > 10_000
        assert os.path.basename(png) in text


def test_report_cli_errors(tmp_path, capsys):
    assert main(["report", str(tmp_path / "none.db"), "--out", str(tmp_path / "r")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_every_plan_status_has_its_own_outcome():
    assert set(OUTCOME_OF_STATUS) == set(PlanStatus), "a PlanStatus without an Outcome"
    outcomes = list(OUTCOME_OF_STATUS.values())
    assert len(set(outcomes)) == len(outcomes)
    assert not any(o.failed for o in outcomes), "a planner verdict is not a failed run"
    assert OUTCOME_OF_STATUS[PlanStatus.NO_GOAL] is Outcome.NO_GOAL


def test_every_outcome_has_a_status_and_a_label():
    statuses = [o.status for o in Outcome]
    labels = [o.label for o in Outcome]
    assert len(set(statuses)) == len(statuses) and len(set(labels)) == len(labels)
    assert all(0 < s < len(STATUS_ENUM) for s in statuses)
    assert STATUS_ENUM[Outcome.NO_GOAL.status] == "No goal configuration"
    assert FAILED == ("crashed", "killed", "error")


def test_a_run_without_a_goal_configuration_is_stored_as_such(filled_db, spec, records, tmp_path):
    copy = str(tmp_path / "no_goal.db")
    shutil.copy(filled_db, copy)
    key = dataclasses.replace(records[0].key, seed=99)
    db = ResultsDB(copy, spec, expand_sources(spec))
    assert db.add(RunRecord(key, Outcome.NO_GOAL, "no IK solution of the pose goal within 2 s"))
    db.close()
    conn = sqlite3.connect(copy)
    assert conn.execute(
        "SELECT r.status, e.description FROM runs r JOIN enums e"
        " ON e.name = 'status' AND e.value = r.status WHERE r.seed = 99"
    ).fetchall() == [(14, "No goal configuration")]
    [row] = [r for r in read_results(copy) if r.key == key]
    assert (row.outcome, row.solved) == ("no_goal", False)


def test_a_database_name_with_uri_characters_is_read(filled_db, tmp_path):
    odd = str(tmp_path / "results ?mode=rwc#1%.db")
    shutil.copy(filled_db, odd)
    assert len(read_results(odd)) == 8
    files = write_report(odd, str(tmp_path / "report"))
    assert "# Benchmark report: db-test" in open(files.markdown).read()
    assert sorted(os.listdir(tmp_path)) == sorted([os.path.basename(odd), "report"])


def test_only_the_database_module_opens_sqlite():
    bench = os.path.join(ROOT, "planner", "bench")
    openers = set()
    for path in glob.glob(os.path.join(bench, "**", "*.py"), recursive=True):
        for node in ast.walk(ast.parse(open(path, encoding="utf-8").read())):
            if (
                isinstance(node, ast.Attribute)
                and node.attr == "connect"
                and isinstance(node.value, ast.Name)
                and node.value.id == "sqlite3"
            ):
                openers.add(os.path.relpath(path, bench))
    assert openers == {"database.py"}
