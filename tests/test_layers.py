"""The package's import graph, read from its source (``ast``): no cycle, no arrow up the layers.

Every import counts, including those inside functions: a lazy import is still an arrow.
"""

from __future__ import annotations

import ast
import functools
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "sb3_robosoccer"

#: The layers, lowest first. A module may import its own layer and those below it; a set
#: holds layers of one level (they may import each other, as long as no cycle forms).
LAYERS: list[set[str]] = [
    {"version"},
    {"common"},
    {"sim"},
    {"viz"},
    {"planners"},
    {"envs"},
    {"policies"},
    {"reinforce", "dagger"},
    {"agents"},
    {"training"},
    {"evaluation"},
    {"experiments"},
    {"cli"},
]
LEVEL = {name: i for i, names in enumerate(LAYERS) for name in names}


@functools.cache
def module_names(package: Path = PACKAGE) -> dict[str, Path]:
    out = {}
    for path in package.rglob("*.py"):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


@functools.cache
def import_graph(package: Path = PACKAGE) -> dict[str, set[str]]:
    modules = module_names(package)
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join(parent + ([base] if base else []))
                # ``from pkg import mod`` is an arrow to the module ``pkg.mod``
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for target in targets:
                while target and target not in modules:  # ``import a.b.c`` of a name in a.b
                    target = target.rpartition(".")[0]
                if target and target != name:
                    graph[name].add(target)
    return graph


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_graph_sees_the_imports_it_must():
    graph = import_graph()
    assert "sb3_robosoccer.sim.world" in graph["sb3_robosoccer.sim.observation"]  # from ... import
    assert "sb3_robosoccer.sim.kernels" in graph["sb3_robosoccer.sim.world"]  # from pkg import module
    assert "sb3_robosoccer.training.build" in graph["sb3_robosoccer.evaluation.factory"]  # inside a function


def test_the_package_has_no_import_cycle():
    assert find_cycle(import_graph()) is None, " -> ".join(find_cycle(import_graph()) or [])


def test_the_root_holds_only_the_facade_version_and_data():
    root = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert root == ["__init__.py", "version.py"]
    assert {layer(m) for m in module_names() if layer(m)} <= set(LEVEL), "a subpackage missing from LAYERS"


def test_every_subpackage_says_what_it_is_for():
    for init in PACKAGE.glob("*/__init__.py"):
        doc = ast.get_docstring(ast.parse(init.read_text()))
        assert doc, f"{init.parent.name}/__init__.py has no docstring"


def wrong_arrows(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for module, targets in sorted(graph.items()):
        here = layer(module)
        for target in sorted(targets):
            there = layer(target)
            if target == "sb3_robosoccer":
                out.append(f"{module} imports the package root: import from the module that defines the name")
            elif here is not None and there is not None and LEVEL[there] > LEVEL[here]:
                out.append(f"{module} ({here}) imports {target} ({there}), a higher layer")
    return out


def test_no_arrow_runs_up_the_layers():
    assert wrong_arrows(import_graph()) == []


def test_a_cycle_and_an_arrow_up_would_be_caught(tmp_path):
    fake = tmp_path / "sb3_robosoccer"
    for rel, text in {
        "__init__.py": "",
        "sim/__init__.py": '"""sim"""',
        "sim/world.py": "from sb3_robosoccer.cli.app import app\n",
        "cli/__init__.py": '"""cli"""',
        "cli/app.py": "from sb3_robosoccer.sim import world\n",
    }.items():
        (fake / rel).parent.mkdir(parents=True, exist_ok=True)
        (fake / rel).write_text(text)
    graph = import_graph(fake)
    assert find_cycle(graph) == [
        "sb3_robosoccer.cli.app",
        "sb3_robosoccer.sim.world",
        "sb3_robosoccer.cli.app",
    ]
    assert wrong_arrows(graph) == [
        "sb3_robosoccer.sim.world (sim) imports sb3_robosoccer.cli.app (cli), a higher layer"
    ]
