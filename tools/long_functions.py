"""Functions longer than a limit (default 60 lines) in the project's packages, longest first.

    .venv/bin/python tools/long_functions.py [--limit 60] [paths ...]

A function's length is its source span (decorators to last line, docstring included); nested
functions are counted in their parent and listed on their own as well.
"""

from __future__ import annotations

import argparse
import ast
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("dp_common", "dp_plant", "dp_observer", "dp_control", "dp_allocation", "dp_hil")


def long_functions(paths: list[Path], limit: int) -> list[tuple[int, str]]:
    found = []
    for path in paths:
        for file in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            tree = ast.parse(file.read_text(), str(file))
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                    first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
                    length = (node.end_lineno or node.lineno) - first + 1
                    if length > limit:
                        where = f"{os.path.relpath(file)}:{node.lineno} {node.name}"
                        found.append((length, where))
    return sorted(found, reverse=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limit", type=int, default=60, help="lines (default 60)")
    parser.add_argument("paths", nargs="*", type=Path, help="files or folders (default: packages)")
    args = parser.parse_args()
    paths = args.paths or [ROOT / p for p in PACKAGES]
    rows = long_functions([p.resolve() for p in paths], args.limit)
    for length, where in rows:
        print(f"{length:5d}  {where}")
    print(f"{len(rows)} functions over {args.limit} lines")


if __name__ == "__main__":
    main()
