"""
Check or write the files that come from the parameter tables.

    python -m rcerrt_ros.parameters            # exit 1 and name the files that differ
    python -m rcerrt_ros.parameters --write    # write config/<node>.yaml and the docs tables
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from rcerrt_ros.parameters import TABLES
from rcerrt_ros.parameters.files import stale_files, written_files


def main(argv: list[str] | None = None) -> int:
    """Check or write the parameter files; return the exit status."""
    parser = argparse.ArgumentParser(prog='python -m rcerrt_ros.parameters',
                                     description=__doc__.split('\n\n')[0])
    parser.add_argument('--root', type=Path, default=Path.cwd(),
                        help='repository root (default: the current directory)')
    parser.add_argument('--write', action='store_true', help='write the files')
    args = parser.parse_args(argv)
    stale = stale_files(args.root, TABLES)
    if args.write:
        for path, text in written_files(args.root, TABLES).items():
            if path in stale:
                path.write_text(text, encoding='utf-8')
                print(f'wrote {path}')
        return 0
    for path in stale:
        print(f'{path} differs from the parameter tables (write it with --write)')
    return 1 if stale else 0


if __name__ == '__main__':
    sys.exit(main())
