"""Running experiments: worker pool, failures recorded, interrupt and resume, same results."""

from __future__ import annotations

import ast
import glob
import json
import os
import select
import signal
import sqlite3
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from planner.bench import EXECUTORS, load_spec, make_executor, read_results, run_experiment
from planner.errors import ExecutorUnavailable, InvalidValue, UnknownName
from tests.conftest import CHECK_BUDGET, ROOT, default_sigint

DATA = os.path.join(ROOT, "tests", "data")
SHELF = os.path.join(ROOT, "scenes", "panda_shelf.yaml")


def make_spec(folder, text: str, name: str = "spec.yaml"):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return load_spec(str(path))


# Both planners stop at their first solution within a check budget, and simplification is
# bounded by its attempt counts: the time budgets (the workers' kill timers) are far out of
# reach, so no run is cut short by machine load and the same seeds give the same paths.
BASELINE = f"""\
    name: baseline
    problems:
      - scenes: {SHELF}
      - scenes: {DATA}/bench_blocked_start.yaml
    planners: [RRTConnect, BKPIECE1]
    seeds: [0, 1]
    time_limit: 60
    simplify_time: 60
    check_budget: {CHECK_BUDGET}
    """


def outcomes(db: str) -> dict:
    """key -> (outcome, solved, path) of every run."""
    return {r.key: (r.outcome, r.solved, r.path) for r in read_results(db)}


def assert_same_results(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k][:2] == b[k][:2], f"{k}: {a[k][:2]} vs {b[k][:2]}"
        np.testing.assert_array_equal(a[k][2], b[k][2], err_msg=str(k))


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    folder = tmp_path_factory.mktemp("baseline")
    spec = make_spec(folder, BASELINE)
    db = str(folder / "results.db")
    summary = run_experiment(spec, db, workers=2, progress=False)
    return spec, db, summary


def test_pool_records_every_run(baseline):
    spec, db, summary = baseline
    assert (summary.total, summary.written, summary.already_done, summary.failed) == (8, 8, 0, 0)
    rows = read_results(db)
    assert len(rows) == 8
    for r in rows:
        if r.key.problem_set == "panda_shelf":
            assert r.solved and r.path_valid is True and r.path.shape[1] == 7, r
        else:
            assert r.outcome == "invalid_start" and "start is in collision" in r.message
    paths = [r.path for r in rows if r.solved]
    assert not all(np.array_equal(paths[0], p) for p in paths[1:]), (
        "seeds should give different paths"
    )
    workers = {w for (w,) in sqlite3.connect(db).execute("SELECT worker FROM runDetails")}
    assert len(workers) == 2  # two warm workers, each kept for all its runs
    again = run_experiment(spec, db, workers=2, progress=False)
    assert (again.written, again.already_done) == (0, 8)


def test_same_seeds_same_paths_with_one_worker(baseline, tmp_path):
    spec, db, _ = baseline
    one = str(tmp_path / "one.db")
    run_experiment(spec, one, workers=1, progress=False)
    assert_same_results(outcomes(db), outcomes(one))


def test_ray_cluster_gives_the_pool_results(baseline, tmp_path):
    ray = pytest.importorskip("ray")
    spec, db, _ = baseline
    out = str(tmp_path / "ray.db")
    summary = run_experiment(spec, out, workers=2, executor="ray", progress=False)
    assert not ray.is_initialized()  # the executor stops the local cluster it started
    assert summary.written == 8
    assert_same_results(outcomes(db), outcomes(out))
    workers = {w for (w,) in sqlite3.connect(out).execute("SELECT worker FROM runDetails")}
    assert len(workers) == 2  # two warm workers, each kept for all its runs


def test_killed_crashed_and_hung_runs_are_recorded_and_the_rest_goes_on(tmp_path):
    # RRT* plans on after a solution (no cost threshold) until its check budget is spent: an
    # attempt lives for a few tenths of a second, so it is still running when `on_started`
    # signals it, and ends on its budget (solved: 2,000 checks are enough here), not on the
    # time limit, which only sets the hard limit a hung run is killed at.
    spec = make_spec(
        tmp_path,
        f"""\
        problems: [{{scenes: {DATA}/bench_table.yaml}}]
        planners: [RRTstar]
        repeats: 6
        time_limit: 5
        check_budget: 5000
        simplify_time: 0.5
        grace: 2
        """,
    )
    victims: dict[str, object] = {}

    def on_started(event):
        n = len(victims)
        if n == 0:
            os.kill(event.pid, signal.SIGKILL)  # the run's process dies
            victims["attempt"] = event.key
        elif n == 1:
            os.kill(event.pid, signal.SIGSTOP)  # the run's process hangs
            victims["hang"] = event.key
        elif n == 2:
            os.kill(event.worker_pid, signal.SIGKILL)  # the warm worker dies mid-run
            victims["worker"] = event.key

    db = str(tmp_path / "results.db")
    summary = run_experiment(spec, db, workers=2, progress=False, on_started=on_started)
    assert len(victims) == 3 and summary.written == 6 and summary.failed == 3
    rows = {r.key: r for r in read_results(db)}
    assert len(rows) == 6
    assert rows[victims["attempt"]].outcome == "crashed"
    assert "killed by SIGKILL" in rows[victims["attempt"]].message
    assert rows[victims["hang"]].outcome == "killed"
    assert "hard time limit of 7.5 s" in rows[victims["hang"]].message
    assert rows[victims["worker"]].outcome == "crashed"
    assert "worker process was killed by SIGKILL" in rows[victims["worker"]].message
    others = [r for k, r in rows.items() if k not in victims.values()]
    assert len(others) == 3 and all(r.solved and r.path_valid for r in others)
    status = dict(sqlite3.connect(db).execute("SELECT seed, status FROM runs"))
    assert sorted(status.values()) == [6, 6, 6, 7, 7, 11]


