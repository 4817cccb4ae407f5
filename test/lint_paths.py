"""The project's own Python, as the lint tests (test_flake8.py, test_pep257.py) check it."""

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

#: Top-level folders that make, colcon and the tests write (see the Makefile and .gitignore):
#: their Python is generated or installed, not the project's.
GENERATED = frozenset({'build', 'install', 'log', 'test-logs', 'demo_output', 'dist'})


def python_sources() -> list[str]:
    """
    Return the repository's top-level folders and .py files, less the generated ones.

    Hidden and private folders (``.venv``, ``.git``, ``__pycache__``) are left out too.
    """
    return sorted(
        str(path) for path in REPO.iterdir()
        if not path.name.startswith(('.', '_')) and path.name not in GENERATED
        and (path.is_dir() or path.suffix == '.py'))
