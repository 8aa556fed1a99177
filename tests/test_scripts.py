"""The benchmark scripts run end to end and write what they print (tiny runs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from planner.collision.jit import cache_root
from tests.conftest import CHECK_BUDGET, MBM, ROOT, needs_mbm


def _run(script: str, *args: str, out: str) -> object:
    cmd = [sys.executable, os.path.join(ROOT, "scripts", script), "--mbm", MBM, *args]
    done = subprocess.run(
        [*cmd, "--json", out], capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        return json.load(f)


@needs_mbm
def test_bench_compiled_compares_both_planners_and_the_margin_queries(tmp_path):
    report = _run(
        "bench_compiled.py",
        "--problems",
        "table_pick_panda:1",
        "--seeds",
        "3",
        "--states",
        "50",
        out=str(tmp_path / "c.json"),
    )
    explore = report["explore"]["table_pick_panda:1"]
    assert explore["compiled"]["solved"] == explore["ompl"]["solved"] == 3
    margins = report["margins"]["table_pick_panda:1"]
    assert margins["consistent"] == margins["states"] == 50


@needs_mbm
def test_bench_step_runs_every_factor(tmp_path):
    rows = _run(
        "bench_step.py",
        "--scenes",
        "table_pick_panda",
        "--factors",
        "1",
        "2",
        "--per-scene",
        "1",
        "--seeds",
        "1",
        "--time-limit",
        "inf",
        "--check-budget",
        str(CHECK_BUDGET),
        out=str(tmp_path / "s.json"),
    )
    assert [r["factor"] for r in rows] == [1.0, 2.0]
    assert all(r["solved"] == r["runs"] == 1 for r in rows)


def test_bench_checker_compares_the_whole_and_the_open_pair_exact_checks(tmp_path):
    """Baxter alone (no MBM folders): every verdict agrees, open pairs are few."""
    out = str(tmp_path / "k.json")
    none = str(tmp_path / "absent")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_checker.py")]
    cmd += ["--panda", none, "--fetch", none, "--states", "60", "--json", out]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        (row,) = json.load(f)
    assert row["mismatches"] == 0 and row["states"] > 0
    assert row["undecided_whole_us"] >= 0.0 and 0.0 <= row["open_pairs"] < row["pairs"]


def test_bench_ik_side_by_side_with_tracik(tmp_path):
    import pytest

    pytest.importorskip("pytracik")  # the bench extra
    out = str(tmp_path / "ik.json")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_ik.py"), "--peer", "tracik"]
    args = ["--n", "20", "--robot", "panda", "pr2", "--python", "--budget", "0.05", "--json", out]
    done = subprocess.run([*cmd, *args], capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        report = json.load(f)
    for robot in ("panda", "pr2"):
        rows = report["robots"][robot]["rows"]
        assert set(rows) == {"ours", "ours, Python loop", "TRAC-IK Speed"}
        assert rows["ours"]["solved"] >= 15  # time-budgeted: loose, the machine may be loaded
        assert rows["TRAC-IK Speed"]["solved"] >= 5  # its joint limits were set (else none)


@needs_mbm
def test_bench_pose_goals_reports_the_ratio_to_the_joint_goal(tmp_path):
    report = _run(
        "bench_pose_goals.py",
        "--per-scene",
        "1",
        "--strategies",
        "joint",
        "families",
        "--quiet",
        out=str(tmp_path / "p.json"),
    )
    families = report["families"]
    assert families["total"] == 7 and families["invalid_input"] == 0
    assert families["valid"] >= 6
    assert families["paired"] >= 6 and families["median_ratio_to_joint"] > 0


def test_bench_ik_method_table_bounded_by_iterations(tmp_path):
    out = str(tmp_path / "m.json")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_ik.py"), "--n", "20"]
    args = ["--methods", "dls", "pinv", "--iteration-budget", "2000", "--families", "0"]
    done = subprocess.run(
        [*cmd, *args, "--json", out], capture_output=True, text=True, timeout=600, check=False
    )
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        report = json.load(f)
    assert report["iteration_budget"] == 2000 and report["compiled"]
    assert report["methods"]["dls"]["solve_rate"] == 1.0  # iterations, not time: no load


def test_bench_pages_measures_a_page_against_its_meshes(tmp_path):
    out = str(tmp_path / "p.json")
    scene = os.path.join(ROOT, "scenes", "xarm7_divider.yaml")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_pages.py"), "--scenes", scene]
    done = subprocess.run([*cmd, "--json", out], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        (row,) = json.load(f)
    # the ghosts repeat the meshes; the page holds each once (base64: 4/3 of the bytes)
    assert row["scene"] == "xarm7_divider" and row["instances_mb"] > 2 * row["distinct_mb"]
    assert row["page_mb"] < 1.4 * row["distinct_mb"] + 1.5


def test_bench_startup_times_a_warm_run_and_its_phases(tmp_path):
    """Warm runs only (a cold one compiles every kernel): on this process's cache."""
    out = str(tmp_path / "s.json")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_startup.py")]
    cmd += ["--cold", "0", "--repeats", "1", "--warm-cache", str(cache_root()), "--json", out]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        report = json.load(f)
    assert report["cold"] == [] and "solved in" in report["warm"][0]["line"]
    (phases,) = report["phases"]
    assert phases["solved"] is True and phases["plan call"] >= phases["  of which planning"]


