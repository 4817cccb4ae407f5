"""Lint: flake8 with ament_flake8's configuration, the ROS 2 defaults (99 columns)."""

from pathlib import Path

from ament_flake8.main import main_with_errors
from lint_paths import python_sources
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Check the project's Python with ament_flake8; a failure lists every violation."""
    # ament_flake8 walks its working directory for folders to exclude: from an empty one it
    # does not walk .venv and build/ (the paths to check are given explicitly).
    monkeypatch.chdir(tmp_path)
    rc, errors = main_with_errors(argv=python_sources())
    assert rc == 0, f'{len(errors)} code style errors or warnings:\n' + '\n'.join(errors)
