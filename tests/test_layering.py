"""The packages' layering: the bottom packages import nothing above them, and no two
packages import each other, directly or round a circle (imports inside functions count)."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

import app

APP = Path(app.__file__).parent
#: The bottom layer: the cell's kinematics, the control, the learning, the store, and the
#: module that says where the package's files are, the threads' CPUs and priorities (scheduling).
#: They may import one another, nothing else.
BOTTOM = {"kinematics", "control", "learning", "store", "resources", "scheduling"}


def _package_imports() -> dict[str, set[str]]:
    """app package (or top-level module) → the other app packages it imports."""
    graph: dict[str, set[str]] = defaultdict(set)
    for path in APP.rglob("*.py"):
        if "migrations" in path.relative_to(APP).parts:
            continue
        owner = path.relative_to(APP).with_suffix("").parts[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            for name in names:
                parts = name.split(".")
                if parts[0] == "app" and len(parts) > 1 and parts[1] != owner:
                    graph[owner].add(parts[1])
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected set of more than one package (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            members = []
            while True:
                member = stack.pop()
                members.append(member)
                if member == node:
                    break
            if len(members) > 1:
                found.append(sorted(members))

    for node in list(graph):
        if node not in index:
            visit(node)
    return found


def test_the_bottom_packages_import_nothing_above_them():
    graph = _package_imports()
    assert graph["control"], "the scan found no imports at all"
    above = {package: sorted(graph[package] - BOTTOM) for package in BOTTOM if graph[package] - BOTTOM}
    assert above == {}


def test_no_packages_import_each_other_round_a_circle():
    assert _cycles(_package_imports()) == []


def test_the_cycle_finder_finds_a_circle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
