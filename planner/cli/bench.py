"""`planner bench`: run an experiment spec into a Planner Arena database (resumable)."""

from __future__ import annotations

import argparse
import signal
import sys

from planner.bench import EXECUTORS, load_spec, run_experiment


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `bench` sub-command."""
    p = sub.add_parser(
        "bench",
        help="run a batch planning experiment",
        description="Run every problem x planner configuration x seed of SPEC (see "
        "docs/bench-spec.md) into an SQLite database in the Planner Arena schema. Runs are "
        "committed one by one: run the same command again to resume after an interruption.",
    )
    p.add_argument("spec", help="experiment spec YAML")
    p.add_argument("--out", required=True, help="results database (SQLite), created or resumed")
    p.add_argument(
        "--workers", type=int, help="parallel workers (default: one per core / cluster CPU)"
    )
    p.add_argument(
        "--executor",
        choices=EXECUTORS,
        default="local",
        help="local process pool (default) or a Ray cluster (pip install 'planner[ray]')",
    )
    p.add_argument(
        "--address",
        help="Ray cluster address, e.g. auto or ray://host:10001 (default: start a local cluster)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    """Run `planner bench`."""
    spec = load_spec(args.spec)
    signal.signal(signal.SIGTERM, _interrupt)  # like Ctrl-C: stop workers, keep what is written
    s = run_experiment(
        spec,
        args.out,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=not args.quiet,
    )
    print(
        f"{args.out}: {s.total} runs in the grid, {s.already_done} already done, "
        f"{s.written} written "
        f"({s.solved} solved, {s.failed} failed) in {s.wall_time:.1f} s",
        file=sys.stderr,
    )
    return 0
