"""`planner report`: a Markdown summary and PNG plots from a `planner bench` database."""

from __future__ import annotations

import argparse

from planner.bench.report import write_report
from planner.cli._common import check_output_folder


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `report` sub-command."""
    p = sub.add_parser(
        "report",
        help="summarise a bench database",
        description="Write report.md (solve rate, median and p95 time, path length per problem set "
        "and planner) and PNG plots (time box plots, solve rate vs time limit, path length).",
    )
    p.add_argument("database", help="results database written by `planner bench`")
    p.add_argument(
        "--out", required=True, help="folder for report.md and the plots (made if missing)"
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run `planner report`."""
    check_output_folder(args.out, "--out")
    files = write_report(args.database, args.out)
    with open(files.markdown, encoding="utf-8") as f:
        text = f.read()
    start = text.index("| problem set")
    print(text[start : text.index("\n\n", start)])
    print(f"wrote {files.markdown} and {len(files.plots)} plots")
    return 0
