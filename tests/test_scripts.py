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
