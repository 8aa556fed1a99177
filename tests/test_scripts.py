"""The benchmark scripts of issue 12 run end to end and write what they print (tiny runs)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tests.conftest import MBM, ROOT, needs_mbm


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
    assert margins["agree"] == margins["states"] == 50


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
