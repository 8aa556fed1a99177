"""The README's first Python snippet (plan the bundled shelf scene) runs from any folder."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT


def _snippet() -> str:
    with open(os.path.join(ROOT, "README.md"), encoding="utf-8") as f:
        blocks = re.findall(r"```python\n(.*?)```", f.read(), re.S)
    [block] = [b for b in blocks if "panda_shelf.yaml" in b]
    return block


def _run(folder, env=None) -> subprocess.CompletedProcess:
    script = folder / "snippet.py"
    script.write_text(_snippet())
    return subprocess.run(
        [sys.executable, str(script)],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def _clone_on_sys_path() -> bool:
    """True if the install puts the clone on `sys.path` (the README's `editable_mode=compat`)."""
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; print(sys.path)"],
        cwd="/",
        capture_output=True,
        text=True,
        timeout=60,
    )
    return repr(ROOT) in proc.stdout or repr(ROOT + os.sep) in proc.stdout


def test_the_snippet_runs_from_another_folder(tmp_path):
    proc = _run(tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert re.fullmatch(r"True [0-9.e-]+ \(\d+, 7\)\n", proc.stdout)


@pytest.mark.skipif(
    not _clone_on_sys_path(),
    reason="installed as a strict editable (an import finder, not the clone on sys.path): "
    "a folder named planner/ in the current folder would hide it; the README's "
    "`editable_mode=compat` install does not have this problem",
)
def test_the_snippet_runs_beside_a_clone_named_planner(tmp_path):
    (tmp_path / "planner").symlink_to(ROOT, target_is_directory=True)
    proc = _run(tmp_path)
    assert proc.returncode == 0, proc.stderr


def test_the_readme_and_ci_install_the_same_extras():
    """A green CI means the README's set-up works: both install with one command line."""

    def install_line(path: str) -> str:
        with open(os.path.join(ROOT, path), encoding="utf-8") as f:
            [line] = [x.strip() for x in f if "pip install -e" in x]
        return line

    assert install_line("README.md") == install_line(os.path.join(".ci", "run"))
