"""`planner view`: watch a scene and a planned path in meshcat, live or as one HTML page."""

from __future__ import annotations

import argparse
import os
import socket
import sys
import time
import warnings
from typing import Any

from planner.bench.stored import problem_of_run, read_run
from planner.cli._common import check_output_file
from planner.errors import InvalidValue, PlannerError, ResultFileError
from planner.io.problems import read_problem
from planner.planning.problem import Problem
from planner.viz import DEFAULT_HOST, is_loopback, load_result_file, path_from_result, show

_SQLITE_MAGIC = b"SQLite format 3\x00"
_DB_SUFFIXES = (".db", ".sqlite", ".sqlite3")


def register(sub: argparse._SubParsersAction) -> None:
    """Add the `view` sub-command."""
    p = sub.add_parser(
        "view",
        help="watch a scene and a planned path in the browser",
        description="Show a scene and, with --path, play a planned path in meshcat: on a live "
        "viewer (its URL is printed; Ctrl-C stops it), or written to one self-contained HTML "
        "page with --html. A results database from `planner bench` plays one run (--run).",
    )
    p.add_argument(
        "source",
        metavar="SCENE.yaml|RESULTS.db",
        help="native scene YAML, or a results database (with --run)",
    )
    p.add_argument("--path", metavar="RESULT.json", help="a `planner plan --json` result to play")
    p.add_argument(
        "--run", dest="run_id", type=int, metavar="ID", help="run id in a results database"
    )
    p.add_argument(
        "--html", metavar="OUT", help="write a self-contained HTML page instead of serving"
    )
    p.add_argument(
        "--host",
        default=DEFAULT_HOST,
        help="address the live viewer listens on (default 127.0.0.1: this machine only)",
    )
    p.add_argument(
        "--port", type=int, help="live viewer port (default: the first free one from 7000)"
    )
    p.add_argument("--duration", type=float, help="[s] playback time (default: about 1 rad/s)")
    p.add_argument("--open", action="store_true", help="open the live page in the default browser")
    p.set_defaults(run=run)


def is_database(path: str) -> bool:
    """True if `path` is an SQLite file (or, when it does not exist, is named like one)."""
    if not os.path.isfile(path):
        return path.lower().endswith(_DB_SUFFIXES)
    try:
        with open(path, "rb") as f:
            return f.read(len(_SQLITE_MAGIC)) == _SQLITE_MAGIC
    except OSError:  # unreadable: the scene reader says so, naming the file
        return False


def load_inputs(args: argparse.Namespace) -> tuple[Problem, dict[str, Any] | None]:
    """(problem, result) from the parsed arguments; result is None without a path to play."""
    if is_database(args.source):
        if args.run_id is None:
            raise InvalidValue("arguments", f"{args.source} is a results database: give --run ID")
        if args.path:
            raise InvalidValue(
                "arguments", "--path plays a result file on a scene, not on a database"
            )
        stored = read_run(args.source, args.run_id)
        problem = problem_of_run(args.source, stored)
        if stored.path is None:
            print(
                f"run {stored.run_id} returned no path ({stored.outcome or 'no outcome'}): "
                "showing the problem only",
                file=sys.stderr,
            )
            return problem, None
        return problem, {"path": stored.path, "joint_names": stored.joint_names}
    if args.run_id is not None:
        raise InvalidValue("arguments", f"--run needs a results database, got {args.source}")
    problem = read_problem(args.source).problem
    if not args.path:
        return problem, None
    result = load_result_file(args.path)
    try:
        path = path_from_result(result, problem.robot)
    except InvalidValue as e:
        raise ResultFileError(args.path, str(e)) from None
    if path is None:
        print(
            f"{args.path} holds no path ({result.get('status', 'not solved')}): showing the "
            "scene only",
            file=sys.stderr,
        )
        return problem, None
    return problem, result


def check_port_free(host: str, port: int) -> None:
    """Raise `InvalidValue` now if the live viewer could not listen on `host`:`port`."""
    if not 0 < port < 65536:
        raise InvalidValue("--port", f"expected a TCP port number (1-65535), got {port}")
    try:
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        with socket.create_server((host, port), family=family):
            pass
    except OSError as e:
        raise InvalidValue(
            "--port", f"cannot listen on {host}:{port} ({e.strerror or e}): choose another port"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Run `planner view`."""
    if args.duration is not None and not args.duration > 0:
        raise InvalidValue(
            "--duration", f"must be a positive number of seconds, got {args.duration}"
        )
    check_output_file(args.html, "--html")
    if args.port is not None and not args.html:
        check_port_free(args.host, args.port)
    problem, result = load_inputs(args)
    if args.html:
        with show(
            problem.robot, problem, result, duration=args.duration, print_url=False
        ) as viewer:
            viewer.save_html(args.html)
        print(f"wrote {args.html}", file=sys.stderr)
        return 0
    if not is_loopback(args.host):
        print(
            f"planner view: warning: listening on {args.host}: anyone who can reach this "
            "machine on that address can watch the scene",
            file=sys.stderr,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the warning is printed above, in one line
        viewer = show(
            problem.robot,
            problem,
            result,
            duration=args.duration,
            host=args.host,
            port=args.port,
            print_url=False,
        )
    try:
        # the hint first: whoever reads the URL and then stops the server has it too
        print("press Ctrl-C to stop", file=sys.stderr, flush=True)
        print(viewer.url, flush=True)
        if args.open:
            viewer.open()
        while viewer.server.running:
            time.sleep(0.5)
        raise PlannerError("the meshcat server stopped")
    except KeyboardInterrupt:
        return 0
    finally:
        viewer.close()
