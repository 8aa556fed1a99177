"""Start-up of `planner plan`: the first run after installation, a warm run, their phases.

Each run is a fresh process. Cold: an empty `$PLANNER_CACHE` (a temporary folder), once
per `--modes` value of `PLANNER_COMPILE` (`planner.cli.first_run`): `now` compiles every
kernel the plan runs before planning; `background` plans at once without them while a
detached job compiles them, which the script waits for (its wall and CPU seconds, from
the job's log line) before the next run. Warm: the same cache again. The baseline is
`python -c "import numpy, pinocchio, ompl"`, the libraries every plan needs. The phases
of a warm run are timed inside one process: the core libraries, numba, the command line's
modules, reading the scene and robot, the plan call (planning, simplifying, and the rest:
the checker, its sphere covers and the cached machine code loaded). Wall and CPU (user +
system) seconds; medians over `--repeats`.

Python's bytecode caching is switched on for the runs (`PYTHONDONTWRITEBYTECODE` unset,
caches under a temporary `PYTHONPYCACHEPREFIX`), as after `pip install`, which compiles it.

    python scripts/bench_startup.py --repeats 3 --cold 1 --json startup.json

`--root` times another checkout of the package (its `planner` first on `PYTHONPATH`),
for a side-by-side comparison; a checkout without `planner.cli.first_run` compiles
in-process in every mode.
"""

from __future__ import annotations

import argparse
import fcntl
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), ".."))
BASELINE = "import numpy, pinocchio, ompl"

# One warm `planner plan` in phases; prints a JSON object of [s] per phase.
PHASES = r"""
import json, sys, time
t = [("start", time.perf_counter())]
def mark(name):
    t.append((name, time.perf_counter()))
import numpy, pinocchio, ompl
mark("core libraries")
import numba
mark("numba")
from planner.cli import build_parser
from planner.cli.plan import load_problem
from planner.planning import plan
mark("command-line modules")
try:
    parser = build_parser("plan")
except TypeError:  # a command line that builds every command's parser
    parser = build_parser()
args = parser.parse_args(["plan", sys.argv[1]])
loaded = load_problem(args)
mark("scene and robot")
result = plan(loaded.problem, loaded.settings)
mark("plan call")
out = {b[0]: b[1] - a[1] for a, b in zip(t, t[1:])}
out["  of which planning"] = result.planning_time
out["  of which simplifying"] = result.simplify_time
out["  of which the rest (checker, code)"] = (
    out["plan call"] - result.planning_time - result.simplify_time
)
out["solved"] = result.solved
print(json.dumps(out))
"""


JOB_DONE = re.compile(r"done in ([\d.]+) s, ([\d.]+) s CPU")


def _env(cache: str, pycache: str, root: str, mode: str = "background") -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PLANNER_CACHE"] = cache
    env["PLANNER_COMPILE"] = mode
    env["PYTHONPYCACHEPREFIX"] = pycache
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return env


def _wait_for_job(cache: str, timeout: float = 1800.0) -> dict[str, float] | None:
    """Wait for the cache's background compile job; its wall and CPU [s], None if none ran."""
    numba = os.path.join(cache, "numba")
    lock, log = os.path.join(numba, "compile-job.lock"), os.path.join(numba, "compile-job.log")
    if not os.path.exists(log):
        return None
    t0 = time.perf_counter()
    with open(lock, "a+") as f:  # the job holds it from before it starts until it is done
        while True:
            try:
                fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
                break
            except OSError:
                if time.perf_counter() - t0 > timeout:
                    raise SystemExit(f"the compile job of {cache} ran past {timeout} s") from None
                time.sleep(0.2)
    waited = time.perf_counter() - t0
    with open(log, encoding="utf-8") as f:
        found = JOB_DONE.search(f.read())
    if found is None:
        raise SystemExit(f"the compile job of {cache} did not finish: see {log}")
    return {"wall": float(found[1]), "cpu": float(found[2]), "waited": waited}


