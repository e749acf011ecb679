"""The import structure as declared: ``[tool.importlinter]`` in pyproject.toml.

duck_env never imports agents; agents' subpackages import only those below them
(cli -> paper | training -> evaluation | rendering -> policies); nothing imports a command
module. ``lint-imports`` (import-linter, the ``dev`` extra) checks the tree this test
file belongs to.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_declared_import_contracts_hold():
    """``lint-imports`` exits 0: every contract kept (it names the import that breaks one)."""
    search = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
    command = shutil.which("lint-imports", path=search)
    if command is None:
        pytest.skip("import-linter is not installed (pip install -e '.[dev]')")
    # this tree's packages, not another installed copy
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    result = subprocess.run([command, "--no-cache"], cwd=ROOT, env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    assert "BROKEN" not in result.stdout and "0 broken" in result.stdout
