"""The package's shape: modules in its root, the longest functions, the largest modules.

python benchmarks/structure.py [PACKAGE_DIR]     # default: sb3_robosoccer
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path


def shape(package: Path, top: int = 5) -> dict:
    modules = sorted(package.rglob("*.py"))
    functions, sizes = [], []
    for path in modules:
        text = path.read_text()
        rel = path.relative_to(package.parent).as_posix()
        sizes.append((len(text.splitlines()), rel))
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                functions.append((node.end_lineno - node.lineno + 1, f"{rel}:{node.name}"))
    return {
        "root modules": len(list(package.glob("*.py"))),
        "modules": len(modules),
        "lines": sum(n for n, _ in sizes),
        "longest functions": sorted(functions, reverse=True)[:top],
        "largest modules": sorted(sizes, reverse=True)[:top],
    }


if __name__ == "__main__":
    result = shape(Path(sys.argv[1] if len(sys.argv) > 1 else "sb3_robosoccer"))
    for key, value in result.items():
        if isinstance(value, list):
            print(f"{key}:")
            for n, name in value:
                print(f"  {n:5d}  {name}")
        else:
            print(f"{key}: {value}")
