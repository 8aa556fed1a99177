"""The `planner` command line: argument parsing only; every command calls the library.

Exit codes: 0 success; 1 no result (no path in time, no IK solution); 2 bad input, one
line on stderr naming the file, key or value; 3 an internal error (a bug), one line with
a hint to rerun with `--debug`, which prints the traceback; 130 interrupted. Warnings
(`planner.errors.PlannerWarning`: a clamped value, an ignored field) are one line each.
"""

from __future__ import annotations

import argparse
import decimal
import importlib
import re
import sys
import traceback
import warnings
from typing import Any, NoReturn

from planner import __version__
from planner.errors import InputError, PlannerError, PlannerWarning

# Each name is a module `planner.cli.<name>` with `register(subparsers)`; a module that is
# not there yet is skipped, so commands land one by one.
COMMANDS = ("plan", "verify", "ik", "bench", "report", "view", "cartesian")

MESSAGE_LIMIT = 2000  # [characters] of an error line
MAX_INTEGER_DIGITS = 4300  # Python's own limit on int(str)

# A negative number as `float()` writes and reads it: `-1e-05`, `-.5`, `-0.0`, `-inf`, `-nan`.
# argparse's own pattern has no exponent, so it takes `-1e-05` for an option.
NEGATIVE_NUMBER = re.compile(
    r"^-(?:(?:\d[\d_]*\.?[\d_]*|\.\d[\d_]*)(?:e[-+]?\d[\d_]*)?|inf|infinity|nan)$",
    re.IGNORECASE,
)


def number(text: str) -> float:
    """Argparse type of a float: whatever `float()` reads (`1E3`, `-1e-05`, `-0.0`, `inf`)."""
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def integer(text: str) -> int:
    """Argparse type of an integer, also written as a float with an integer value (`1E3`)."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = decimal.Decimal(text.strip())
    except decimal.InvalidOperation:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if (
        not value.is_finite()
        or value.adjusted() >= MAX_INTEGER_DIGITS
        or value != value.to_integral_value()
    ):
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}")
    return int(value)


class _Parser(argparse.ArgumentParser):
    """`ArgumentParser` for every command: numbers as users write them, one-line errors.

    Every option of `type=float` or `type=int` takes the numbers a program prints
    (`number`, `integer`), negative ones included: `--waypoint 0.5 0 0.3 1 0 -1e-05 0`
    is seven numbers. Sub-command parsers are of this class too (`add_subparsers`).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER
        self.register("type", float, number)
        self.register("type", int, integer)

    def error(self, message: str) -> NoReturn:
        """Print one line and exit with code 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def one_line(text: object, limit: int = MESSAGE_LIMIT) -> str:
    """`text` with its line breaks folded, cut to `limit` characters."""
    flat = " ".join(str(text).split())
    return flat if len(flat) <= limit else flat[: limit - 3] + "..."


def chosen_command(argv: list[str]) -> str | None:
    """The sub-command `argv` names (its first word that is not an option), if one of ours."""
    for word in argv:
        if word.startswith("-"):
            continue
        return word if word in COMMANDS else None
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The argument parser with every available sub-command, or with `command` only.

    Each sub-command's module imports what its command runs (the viewer, the bench, plots),
    so `planner plan` parses with the `plan` module alone and imports nothing else.
    """
    parser = _Parser(prog="planner", description="Motion planning for redundant robot arms.")
    parser.add_argument("--version", action="version", version=f"planner {__version__}")
    debug_help = "on an internal error, print the traceback"
    parser.add_argument("--debug", action="store_true", help=debug_help)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS if command is None else (command,):
        try:
            module = importlib.import_module(f"planner.cli.{name}")
        except ModuleNotFoundError as e:
            if e.name == f"planner.cli.{name}":
                continue
            raise
        module.register(sub)
    for command_parser in sub.choices.values():  # `planner plan ... --debug` works too
        command_parser.add_argument(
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
    words = sys.argv[1:] if argv is None else argv
    args = build_parser(chosen_command(words)).parse_args(words)
    args.argv = list(words)  # for a command that restarts itself (`first_run.start_job`)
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