def _timed(cmd: list[str], env: dict[str, str]) -> tuple[float, float, str, str]:
    """Wall and CPU (user + system) seconds of `cmd`, its stdout and stderr."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=ROOT, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr[-2000:]}")
    return wall, cpu, done.stdout, done.stderr


def _median(rows: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in rows)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="scenes/panda_shelf.yaml", help="native scene YAML")
    ap.add_argument("--repeats", type=int, default=3, help="warm runs (and baseline, phases)")
    ap.add_argument("--cold", type=int, default=1, help="cold runs per mode")
    ap.add_argument(
        "--modes",
        nargs="+",
        default=["now", "background"],
        choices=["now", "background"],
        help="PLANNER_COMPILE of the cold runs",
    )
    ap.add_argument("--root", default=ROOT, help="the checkout whose `planner` is timed")
    ap.add_argument(
        "--warm-cache",
        default=None,
        help="the warm runs' $PLANNER_CACHE (default: the last cold run's, else a temporary "
        "one filled by one run)",
    )
    ap.add_argument("--json", default=None, help="write the results here")
    args = ap.parse_args()
    plan_cmd = [sys.executable, "-m", "planner", "plan", args.scene]

    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        pycache = os.path.join(tmp, "pycache")
        # the warm runs reuse the last cold run's cache: one compile fewer
        last = f"cold-{args.cold - 1}-{args.modes[-1]}"
        warm_cache = args.warm_cache or os.path.join(tmp, last)
        if not args.warm_cache and args.cold < 1:
            warm_cache = os.path.join(tmp, "warm-cache")
        warm_env = _env(warm_cache, pycache, args.root)
        _timed([sys.executable, "-c", BASELINE], warm_env)  # bytecode of the libraries
        cold = []
        for k in range(args.cold):
            for mode in args.modes:
                cache = os.path.join(tmp, f"cold-{k}-{mode}")
                wall, cpu, out, err = _timed(plan_cmd, _env(cache, pycache, args.root, mode))
                notice = [line for line in err.splitlines() if "compil" in line]
                row = {"mode": mode, "wall": wall, "cpu": cpu, "line": out.strip()}
                row["notice"] = notice[0] if notice else ""
                row["job"] = _wait_for_job(cache)
                cold.append(row)
        _timed(plan_cmd, _env(warm_cache, pycache, args.root, "now"))  # fills an empty cache
        baseline, warm, phases = [], [], []
        for _ in range(args.repeats):
            wall, cpu, _, _ = _timed([sys.executable, "-c", BASELINE], warm_env)
            baseline.append({"wall": wall, "cpu": cpu})
            wall, cpu, out, _ = _timed(plan_cmd, warm_env)
            warm.append({"wall": wall, "cpu": cpu, "line": out.strip()})
            _, _, out, _ = _timed([sys.executable, "-c", PHASES, args.scene], warm_env)
            phases.append(json.loads(out))

    names = [k for k in phases[0] if k != "solved"]
    modes = [m for m in args.modes if any(c["mode"] == m for c in cold)]
    jobs = {m: [c["job"] for c in cold if c["mode"] == m and c["job"]] for m in modes}
    report = {
        "scene": args.scene,
        "root": args.root,
        "cold": cold,
        "warm": warm,
        "baseline": baseline,
        "phases": phases,
        "median": {
            "cold": {
                m: {
                    "wall": _median([c for c in cold if c["mode"] == m], "wall"),
                    "cpu": _median([c for c in cold if c["mode"] == m], "cpu"),
                    "job_wall": _median(jobs[m], "wall") if jobs[m] else None,
                    "job_cpu": _median(jobs[m], "cpu") if jobs[m] else None,
                }
                for m in modes
            },
            "warm_wall": _median(warm, "wall"),
            "warm_cpu": _median(warm, "cpu"),
            "baseline_wall": _median(baseline, "wall"),
            "baseline_cpu": _median(baseline, "cpu"),
            "phases": {n: _median(phases, n) for n in names},
        },
    }
    m = report["median"]

    def row(name: str, wall: float, cpu: float) -> None:
        print(f"{name:<34} {wall:8.2f} {cpu:8.2f}")

    print(f"planner plan {args.scene}: medians, [s]")
    print(f"{'run':<34} {'wall':>8} {'cpu':>8}")
    for mode, c in m["cold"].items():
        row(f"cold, PLANNER_COMPILE={mode} x{args.cold}", c["wall"], c["cpu"])
        if c["job_wall"] is not None:
            row("  its background compile job", c["job_wall"], c["job_cpu"])
    row(f"warm x{len(warm)}", m["warm_wall"], m["warm_cpu"])
    row("import numpy, pinocchio, ompl", m["baseline_wall"], m["baseline_cpu"])
    row("warm - baseline", m["warm_wall"] - m["baseline_wall"], m["warm_cpu"] - m["baseline_cpu"])
    print("phases of a warm run (wall)")
    for n, v in m["phases"].items():
        print(f"  {n:<36} {v:8.3f}")
    for mode in modes:
        c = next(c for c in cold if c["mode"] == mode)
        print(f"cold run, {mode}: {c['line']}")
        if c["notice"]:
            print(f"  stderr: {c['notice']}")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as f:
            json.dump(report, f, indent=2)
            f.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
