"""Lint: docstrings with ament_pep257 (pydocstyle in ament's convention)."""

from ament_pep257.main import main
from lint_paths import python_sources
import pytest

#: The package writes Google-style sections ("Args:", "Returns:"). pydocstyle reads "Returns"
#: and "Raises" as numpy sections and then asks for numpy's form, which Google style does not
#: use: no colon (D406), a dashed underline (D407) and a blank line after the last section (D413).
GOOGLE_SECTIONS = ['D406', 'D407', 'D413']


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257() -> None:
    """Check the project's docstrings with ament_pep257; the output lists every violation."""
    rc = main(argv=[*python_sources(), '--add-ignore', *GOOGLE_SECTIONS])
    assert rc == 0, 'Found code style errors / warnings (see the captured output)'