# `planner bench` in a child process, with a gate on its records: once `rows` of them are
# committed and every warm worker has started an attempt, it writes the workers' pids to
# the file descriptor `report` and waits for a signal, committing nothing more. The test
# then stops a command that is mid-experiment, in a state it knows exactly.
GATED_BENCH = """
import json, os, signal, sys
import planner.cli.bench as command
from planner.cli import main

report, rows, workers = (int(a) for a in sys.argv[1:4])
run_experiment = command.run_experiment


def gated(*args, **kwargs):
    committed, pids = 0, set()

    def gate():
        if committed >= rows and len(pids) == workers:
            line = json.dumps({"rows": committed, "workers": sorted(pids)}) + "\\n"
            os.write(report, line.encode())
            signal.pause()  # the test's SIGINT raises KeyboardInterrupt here

    def on_record(record):
        nonlocal committed
        committed += 1  # the record is in the database when this is called
        gate()

    def on_started(event):
        pids.add(event.worker_pid)
        gate()

    return run_experiment(*args, on_record=on_record, on_started=on_started, **kwargs)


command.run_experiment = gated  # what `planner bench` calls
sys.exit(main(sys.argv[4:]))
"""


def _rows(db: str) -> dict:
    """(experiment, planner, problem, seed) -> (run id, time) of every stored run."""
    conn = sqlite3.connect(db)
    try:
        return {
            (e, p, pid, seed): (rid, t)
            for rid, e, p, pid, seed, t in conn.execute(
                "SELECT id, experimentid, plannerid, problem_id, seed, time FROM runs"
            )
        }
    finally:
        conn.close()


def _wait_for_line(fd: int, guard: float = 300.0) -> bytes:
    """One line from `fd`, or b"" if the writer exits first (`guard` [s] against a hang)."""
    ready, _, _ = select.select([fd], [], [], guard)
    assert ready, f"nothing on the pipe in {guard:g} s"
    with os.fdopen(fd, "rb") as f:
        return f.readline()


def _wait_for_exit(pidfd: int, guard: float = 60.0) -> bool:
    """True once the process of `pidfd` has exited (`guard` [s] against a hang)."""
    ready, _, _ = select.select([pidfd], [], [], guard)
    return bool(ready)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_interrupted_command_resumes_without_duplicates_or_gaps(tmp_path, sig):
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        textwrap.dedent(f"""\
        problems: [{{scenes: {SHELF}}}]
        planners: [RRTConnect, KPIECE1]
        repeats: 6
        time_limit: 5
        """)
    )
    db = str(tmp_path / "results.db")
    args = ["bench", str(spec), "--out", db, "--workers", "2"]
    r, w = os.pipe()
    proc = subprocess.Popen(
        [sys.executable, "-c", GATED_BENCH, str(w), "2", "2", *args],
        pass_fds=[w],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=default_sigint,
    )
    os.close(w)
    try:
        line = _wait_for_line(r)
        assert line, proc.communicate(timeout=60)[1].decode()
        gate = json.loads(line)
        pidfds = [os.pidfd_open(pid) for pid in gate["workers"]]
        proc.send_signal(sig)
        err = proc.communicate(timeout=60)[1].decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err
    before = _rows(db)
    assert len(before) == gate["rows"] and 2 <= len(before) < 12, "stopped mid-experiment"
    if sig == signal.SIGINT:
        assert "interrupted" in err
    assert len(pidfds) == 2
    for fd in pidfds:
        assert _wait_for_exit(fd), "orphan worker"
        os.close(fd)

    cmd = [sys.executable, "-m", "planner", *args]
    done = subprocess.run(cmd, capture_output=True, timeout=300)
    assert done.returncode == 0, done.stderr.decode()
    assert f"{len(before)} already done" in done.stderr.decode()
    after = _rows(db)
    assert len(after) == 12
    conn = sqlite3.connect(db)
    assert conn.execute("SELECT COUNT(*) FROM runs").fetchone() == (12,)
    assert conn.execute(
        "SELECT COUNT(*) FROM (SELECT DISTINCT experimentid, plannerid, problem_id, seed FROM runs)"
    ).fetchone() == (12,)
    assert conn.execute("SELECT COUNT(*) FROM runDetails").fetchone() == (12,)
    assert all(after[k] == v for k, v in before.items()), "a run written before was changed"
    assert {seed for (_, _, _, seed) in after} == set(range(6))


def test_ray_executor_without_ray(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if not installed
    with pytest.raises(ExecutorUnavailable, match="ray is not installed"):
        make_executor("ray")


def test_executors_by_name():
    assert EXECUTORS == ("local", "ray")
    assert make_executor("local", workers=3).workers == 3
    with pytest.raises(UnknownName, match="'slurm'"):
        make_executor("slurm")
    with pytest.raises(InvalidValue, match="only with --executor ray"):
        make_executor("local", address="auto")
    for bad in (0, -1, True, 1.5):
        with pytest.raises(InvalidValue, match="expected a positive integer"):
            make_executor("local", workers=bad)


def _imports(path: str) -> set[str]:
    """The top-level package of every module that `path` imports."""
    out = set()
    for node in ast.walk(ast.parse(open(path, encoding="utf-8").read())):
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module.split(".")[0])
    return out


def test_only_the_ray_executor_imports_ray():
    bench = os.path.join(ROOT, "planner", "bench")
    importers = {
        os.path.relpath(p, bench)
        for p in glob.glob(os.path.join(bench, "**", "*.py"), recursive=True)
        if "ray" in _imports(p)
    }
    assert importers == {os.path.join("executors", "ray.py")}
