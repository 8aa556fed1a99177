"""Saved viewer pages against their content: page size, the meshes it shows, and their copies.

For each scene, the page `planner plan SCENE --html` writes for a path from the start to
the goal (the robot animated along it, start and goal ghosts): its size; the robot's
distinct mesh files (visual and collision) and the bytes those meshes would take once per
object that shows them; and how many commands and shared payloads the page holds. A page
sized to its content is about its distinct meshes plus meshcat's JavaScript (about 1 MB).
Prints a table; `--json OUT` writes it.

    python scripts/bench_pages.py --json pages.json
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import tempfile
import time
import warnings
from dataclasses import asdict, dataclass

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

from planner.errors import PlannerWarning  # noqa: E402
from planner.io.scene import load_scene  # noqa: E402
from planner.planning.problem import JointGoal  # noqa: E402
from planner.viz import save_html  # noqa: E402

ROOT = os.path.join(os.path.dirname(__file__), "..")
MB = 1e6


@dataclass
class Row:
    scene: str
    objects: int  # visual and collision geometries drawn (robot and two ghosts)
    distinct_mb: float  # the distinct mesh files the page shows
    instances_mb: float  # those meshes once per object that shows them
    page_mb: float
    commands: int
    text_payloads: int  # mesh texts written raw into the page
    seconds: float  # to draw and write the page


def mesh_bytes(models) -> tuple[float, float]:
    """(distinct, per instance) bytes of the mesh files of the geometries of `models`."""
    sizes: dict[str, int] = {}
    total = 0
    for model, copies in models:
        for g in model.geometryObjects:
            if g.meshPath and os.path.isfile(g.meshPath):
                sizes[g.meshPath] = os.path.getsize(g.meshPath)
                total += copies * sizes[g.meshPath]
    return float(sum(sizes.values())), float(total)


def measure(path: str, folder: str) -> Row | None:
    """The page of one scene (None if its goal is not a joint goal)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PlannerWarning)
        problem = load_scene(path).problem
    if not isinstance(problem.goal, JointGoal):
        return None
    robot = problem.robot
    out = os.path.join(folder, os.path.basename(path) + ".html")
    t = time.perf_counter()
    save_html(problem, np.array([problem.start, problem.goal.q]), out)
    seconds = time.perf_counter() - t
    with open(out, encoding="utf-8") as f:
        page = f.read()
    # the robot's visual meshes once, the collision meshes twice (start and goal ghosts)
    distinct, instances = mesh_bytes([(robot.visual_model, 1), (robot.collision_model, 2)])
    return Row(
        scene=os.path.splitext(os.path.basename(path))[0],
        objects=robot.visual_model.ngeoms + 2 * robot.collision_model.ngeoms,
        distinct_mb=round(distinct / MB, 2),
        instances_mb=round(instances / MB, 2),
        page_mb=round(len(page.encode("utf-8")) / MB, 2),
        commands=page.count("plannerCommand("),
        text_payloads=page.count('<script type="text/plain"'),
        seconds=round(seconds, 1),
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenes",
        nargs="+",
        default=sorted(glob.glob(os.path.join(ROOT, "scenes", "*.yaml"))),
        help="scene files (default: the bundled scenes with a joint goal)",
    )
    ap.add_argument("--json", default=None, help="write the table here")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as folder:
        for path in args.scenes:
            row = measure(path, folder)
            if row is not None:
                rows.append(row)
    cols = list(asdict(rows[0])) if rows else []
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        print("| " + " | ".join(str(v) for v in asdict(r).values()) + " |")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump([asdict(r) for r in rows], f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
