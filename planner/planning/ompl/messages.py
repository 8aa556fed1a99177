"""OMPL's log output during a plan, collected instead of printed, and explained once.

OMPL writes its warnings to stderr as they happen: a constrained plan can print the
same chart-sampler line hundreds of times, with no word on what it means for the plan.
`OmplLog` sends OMPL's output to a private file for the length of a block (OMPL's own
`OutputHandlerFile`: the Python bindings cannot subclass `OutputHandler`), then counts the
distinct messages; `explain` turns the known ones into one line naming the cause and the
setting to change.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass

import ompl.util as ou

LEVELS = ("Debug", "Info", "Warning", "Error")
_HEAD = re.compile(r"^(Debug|Info|Warning|Error):\s+(.*)$")
_WHERE = re.compile(r"^\s+at line \d+ in ")


@dataclass(frozen=True)
class OmplMessage:
    """One distinct message OMPL logged, and how often."""

    level: str  # one of LEVELS
    text: str
    count: int


def parse_log(text: str) -> list[OmplMessage]:
    """The distinct messages of OMPL's file output, first-seen order, with their counts."""
    counts: dict[tuple[str, str], int] = {}
    current: list[str] | None = None
    entries: list[list[str]] = []
    for line in text.splitlines():
        head = _HEAD.match(line)
        if head:
            current = [head.group(1), head.group(2).strip()]
            entries.append(current)
        elif current is not None and line.strip() and not _WHERE.match(line):
            current[1] = f"{current[1]} {line.strip()}"
    for level, message in entries:
        counts[(level, message)] = counts.get((level, message), 0) + 1
    return [OmplMessage(level, message, n) for (level, message), n in counts.items()]


class OmplLog:
    """While active, OMPL logs into a private file; `messages` holds what it said.

    Not re-entrant: OMPL keeps one previous handler, restored on exit.
    """

    def __init__(self) -> None:
        self.messages: list[OmplMessage] = []
        self._path = ""
        self._handler: ou.OutputHandlerFile | None = None

    def __enter__(self) -> OmplLog:
        fd, self._path = tempfile.mkstemp(prefix="planner-ompl-", suffix=".log")
        os.close(fd)
        self._handler = ou.OutputHandlerFile(self._path)
        ou.useOutputHandler(self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        ou.restorePreviousOutputHandler()
        self._handler = None  # closes OMPL's file
        try:
            with open(self._path, encoding="utf-8", errors="replace") as f:
                self.messages = parse_log(f.read())
        finally:
            os.unlink(self._path)

    def problems(self) -> list[OmplMessage]:
        """The warnings and errors."""
        return [m for m in self.messages if m.level in ("Warning", "Error")]


@dataclass(frozen=True)
class Advice:
    """What a known OMPL message means on a constraint manifold, and what to change."""

    pattern: str  # a regular expression matched against the message
    what: str  # the message in words
    cause: str
    change: str


# OMPL's constrained spaces (Kingston, Moll and Kavraki, IJRR 2019): the messages of
# AtlasStateSpace / TangentBundleStateSpace (`AtlasStateSampler`, chart creation) and
# of the constrained motion checks. `{rho}` etc. are filled in by `explain`.
ADVICE: tuple[Advice, ...] = (
    Advice(
        r"sampleUniform\(\): Took too long; returning center of a random chart",
        "the chart sampler gave up and used a chart's centre",
        "points sampled within a chart (radius atlas_rho = {rho:.2g}) rarely reach the "
        "manifold within `planning_tolerance` ({tolerance:.2g}) in OMPL's Newton steps: it "
        "curves or narrows (a thin cone or slab) within that radius, or the tolerance is tight",
        "set a smaller `atlas_rho` (e.g. {half_rho:.2g}) or `atlas_exploration`, a looser "
        "`planning_tolerance`, or space Projected; paths stay correct, but explore less",
    ),
    Advice(
        r"sampleUniformNear\(\): Took too long|sampleUniforGaussian\(\): Took too long",
        "the chart sampler could not sample near a state",
        "no point near the state reaches the manifold within its chart",
        "set a smaller `atlas_rho` (e.g. {half_rho:.2g}) or `delta` (now {delta:.2g} rad), "
        "or a looser `planning_tolerance` ({tolerance:.2g})",
    ),
    Advice(
        r"manifold looks degenerate|chart creation failed|Treating singularity as an obstacle",
        "a chart could not be made",
        "the constraint's Jacobian loses rank there (a singular arm pose, or constraints "
        "that restrict the same direction twice)",
        "remove redundant constraint rows, loosen a constraint to a region (a cone, a slab), "
        "or use space Projected, which needs no charts",
    ),
)


def explain(
    messages: Sequence[OmplMessage],
    *,
    space: str,
    rho: float,
    delta: float,
    tolerance: float,
) -> str | None:
    """One line on what OMPL reported during a constrained plan, or None if nothing.

    Known messages come with their cause and what to change, unknown warnings and
    errors are quoted; each with its count.
    """
    values = {"rho": rho, "half_rho": rho / 2, "delta": delta, "tolerance": tolerance}
    known: dict[int, tuple[int, str]] = {}  # advice -> (count, first text)
    unknown: list[OmplMessage] = []
    for message in messages:
        if message.level not in ("Warning", "Error"):
            continue
        for k, advice in enumerate(ADVICE):
            if re.search(advice.pattern, message.text):
                count, text = known.get(k, (0, message.text))
                known[k] = (count + message.count, text)
                break
        else:
            unknown.append(message)
    parts = []
    for k, (count, text) in known.items():
        advice = ADVICE[k]
        parts.append(
            f"{advice.what} ({_times(count)}, OMPL: '{text}'): "
            f"{advice.cause.format(**values)}; {advice.change.format(**values)}"
        )
    parts += [f"OMPL {m.level.lower()} ({_times(m.count)}): '{m.text}'" for m in unknown]
    if not parts:
        return None
    return f"constrained planning in space {space}: " + " | ".join(parts)


def _times(count: int) -> str:
    return f"{count} time{'s' if count > 1 else ''}"


__all__ = ["ADVICE", "Advice", "OmplLog", "OmplMessage", "explain", "parse_log"]
