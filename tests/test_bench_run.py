"""Running experiments: worker pool, failures recorded, interrupt and resume, same results."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from planner.bench import load_spec, read_results, run_experiment
from tests.conftest import ROOT, default_sigint

DATA = os.path.join(ROOT, "tests", "data")
SHELF = os.path.join(ROOT, "scenes", "panda_shelf.yaml")


def make_spec(folder, text: str, name: str = "spec.yaml"):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return load_spec(str(path))


BASELINE = f"""\
    name: baseline
    problems:
      - scenes: {SHELF}
      - scenes: {DATA}/bench_blocked_start.yaml
    planners: [RRTConnect, BKPIECE1]
    seeds: [0, 1]
    time_limit: 5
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
    spec = make_spec(
        tmp_path,
        f"""\
        problems: [{{scenes: {DATA}/bench_table.yaml}}]
        planners: [RRTConnect]
        repeats: 6
        time_limit: 1
        simplify_time: 0.5
        grace: 1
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
    assert "hard time limit of 2.5 s" in rows[victims["hang"]].message
    assert rows[victims["worker"]].outcome == "crashed"
    assert "worker process was killed by SIGKILL" in rows[victims["worker"]].message
    others = [r for k, r in rows.items() if k not in victims.values()]
    assert len(others) == 3 and all(r.solved and r.path_valid for r in others)
    status = dict(sqlite3.connect(db).execute("SELECT seed, status FROM runs"))
    assert sorted(status.values()) == [6, 6, 6, 7, 7, 11]


def _bench_workers(parent: int) -> set[int]:
    out = set()
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/status") as f:
                ppid = next(int(line.split()[1]) for line in f if line.startswith("PPid:"))
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except (OSError, StopIteration):
            continue
        if ppid == parent and b"planner.bench.worker" in cmd:
            out.add(int(pid))
    return out


def _rows(db: str) -> dict:
    conn = sqlite3.connect(db, timeout=10)
    try:
        return {
            (e, p, pid, seed): (rid, t)
            for rid, e, p, pid, seed, t in conn.execute(
                "SELECT id, experimentid, plannerid, problem_id, seed, time FROM runs"
            )
        }
    except sqlite3.OperationalError:  # not created yet
        return {}
    finally:
        conn.close()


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
    cmd = [sys.executable, "-m", "planner", "bench", str(spec), "--out", db, "--workers", "2"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, preexec_fn=default_sigint
    )
    deadline = time.monotonic() + 60
    while len(_rows(db)) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    workers = _bench_workers(proc.pid)
    proc.send_signal(sig)
    err = proc.communicate(timeout=30)[1].decode()
    assert proc.returncode == (130 if sig == signal.SIGINT else -signal.SIGKILL), err
    before = _rows(db)
    assert 2 <= len(before) < 12, "the command should have been stopped mid-experiment"
    if sig == signal.SIGINT:
        assert "interrupted" in err
    t0 = time.monotonic()
    while any(os.path.exists(f"/proc/{w}") for w in workers) and time.monotonic() - t0 < 10:
        time.sleep(0.05)
    assert workers and not any(os.path.exists(f"/proc/{w}") for w in workers), "orphan workers"

    done = subprocess.run(cmd, capture_output=True, timeout=120)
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
