"""Compute the sphere covers of example-robot-data's robots and ship them with the package.

Covers are keyed by each geometry's content (`planner.collision.spheres.geometry_key`), so
a shipped cover is used only for exactly the mesh it was computed from; any other robot
(or another release of example-robot-data) gets its covers computed on first use and
cached in `~/.cache/planner`. Run after changing the cover algorithm or its defaults:

    python scripts/build_sphere_cache.py
"""

from __future__ import annotations

import argparse
import os
import time

from planner.collision.sphere_cover import spheres_of_geometry
from planner.collision.spheres import BUNDLED, SphereSettings, geometry_key, write_spheres
from planner.model.erd import erd_robot_names
from planner.model.robot import Robot


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=erd_robot_names(), help="default: all known")
    args = ap.parse_args()
    settings = SphereSettings()
    for name in args.robots:
        t0 = time.perf_counter()
        robot = Robot.from_name(name)
        written = 0
        for g in robot.collision_model.geometryObjects:
            path = os.path.join(BUNDLED, geometry_key(g.geometry, settings) + ".npz")
            if not os.path.isfile(path):
                write_spheres(spheres_of_geometry(g.geometry, settings), path)
                written += 1
        n = robot.collision_model.ngeoms
        print(f"{name}: {n} geometries, {written} covers written, {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
