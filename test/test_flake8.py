"""Lint: flake8 with ament_flake8's configuration, the ROS 2 defaults (99 columns)."""

from pathlib import Path

import ament_flake8
from ament_flake8.main import main_with_errors
from lint_paths import python_sources
import pytest


def _serial_config(folder: Path) -> Path:
    """
    Write ament_flake8's configuration with one flake8 job into ``folder``.

    flake8 forks a process pool by default, and a fork of a test process that has run ROS
    clients (their DDS threads) can crash; one job checks the files in this process.
    """
    default = Path(ament_flake8.__file__).parent / 'configuration' / 'ament_flake8.ini'
    config = folder / 'ament_flake8.ini'
    config.write_text(default.read_text(encoding='utf-8').rstrip('\n') + '\njobs = 1\n',
                      encoding='utf-8')
    return config


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Check the project's Python with ament_flake8; a failure lists every violation."""
    # ament_flake8 walks its working directory for folders to exclude: from an empty one it
    # does not walk .venv and build/ (the paths to check are given explicitly).
    monkeypatch.chdir(tmp_path)
    config = _serial_config(tmp_path)
    rc, errors = main_with_errors(argv=['--config', str(config), *python_sources()])
    assert rc == 0, f'{len(errors)} code style errors or warnings:\n' + '\n'.join(errors)
