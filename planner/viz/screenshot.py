"""Saved playback pages rendered to PNG in headless Chromium, checked to have run every command."""

from __future__ import annotations

import os
import pathlib
import shutil
import subprocess
import tempfile
from collections.abc import Sequence

from planner.errors import InvalidValue, PlannerError
from planner.viz.page import GROUPS

CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--enable-unsafe-swiftshader",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
    "--force-device-scale-factor=1",
    "--enable-logging=stderr",
    "--v=0",
)
VIRTUAL_TIME_BUDGET_MS = 2000  # page time Chromium lets pass before it shoots


def find_chromium() -> str | None:
    """The headless browser used by `screenshot`: $PLANNER_CHROMIUM, else chromium on PATH."""
    for name in (
        os.environ.get("PLANNER_CHROMIUM"),
        "chromium",
        "chromium-browser",
        "google-chrome",
    ):
        if name and (found := shutil.which(name)):
            return found
    return None


def screenshot(
    page: str | os.PathLike,
    png: str | os.PathLike,
    *,
    t: float | None = None,
    hide: Sequence[str] = (),
    size: tuple[int, int] = (1280, 800),
    browser: str | None = None,
    timeout: float = 180.0,
) -> str:
    """Render a saved page to a PNG in headless Chromium, paused at `t` [s]; return its log.

    `hide` names groups (`planner.viz.page.GROUPS`) left out of the picture. Raises
    `PlannerError` unless the page ran all its scene commands without an error
    (Chromium itself exits 0 even when a page fails).
    """
    browser = browser or find_chromium()
    if browser is None:
        raise PlannerError("no Chromium found (install Debian's chromium, or set PLANNER_CHROMIUM)")
    for name in hide:
        if name not in GROUPS:
            raise InvalidValue("hide", f"unknown group '{name}'; known: {', '.join(GROUPS)}")
    page, png = os.path.abspath(os.fspath(page)), os.path.abspath(os.fspath(png))
    options = ([f"t={t:g}"] if t is not None else []) + ([f"hide={','.join(hide)}"] if hide else [])
    url = pathlib.Path(page).as_uri() + ("#" + "&".join(options) if options else "")
    if os.path.exists(png):
        os.remove(png)
    log = _run_chromium(browser, url, png, size, timeout, page)
    ready = [line for line in log.splitlines() if "planner-viz: ready" in line]
    if not ready or " 0 failed" not in ready[-1] or not os.path.isfile(png):
        tail = [line for line in log.splitlines() if "CONSOLE" in line or "ERROR" in line][-5:]
        raise PlannerError(f"Chromium did not render {page}: " + (" | ".join(tail) or log[-500:]))
    return log


def _run_chromium(
    browser: str, url: str, png: str, size: tuple[int, int], timeout: float, page: str
) -> str:
    """Shoot `url` into `png` with a fresh profile; return Chromium's output (stdout, stderr)."""
    with tempfile.TemporaryDirectory(prefix="planner-chromium-") as profile:
        cmd = [
            browser,
            *CHROMIUM_FLAGS,
            f"--user-data-dir={profile}",
            f"--window-size={size[0]},{size[1]}",
            f"--virtual-time-budget={VIRTUAL_TIME_BUDGET_MS}",
            f"--screenshot={png}",
            url,
        ]
        try:
            done = subprocess.run(
                cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL
            )
        except subprocess.TimeoutExpired:
            raise PlannerError(f"Chromium did not render {page} in {timeout:g} s") from None
    return done.stdout + done.stderr


__all__ = ["CHROMIUM_FLAGS", "find_chromium", "screenshot"]
