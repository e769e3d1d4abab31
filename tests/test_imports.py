"""The package's shape: no stage imports another, perception reads no file, no cycles."""

from __future__ import annotations

import ast
from pathlib import Path

import tactcli

ROOT = Path(tactcli.__file__).parent
STAGES = ("collect", "train", "evaluate", "explore", "plot")


def _module(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _graph() -> dict[str, set[str]]:
    """Every tactcli module and the tactcli modules it imports, lazily or not."""
    mods = {_module(p): p for p in ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {m: set() for m in mods}
    for m, p in mods.items():
        for node in ast.walk(ast.parse(p.read_text())):
            names: list[str] = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            for n in names:
                if n in mods and n != m:
                    graph[m].add(n)
    return graph


def _stage(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in STAGES else None


def test_no_stage_imports_another_and_perception_imports_no_format() -> None:
    bad = [
        (m, n)
        for m, deps in _graph().items()
        for n in deps
        if _stage(m) and _stage(n) and _stage(m) != _stage(n)
    ]
    assert not bad, bad
    reads = [
        (m, n)
        for m, deps in _graph().items()
        for n in deps
        if m.startswith("tactcli.perception") and n.startswith("tactcli.formats")
    ]
    assert not reads, reads


def test_the_module_graph_has_no_cycle() -> None:
    graph = _graph()
    # a package's __init__ may re-export its modules; the cycle that matters is between
    # modules, so an edge into a package from its own modules is left out
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        path.append(m)
        for n in sorted(graph[m]):
            if m.startswith(n + "."):
                continue
            if state.get(n) == 1:
                raise AssertionError(" -> ".join([*path[path.index(n) :], n]))
            if n not in state:
                visit(n)
        path.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)
