"""Benchmark building sphere covers from scratch: time, peak memory and spheres per robot.

Each robot is built in its own fresh process with an empty `$PLANNER_CACHE` (so numba
compiles the cover code too) and without the shipped covers: every geometry's cover is
computed (`spheres_of_geometry`), as for a robot seen for the first time. The process
reports its wall time (robot loading excluded and shown apart) and its peak resident
memory (`ru_maxrss`, the number `/usr/bin/time -v` prints as "Maximum resident set
size"), and every cover is checked to contain its mesh's vertices.

    python scripts/bench_covers.py ur5 kinova xarm7 baxter /tmp/ur5_robotiq/ur5_robotiq.urdf
    python scripts/bench_covers.py --json covers.json ur5
    PLANNER_CACHE=$(mktemp -d) /usr/bin/time -v python scripts/bench_covers.py --one ur5
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

DEFAULT = ["ur5", "kinova", "xarm7", "baxter"]


def _child(spec: str) -> dict:
    """Build every cover of robot `spec` (a name or a URDF path) in this process."""
    import resource

    import coal
    import numpy as np

    from planner.model.robot import Robot

    t0 = time.perf_counter()
    robot = Robot(spec) if spec.endswith(".urdf") else Robot.from_name(spec)
    t_load = time.perf_counter() - t0
    from planner.collision.sphere_cover import spheres_of_geometry
    from planner.collision.spheres import SphereSettings, mesh_triangles

    settings = SphereSettings()
    geoms = robot.collision_model.geometryObjects
    t1 = time.perf_counter()
    spheres, triangles, slowest, contained = 0, 0, (0.0, ""), True
    for g in geoms:
        tg = time.perf_counter()
        s = spheres_of_geometry(g.geometry, settings)
        dt = time.perf_counter() - tg
        slowest = max(slowest, (dt, g.name))
        spheres += len(s.outer_radii)
        if isinstance(g.geometry, coal.BVHModelBase):
            V, F = mesh_triangles(g.geometry)
            triangles += len(F)
            d = np.full(len(V), np.inf)
            for c, r in zip(s.outer_centres, s.outer_radii, strict=True):
                d = np.minimum(d, np.linalg.norm(V - c, axis=1) - r)
            contained &= bool((d <= 1e-9).all())
    t_build = time.perf_counter() - t1
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB
    return {
        "robot": os.path.basename(spec),
        "geometries": len(geoms),
        "triangles": triangles,
        "spheres": spheres,
        "load_s": round(t_load, 3),
        "build_s": round(t_build, 3),
        "slowest": f"{slowest[1]} {slowest[0]:.2f} s",
        "peak_rss_mb": round(rss, 1),
        "vertices_inside": contained,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("robots", nargs="*", default=DEFAULT, help="names or URDF paths")
    ap.add_argument("--json", metavar="OUT", help="also write the rows as JSON")
    ap.add_argument(
        "--one", metavar="ROBOT", help="build one robot in this process (for /usr/bin/time -v)"
    )
    args = ap.parse_args()
    if args.one:
        print(json.dumps(_child(args.one)))
        return 0
    rows = []
    for spec in args.robots:
        with tempfile.TemporaryDirectory(prefix="covers-") as cache:
            env = dict(os.environ, PLANNER_CACHE=cache)
            t0 = time.perf_counter()
            out = subprocess.run(
                [sys.executable, __file__, "--one", spec],
                env=env,
                capture_output=True,
                text=True,
                check=False,
            )
            wall = time.perf_counter() - t0
        if out.returncode:
            print(out.stderr, file=sys.stderr)
            raise SystemExit(f"{spec}: the cover build failed")
        row = json.loads(out.stdout.strip().splitlines()[-1])
        row["process_s"] = round(wall, 2)
        rows.append(row)
    cols = [
        ("robot", 24), ("geometries", 10), ("triangles", 10), ("spheres", 8), ("load_s", 7),
        ("build_s", 8), ("process_s", 9), ("peak_rss_mb", 11), ("vertices_inside", 15),
        ("slowest", 34),
    ]  # fmt: skip
    print(" ".join(f"{c:>{w}}" for c, w in cols))
    for r in rows:
        print(" ".join(f"{r[c]!s:>{w}}" for c, w in cols))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
