"""`planner plan` imports only what it runs: no viewer, bench, plots, mesh or cloud tools.

A fresh process runs the command and reports which of those modules it loaded. (numba
itself imports the top-level `scipy` package; scipy's subpackages are what cost.)
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

from tests.conftest import BOUNDED_ARGS, ROOT, SCENES

# modules `planner plan` needs only on request (--html, --velocity-plot, .pcd clouds, a
# robot without shipped sphere covers) or never (bench, report, view)
UNUSED = (
    "planner.viz",
    "planner.bench",
    "planner.collision.sphere_cover",
    "matplotlib",
    "meshcat",
    "IPython",
    "tornado",
    "scipy.linalg",  # numba's array maths probes BLAS with it at import (jit skips that)
    "scipy.ndimage",
    "scipy.spatial",
    "scipy.sparse",
    "trimesh",
    "ray",
    "pypcd4",
)

RUN = """
import json, sys
from planner.cli import main
code = main(sys.argv[1:])
loaded = sorted(m for m in sys.modules if any(m == u or m.startswith(u + ".") for u in {unused}))
print(json.dumps({{"code": code, "loaded": loaded}}))
"""


def _modules_of(*argv: str) -> dict:
    env = {**os.environ, "PYTHONPATH": ROOT}
    done = subprocess.run(
        [sys.executable, "-c", RUN.format(unused=UNUSED), *argv],
        capture_output=True,
        text=True,
        env=env,
        cwd=ROOT,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return json.loads(done.stdout.splitlines()[-1])


def test_plan_imports_no_viewer_bench_plots_or_mesh_tools(tmp_path):
    out = tmp_path / "r.json"
    argv = ["plan", os.path.join(SCENES, "panda_shelf.yaml"), *BOUNDED_ARGS, "--json", str(out)]
    report = _modules_of(*argv)
    assert report["code"] == 0 and json.loads(out.read_text())["solved"] is True
    assert report["loaded"] == []


def test_the_viewer_is_imported_when_a_page_is_asked_for(tmp_path):
    """The check above can fail: --html loads the viewer."""
    page = tmp_path / "p.html"
    argv = ["plan", os.path.join(SCENES, "panda_shelf.yaml"), *BOUNDED_ARGS, "--html", str(page)]
    report = _modules_of(*argv)
    assert report["code"] == 0 and page.exists()
    assert "planner.viz" in report["loaded"] and "meshcat" in report["loaded"]
