"""`planner plan` before the compiled kernels are cached: plan at once, compile in the background.

The compiled kernels (the sphere hierarchy's decisions and certificates, the compiled
RRT-Connect and simplifier, the compiled IK loop) take tens of seconds to compile on a
new machine, after an upgrade or after an edit, and load from `$PLANNER_CACHE` in a
fraction of a second after that (`planner.collision.jit`). A command that sits silent
for that long looks hung, so `planner plan` does not wait for the compiler:

1. it plans with cached machine code only (`jit.cached_only`), as every warm run does;
2. if some is missing, it starts one detached background process
   (`planner.cli.compile_job`) that plans the same problem with compiling on, so that
   everything that problem needs is cached for the next run;
3. and plans this problem without compiled code (`without_compiled_code`): the exact
   coal checker for every state, OMPL's RRT-Connect, the Python simplifier and IK loop.
   Every path is certified as on the compiled path; the search is another, so the same
   seed may give another path than later, compiled runs (each is deterministic per seed).

One line on stderr says so. `PLANNER_COMPILE` chooses: `background` (the default), `now`
(compile in this process first, as library calls always do), `never` (plan without the
missing code and start nothing). Without a writable cache folder nothing could be
cached, so the command compiles in-process as before.
"""

from __future__ import annotations

import dataclasses
import enum
import fcntl
import os
import pathlib
import subprocess
import sys
from typing import TextIO

from planner.collision import jit
from planner.errors import InvalidValue
from planner.planning import plan
from planner.planning.problem import Problem
from planner.planning.result import PlanResult
from planner.planning.settings import PlanSettings

MODE_VARIABLE = "PLANNER_COMPILE"
JOB_MODULE = "planner.cli.compile_job"
LOCK_FD_VARIABLE = "PLANNER_COMPILE_LOCK_FD"  # the job lock's descriptor, held by a started job


class CompileMode(enum.StrEnum):
    """What `planner plan` does when compiled code is missing from the cache."""

    BACKGROUND = "background"  # plan without it, compile it in a detached process
    NOW = "now"  # compile it in this process, then plan
    NEVER = "never"  # plan without it, compile nothing


def compile_mode() -> CompileMode:
    """The mode `$PLANNER_COMPILE` names (default `background`)."""
    value = os.environ.get(MODE_VARIABLE, "").strip().lower() or CompileMode.BACKGROUND.value
    try:
        return CompileMode(value)
    except ValueError:
        known = ", ".join(m.value for m in CompileMode)
        raise InvalidValue(MODE_VARIABLE, f"expected one of {known}, got {value!r}") from None


def without_compiled_code(settings: PlanSettings) -> PlanSettings:
    """`settings` planned without compiled code: exact checks, OMPL's planner, Python IK."""
    sampling = settings.goal_sampling
    return dataclasses.replace(
        settings,
        motion=dataclasses.replace(settings.motion, hierarchy=False),
        goal_sampling=dataclasses.replace(
            sampling, ik=dataclasses.replace(sampling.ik, compiled=False)
        ),
    )


def job_lock_path() -> pathlib.Path:
    """The file a compile job holds locked while it runs (one job per cache)."""
    return jit.cache_root() / "numba" / "compile-job.lock"


def job_log_path() -> pathlib.Path:
    """Where compile jobs write what they did (appended)."""
    return jit.cache_root() / "numba" / "compile-job.log"


def hold_job_lock() -> TextIO | None:
    """The job lock, held (release by closing the file), or None if a job holds it."""
    f = open(job_lock_path(), "a+", encoding="utf-8")  # noqa: SIM115 - held by the caller
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        return None
    return f


def job_running() -> bool:
    """Whether a compile job is running on this cache."""
    held = hold_job_lock()
    if held is None:
        return True
    held.close()
    return False


def start_job(argv: list[str]) -> bool:
    """Start `planner.cli.compile_job` on `argv` (the plan command's words), detached.

    False if a job runs already. The job lock is taken here and handed to the job (its
    descriptor in `LOCK_FD_VARIABLE`), so two commands never start two jobs. The job
    runs in its own session (a Ctrl-C of this command does not stop it), writes to
    `job_log_path()`, and compiles (`PLANNER_COMPILE=now`).
    """
    lock = hold_job_lock()
    if lock is None:
        return False
    with lock, open(job_log_path(), "a", encoding="utf-8") as log:
        fd = lock.fileno()
        env = {**os.environ, MODE_VARIABLE: CompileMode.NOW.value, LOCK_FD_VARIABLE: str(fd)}
        subprocess.Popen(  # noqa: S603 - our own interpreter and module
            [sys.executable, "-m", JOB_MODULE, *argv],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            env=env,
            start_new_session=True,
            pass_fds=(fd,),
        )
    return True


def plan_first_run(
    problem: Problem,
    settings: PlanSettings,
    argv: list[str],
    *,
    stream: TextIO | None = None,
) -> PlanResult:
    """`plan(problem, settings)`, not waiting for the compiler (see the module docstring).

    `argv` are the plan command's words, for the background job; `stream` gets the one
    line said when compiled code is missing (default stderr).
    """
    mode = compile_mode()
    if mode is CompileMode.NOW or not jit.cache_writable():
        return plan(problem, settings)
    try:
        with jit.cached_only():
            return plan(problem, settings)
    except jit.NotCompiled:
        pass
    log = job_log_path()
    if mode is CompileMode.NEVER:
        doing = f"they are not compiled ({MODE_VARIABLE}=never)"
    elif start_job(argv):
        seconds = jit.FIRST_COMPILE_SECONDS
        doing = f"they compile in the background, about {seconds} s (log: {log})"
    else:
        doing = f"they are compiling in the background already (log: {log})"
    print(
        "planner: compiled kernels not cached yet; this plan runs without them (exact checks, "
        f"OMPL's RRT-Connect; the same seed may give another path than compiled runs) and {doing}",
        file=stream or sys.stderr,
    )
    with jit.quiet():
        return plan(problem, without_compiled_code(settings))


__all__ = [
    "LOCK_FD_VARIABLE",
    "MODE_VARIABLE",
    "CompileMode",
    "compile_mode",
    "hold_job_lock",
    "job_lock_path",
    "job_log_path",
    "job_running",
    "plan_first_run",
    "start_job",
    "without_compiled_code",
]
