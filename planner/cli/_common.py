"""What the commands share: output paths checked before any work starts, and JSON output."""

from __future__ import annotations

import json
import os
from typing import Any

from planner.errors import OutputPathError


def _writable_folder(folder: str, option: str, path: str) -> None:
    """Raise unless the nearest existing folder on the way to `folder` is a writable folder.

    Folders that do not exist yet are created when the output is written.
    """
    existing = folder
    while not os.path.exists(existing):
        existing = os.path.dirname(existing)
    if not os.path.isdir(existing):
        raise OutputPathError(option, path, f"{existing} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise OutputPathError(option, path, f"cannot write in {existing}")


def check_output_file(path: str | None, option: str) -> None:
    """Raise `OutputPathError` now if the file `path` (None: not asked for) cannot be written.

    Called before planning, so that a typo in an output path does not lose the result.
    """
    if path is None:
        return
    if not path:
        raise OutputPathError(option, path, "empty path")
    if os.path.isdir(path):
        raise OutputPathError(option, path, "is a folder: give a file name")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise OutputPathError(option, path, "exists and cannot be written")
    _writable_folder(os.path.dirname(os.path.abspath(path)), option, path)


def check_output_folder(path: str, option: str) -> None:
    """Raise `OutputPathError` now if `path` cannot be (or become) a writable folder."""
    if not path:
        raise OutputPathError(option, path, "empty path")
    if os.path.exists(path) and not os.path.isdir(path):
        raise OutputPathError(option, path, "is a file: give a folder")
    _writable_folder(os.path.abspath(path), option, path)


def write_json(path: str, data: dict[str, Any], option: str = "--json") -> None:
    """Write `data` as indented JSON, creating missing folders on the way."""
    try:
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        with open(path, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2)
            f.write("\n")
    except OSError as e:
        raise OutputPathError(option, path, f"cannot be written ({e.strerror or e})") from None


__all__ = ["check_output_file", "check_output_folder", "write_json"]
