"""The `planner` command line: argument parsing only; every command calls the library.

Exit codes: 0 success; 1 no result (no path in time, no IK solution); 2 bad input, one
line on stderr naming the file, key or value; 3 an internal error (a bug), one line with
a hint to rerun with `--debug`, which prints the traceback; 130 interrupted. Warnings
(`planner.errors.PlannerWarning`: a clamped value, an ignored field) are one line each.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import traceback
import warnings
from typing import Any, NoReturn

from planner import __version__
from planner.errors import InputError, PlannerError, PlannerWarning

# Each name is a module `planner.cli.<name>` with `register(subparsers)`; a module that is
# not there yet is skipped, so commands land one by one.
COMMANDS = ("plan", "ik", "bench", "report", "view", "cartesian")

MESSAGE_LIMIT = 2000  # [characters] of an error line


class _Parser(argparse.ArgumentParser):
    """`ArgumentParser` whose usage errors are one line (exit code 2), as every bad input is."""

    def error(self, message: str) -> NoReturn:
        """Print one line and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(text: object, limit: int = MESSAGE_LIMIT) -> str:
    """`text` with its line breaks folded, cut to `limit` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every available sub-command."""
    parser = _Parser(prog="planner", description="Motion planning for redundant robot arms.")
    parser.add_argument("--version", action="version", version=f"planner {__version__}")
    debug_help = "on an internal error, print the traceback"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"planner.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"planner.cli.{name}":
                continue
            raise
        module.register(sub)
    for command in sub.choices.values():  # `planner plan ... --debug` works too
        command.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help=debug_help
        )
    return parser


def _warning_printer(prog: str):
    """A `warnings.showwarning` that prints each warning as one line on stderr."""

    def show(message: Any, category: type[Warning], *_: Any, **__: Any) -> None:
        kind = "" if issubclass(category, PlannerWarning) else f"{category.__name__}: "
        print(f"{prog}: warning: {kind}{one_line(message)}", file=sys.stderr)

    return show


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `planner` command."""
    args = build_parser().parse_args(argv)
    prog = f"planner {args.command}"
    with warnings.catch_warnings():
        warnings.simplefilter("always", PlannerWarning)  # every input's warnings, every run
        warnings.showwarning = _warning_printer(prog)
        try:
            return int(args.run(args))
        except InputError as e:
            print(f"{prog}: error: {one_line(e)}", file=sys.stderr)
            return 2
        except PlannerError as e:
            print(f"{prog}: {one_line(e)}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
        except Exception as e:  # noqa: BLE001 - a bug: one line, the traceback on request
            if args.debug:
                traceback.print_exc()
            what = one_line(f"{type(e).__name__}: {e}", 500)
            print(
                f"{prog}: internal error: {what} (rerun with --debug for the traceback)",
                file=sys.stderr,
            )
            return 3


if __name__ == "__main__":
    raise SystemExit(main())
