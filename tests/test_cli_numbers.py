"""Numbers on the command line as programs print them, in every numeric option of every command.

numpy and Python print `-1e-05`, `1E3`, `-0.0` and `-inf`; argparse on its own takes
`-1e-05` for an option (`--waypoint ... -1e-05 0`: "expected 7 arguments"). Each numeric
option either takes the value or refuses it with a one-line message about the value.
"""

from __future__ import annotations

import argparse
import math

import pytest

from planner.cli import COMMANDS, build_parser

VALUES = ("-1e-05", "1E3", "-0.0", "-inf")
POSE7 = ["0", "0", "0", "0", "0", "0", "1"]
# The least each command needs besides the option under test.
MINIMAL = {
    "plan": ["s.yaml"],
    "ik": ["--robot", "panda", "--frame", "f", "--xyz", "0", "0", "0", "--quat", *POSE7[3:]],
    "bench": ["spec.yaml", "--out", "r.db"],
    "report": ["r.db", "--out", "out"],
    "view": ["s.yaml"],
    "cartesian": ["s.yaml", "--waypoint", *POSE7],
    "verify": ["s.yaml", "--path", "p.json"],
}


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    [sub] = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def _numeric_options() -> list[tuple[str, argparse.Action]]:
    """(command, action) of every option whose type converts text to a number."""
    out = []
    for command, sub in _subparsers(build_parser()).items():
        for action in sub._actions:
            if action.option_strings and action.type not in (None, str):
                out.append((command, action))
    return out


OPTIONS = _numeric_options()


def test_the_minimal_command_lines_cover_every_command():
    assert set(MINIMAL) == set(COMMANDS) == set(_subparsers(build_parser()))
    for command, argv in MINIMAL.items():
        build_parser().parse_args([command, *argv])


def test_the_numeric_options_are_found():
    names = {(c, a.option_strings[-1]) for c, a in OPTIONS}
    for expected in [
        ("cartesian", "--waypoint"),
        ("cartesian", "--max-step"),
        ("plan", "--time-limit"),
        ("plan", "--check-budget"),
        ("plan", "--seed"),
        ("plan", "--velocity-scaling"),
        ("ik", "--xyz"),
        ("ik", "--iteration-budget"),
        ("bench", "--workers"),
        ("view", "--port"),
    ]:
        assert expected in names


@pytest.mark.parametrize("value", VALUES)
@pytest.mark.parametrize(
    "command, action", OPTIONS, ids=[f"{c} {a.option_strings[-1]}" for c, a in OPTIONS]
)
def test_every_numeric_option_takes_printed_numbers_as_values(command, action, value, capsys):
    nargs = action.nargs if isinstance(action.nargs, int) else 1
    option = action.option_strings[-1]
    argv = [command, *MINIMAL[command], option, *[value] * nargs]
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as e:
        assert e.code == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1
        # refused for what the value is, never taken for an option
        assert f"argument {option}" in err and repr(value) in err, err
        assert "expected one argument" not in err and "arguments" not in err, err
        assert action.type is not float, err  # a float option takes all of them
        return
    got = getattr(args, action.dest)
    got = got[-1] if isinstance(action, argparse._AppendAction) else got
    got = got[-1] if nargs > 1 else got
    if action.type is int:
        assert value in ("1E3", "-0.0") and got == int(float(value))
    else:
        assert got == float(value) and math.copysign(1, got) == math.copysign(1, float(value))
