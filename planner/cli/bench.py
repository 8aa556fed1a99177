"""`planner bench`: run an experiment spec into a Planner Arena database (resumable)."""

from __future__ import annotations

import argparse
import os
import signal
import sys

from planner.bench import EXECUTORS, load_spec, run_experiment
from planner.cli._common import check_output_file


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `bench` sub-command."""
    p = sub.add_parser(
        "bench",
        help="run a batch planning experiment",
        description="Run every problem x planner configuration x seed of SPEC (see "
        "docs/bench-spec.md) into an SQLite database in the Planner Arena schema. Runs are "
        "committed one by one: run the same command again to resume after an interruption. "
        "Exit code 2 when every run written had an invalid input (start, goal, scene).",
    )
    p.add_argument("spec", help="experiment spec YAML")
    p.add_argument(
        "--out",
        required=True,
        help="results database (SQLite), created or resumed (missing folders are made)",
    )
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
    check_output_file(args.out, "--out")
    spec = load_spec(args.spec)
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    signal.signal(signal.SIGTERM, _interrupt)  # like Ctrl-C: stop workers, keep what is written
    s = run_experiment(
        spec,
        args.out,
        workers=args.workers,
        executor=args.executor,
        address=args.address,
        progress=not args.quiet,
    )
    invalid = f", {s.invalid} invalid input{'s' if s.invalid != 1 else ''}" if s.invalid else ""
    print(
        f"{args.out}: {s.total} runs in the grid, {s.already_done} already done, "
        f"{s.written} written "
        f"({s.solved} solved{invalid}, {s.failed} failed) in {s.wall_time:.1f} s",
        file=sys.stderr,
    )
    if s.invalid:
        print(f"planner bench: first invalid input: {s.first_invalid}", file=sys.stderr)
    return 2 if s.written and s.invalid == s.written else 0
