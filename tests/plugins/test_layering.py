"""The packages are layers (docs/design.md, Layout): each module imports only from its own
layer or the layers below, the import graph has no circle, and the built-in plugins use
the core's public layers, never the runner. Read from the source (every import, at module
level or inside a function), so a lazy import cannot hide a circle."""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

#: layer of each core package, bottom = 0 (docs/design.md)
LAYERS = {
    "workbench.errors": 0, "workbench.version": 0, "workbench.fields": 0,
    "workbench.geometry": 1, "workbench.continuum": 2, "workbench.grains": 2,
    "workbench.plugin": 3, "workbench.services": 4, "workbench.case": 5, "workbench.run": 6,
    "workbench.study": 7, "workbench.cli": 8,
}


def _modules() -> dict[str, Path]:
    mods = {}
    for top, name in (("workbench", "workbench"), ("plugins", "stressgeo_plugins")):
        for path in (ROOT / top).rglob("*.py"):
            parts = [name, *path.relative_to(ROOT / top).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts.pop()
            mods[".".join(parts)] = path
    return mods


def _imports(mods: dict[str, Path]) -> dict[str, set[str]]:
    """Module -> the project modules it imports (TYPE_CHECKING blocks excepted: they are not
    executed)."""
    edges: dict[str, set[str]] = defaultdict(set)
    for mod, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                and ast.unparse(node.test) == "TYPE_CHECKING" for n in ast.walk(node)}
        package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = package.split(".")[: len(package.split(".")) - node.level + 1]
                    base = ".".join([*up, *([node.module] if node.module else [])])
                targets = [base, *(f"{base}.{a.name}" for a in node.names)]
            else:
                continue
            edges[mod].update(t for t in targets if t in mods and t != mod)
    return edges


def _layer(mod: str) -> int | None:
    for prefix, layer in LAYERS.items():
        if mod == prefix or mod.startswith(prefix + "."):
            return layer
    return None


def test_core_modules_import_only_their_layer_or_below():
    mods = _modules()
    wrong = [(a, b) for a, bs in _imports(mods).items() for b in bs
             if _layer(a) is not None and _layer(b) is not None and _layer(b) > _layer(a)]
    assert not wrong, wrong


def test_the_import_graph_has_no_circle():
    mods = _modules()
    edges = _imports(mods)
    state: dict[str, int] = {}

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for n in sorted(edges.get(m, ())):
            if n == "workbench":   # the package facade re-exports lazily; nothing inside uses it
                continue
            if state.get(n) == 1:
                return [*path, m, n]
            if n not in state and (cycle := visit(n, [*path, m])):
                return cycle
        state[m] = 2
        return None

    for m in sorted(mods):
        if m not in state:
            assert (cycle := visit(m, [])) is None, " -> ".join(cycle)


def test_nothing_inside_the_core_imports_the_package_facade():
    mods = _modules()
    users = [a for a, bs in _imports(mods).items()
             if "workbench" in bs and a.startswith("workbench.")]
    assert not users, users


def test_plugins_never_import_the_runner():
    mods = _modules()
    bad = [(a, b) for a, bs in _imports(mods).items() if a.startswith("stressgeo_plugins")
           for b in bs if b.startswith(("workbench.run", "workbench.cli", "workbench.study"))]
    assert not bad, bad
