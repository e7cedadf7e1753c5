"""`make` on a machine whose .venv was made by another Python (issue 16.5): it notices and rebuilds
the environment instead of failing confusingly; with the right one it does nothing. Run as a dry
run (`make -n`) in a copy of the files the install rule reads, with a stand-in .venv/bin/python."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.servers import ROOT

THIS = ".".join(map(str, sys.version_info[:3]))


def _project(tmp: Path, venv_python_version: str | None) -> Path:
    for name in ("Makefile", "pyproject.toml", "requirements.lock", "requirements-dev.lock"):
        shutil.copy(ROOT / name, tmp / name)
    (tmp / ".venv" / "bin").mkdir(parents=True)
    if venv_python_version is not None:
        py = tmp / ".venv" / "bin" / "python"
        py.write_text(f"#!/bin/sh\necho {venv_python_version}\n")
        py.chmod(0o755)
    stamp = tmp / ".venv" / ".installed"
    stamp.touch()
    later = os.stat(tmp / "requirements-dev.lock").st_mtime + 10
    os.utime(stamp, (later, later))  # installed after the lock and pyproject.toml were written
    return tmp


def _make_n(tmp: Path) -> str:
    if shutil.which("make") is None:
        pytest.fail("make is not installed")
    p = subprocess.run(["make", "-n", "--no-print-directory", "install", f"PYTHON={sys.executable}"], cwd=tmp,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_a_venv_of_this_python_is_left_alone(tmp_path: Path) -> None:
    out = _make_n(_project(tmp_path, THIS))
    # Under `make test` the outer make's MAKEFLAGS add "Entering directory <tmp>" lines, and pytest's
    # tmp dir is named after this test, so look for the commands, not the word.
    assert "-m venv" not in out and "rm -rf .venv" not in out and "pip install" not in out, out


@pytest.mark.parametrize("other", ["3.9.18", None])  # another version; a .venv whose python is gone
def test_a_venv_of_another_python_is_rebuilt_from_the_lock(tmp_path: Path, other: str | None) -> None:
    out = _make_n(_project(tmp_path, other))
    assert "rebuilding" in out and "rm -rf .venv" in out, out
    assert f"{sys.executable} -m venv .venv" in out
    assert "pip install --require-hashes -r requirements-dev.lock" in out
    assert ".venv/bin/pip install --no-deps -e ." in out


def test_readme_prerequisites_match_the_files() -> None:
    import json
    import re
    import tomllib

    readme = (ROOT / "README.md").read_text()
    requires = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["requires-python"]
    node = json.loads((ROOT / "frontend" / "package.json").read_text())["engines"]["node"]
    assert requires == ">=3.11" and "Python >= 3.11" in readme
    assert node == "^20.19.0 || >=22.12.0"
    assert re.search(r"Node\.js \^?20\.19(\.0)? or >= ?22\.12", readme), "README's Node requirement"