def test_bench_constrained_reports_variants_failures_and_the_length_ratio(tmp_path):
    out = str(tmp_path / "k.json")
    cmd = [
        sys.executable,
        os.path.join(ROOT, "scripts", "bench_constrained.py"),
        "--scenes",
        "panda_table_slide",
        "--seeds",
        "1",
        "--spaces",
        "Atlas",
        "--projections",
        "plain",
        "--deltas",
        "default",
        "0.2",
        "--json",
        out,
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        report = json.load(f)
    assert [r["delta"] for r in report["records"]] == ["default", "0.2"]
    for rec in report["records"]:
        assert rec["solved"] + rec["infeasible"] + rec["unsolved"] == rec["runs"] == 1
        assert "median_length_ratio" in rec and "p95_time" in rec
    for run in report["runs"]:
        assert run["unconstrained_length"] is None or run["unconstrained_length"] > 0
        if run["solved"]:
            assert run["length_ratio"] == run["path_length"] / run["unconstrained_length"]


@needs_mbm
def test_bench_peers_rechecks_both_planners(tmp_path):
    import pytest

    python = os.environ.get("ROBOPLAN_PYTHON", "/work/venvs/roboplan/bin/python")
    if not os.path.exists(python):
        pytest.skip("RoboPlan's venv is not installed (pip install roboplan==0.7.0)")
    out = str(tmp_path / "peers.json")
    args = ["--per-scene", "1", "--scenes", "table_pick_panda", "--roboplan-python", python]
    report = _run("bench_peers.py", *args, out=out)
    assert report["ours"]["problems"] == report["roboplan"]["problems"] == 1
    assert report["ours"]["valid"] == 1  # ours is re-checked and must pass
    assert {r["planner"] for r in report["runs"]} == {"ours", "roboplan"}


@needs_mbm
def test_bench_simplify_compares_variants_on_the_same_raw_paths(tmp_path):
    out = str(tmp_path / "simplify.json")
    args = ["--per-scene", "1", "--scenes", "table_pick_panda", "box_panda", "--recheck"]
    args += ["--variants", "{}", '{"max_attempts": 0}']
    report = _run("bench_simplify.py", *args, out=out)
    default, reduce_only = report["variants"]
    assert default["problems"] == reduce_only["problems"] == 2
    assert default["valid"] == reduce_only["valid"] == 2  # certified paths re-check clean
    # shortcuts after the vertex reduction never lengthen a path
    for run in report["runs"]:
        a, b = run["variants"]
        assert a["length"] <= b["length"] + 1e-9


@needs_mbm
def test_constrained_separators_plans_each_variant_and_rechecks_its_paths(tmp_path):
    runs = _run(
        "constrained_separators.py",
        "--problems",
        "1",
        "--cones",
        "2",
        "--without",
        "side_frontB",
        "--time-limit",
        "1",
        out=str(tmp_path / "sep.json"),
    )
    assert [r["variant"] for r in runs] == ["cone 2 deg", "cone 2 deg, without side_frontB"]
    for r in runs:
        assert r["clean"] == r["solved"]  # every solved path passes the re-check
        assert r["solved"] or r["error"]  # a failure says why


def test_bench_robots_plans_each_robot_on_each_scene_and_rechecks(tmp_path):
    out = str(tmp_path / "robots.json")
    cmd = [sys.executable, os.path.join(ROOT, "scripts", "bench_robots.py"), "--robots", "panda"]
    cmd += ["ur5", "--scenes", "table", "--seeds", "1", "--json", out]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert done.returncode == 0, done.stderr[-2000:]
    with open(out) as f:
        report = json.load(f)
    ran = [(r["robot"], r["scene"]) for r in report["runs"]]
    assert ran == [("panda", "table"), ("ur5", "table")]
    for r in report["runs"]:
        assert r["valid"] == r["solved"]  # every solved path passes the re-check
    rows = {(t["robot"], t["scene"]) for t in report["table"]}
    assert rows == {("panda", "table"), ("ur5", "table"), ("panda", "all"), ("ur5", "all")}
