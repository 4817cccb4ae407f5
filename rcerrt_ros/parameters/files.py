"""
The files written from the parameter tables: ``config/<node>.yaml`` and the docs tables.

``python -m rcerrt_ros.parameters --write`` (from the repository root) writes them;
``python -m rcerrt_ros.parameters`` lists the files that differ from the tables and exits 1 if
any does. The docs tables sit between two marker comments in ``docs/ros-interface.md``, so the
text around them stays hand-written.
"""

from __future__ import annotations

from pathlib import Path
import re

from rcerrt_ros.parameters.table import config_document, docs_table, NodeTable

#: The page whose parameter tables are written from the node tables.
INTERFACE_PAGE = Path('docs') / 'ros-interface.md'


def begin_marker(node: str) -> str:
    """Return the comment before a node's table in the docs page."""
    return f'<!-- parameters of {node}: written by python -m rcerrt_ros.parameters --write -->'


def end_marker(node: str) -> str:
    """Return the comment after a node's table in the docs page."""
    return f'<!-- end of the parameters of {node} -->'


def config_path(root: Path, table: NodeTable) -> Path:
    """Path of a node's parameter file under the repository root."""
    return root / 'config' / f'{table.node}.yaml'


def with_docs_table(page: str, table: NodeTable) -> str:
    """
    Return the docs page with a node's table between its markers replaced by the written one.

    Raises:
        ValueError: when the page lacks the node's markers.
    """
    pattern = re.compile(re.escape(begin_marker(table.node)) + r'\n.*?'
                         + re.escape(end_marker(table.node)), re.S)
    if not pattern.search(page):
        raise ValueError(f'{INTERFACE_PAGE} has no table markers for {table.node}')
    written = f'{begin_marker(table.node)}\n{docs_table(table)}{end_marker(table.node)}'
    return pattern.sub(lambda _match: written, page, count=1)


def written_files(root: Path, tables: dict[str, NodeTable]) -> dict[Path, str]:
    """Return every file written from the tables, with the text it should have."""
    files = {config_path(root, table): config_document(table) for table in tables.values()}
    page = (root / INTERFACE_PAGE).read_text(encoding='utf-8')
    for table in tables.values():
        page = with_docs_table(page, table)
    files[root / INTERFACE_PAGE] = page
    return files


def stale_files(root: Path, tables: dict[str, NodeTable]) -> list[Path]:
    """Return the files whose text differs from what the tables write."""
    return [path for path, text in written_files(root, tables).items()
            if not path.is_file() or path.read_text(encoding='utf-8') != text]
