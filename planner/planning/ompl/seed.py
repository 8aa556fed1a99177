"""OMPL's global state, handled without side effects at import: random seed and log level."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import ompl.util as ou

_BASE_SEED = 20261212
OMPL_SEED_STREAMS = 2**16  # OMPL's stream of seed s is stream s % OMPL_SEED_STREAMS


@contextmanager
def ompl_log_level(level: int = ou.LOG_WARN) -> Iterator[None]:
    """OMPL's log level set to `level` inside the block, restored afterwards.

    Planning runs inside `ompl_log_level()`: OMPL's per-solve info lines stay out of the
    user's terminal without changing the level for the rest of the process.
    """
    before = ou.getLogLevel()
    ou.setLogLevel(level)
    try:
        yield
    finally:
        ou.setLogLevel(before)


def seed_ompl(seed: int) -> None:
    """Make OMPL's random streams a function of `seed` alone, whatever ran before.

    OMPL seeds each RNG it creates from one generator that can be seeded only before
    its first use; re-seeding later resets it to that first seed. So: reset to a fixed
    base, then advance by `seed % OMPL_SEED_STREAMS` draws (about 2 us each, so at most
    about 0.15 s). Seeds that differ by a multiple of `OMPL_SEED_STREAMS` share OMPL's
    stream; numpy generators (IK, goal sampling, shortcuts) take the full seed.
    """
    if seed < 0:
        raise ValueError(f"seed must be >= 0, got {seed}")
    with ompl_log_level(ou.LOG_NONE):  # the reset logs a (harmless) error message
        ou.RNG.setSeed(_BASE_SEED)
        for _ in range(int(seed) % OMPL_SEED_STREAMS):
            ou.RNG()


__all__ = ["OMPL_SEED_STREAMS", "ompl_log_level", "seed_ompl"]
