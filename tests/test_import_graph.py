"""The project's import graph: no cycles, and the layering of the four packages.

Every ``import`` and ``from ... import`` statement of the project's modules (railcore, native_model,
exudyn_models, validation) is read with :mod:`ast`, including those inside functions (a deferred
import hides a cycle from the interpreter, not from the design), and resolved to the project module
it names (``from pkg import name`` is an edge to ``pkg.name`` when that is a module, else to
``pkg``). Cycles are the strongly connected components of more than one node (Tarjan), checked at
two levels:

* modules: ``a.b.c -> a.b.d -> a.b.c``;
* subpackages: each module of a subpackage (``railcore.creep.kalker``) counts as its subpackage
  (``railcore.creep``); top-level modules (``railcore.contact_loads``) count as themselves. A
  subpackage that imports a module which imports the subpackage back is a cycle of the design even
  when no two single modules form one (``railcore.creep.contact_coefficients -> railcore.contact_loads
  -> railcore.creep``).

Layering (README, "Layout"): railcore is the formulation-neutral problem definition and imports
neither model package nor validation; neither model package imports the other or validation.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("railcore", "native_model", "exudyn_models", "validation")

#: Edges (importer, imported) left out of the cycle checks, each with its reason.
KNOWN_EXCEPTIONS: dict[tuple[str, str], str] = {}


def _modules() -> dict[str, tuple[Path, bool]]:
    """Dotted name -> (file, is a package __init__) for every module of the four packages."""
    mods = {}
    for pkg in PACKAGES:
        for f in sorted((ROOT / pkg).rglob("*.py")):
            parts = list(f.relative_to(ROOT).with_suffix("").parts)
            is_pkg = parts[-1] == "__init__"
            if is_pkg:
                parts = parts[:-1]
            mods[".".join(parts)] = (f, is_pkg)
    return mods


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The project module named by ``name`` or by its longest prefix that is one; None outside."""
    parts = name.split(".")
    while parts:
        dotted = ".".join(parts)
        if dotted in MODULES:
            return dotted
        parts.pop()
    return None


def _imports(module: str) -> dict[str, int]:
    """Project modules imported anywhere in ``module`` (function bodies included) -> first line."""
    path, is_pkg = MODULES[module]
    package = module if is_pkg else module.rpartition(".")[0]
    found: dict[str, int] = {}

    def add(target: str | None, line: int) -> None:
        if target is not None and target != module:
            found.setdefault(target, line)

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(_resolve(alias.name), node.lineno)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                if node.level > 1:
                    base = base[: len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            for alias in node.names:
                submodule = f"{source}.{alias.name}"
                add(submodule if alias.name != "*" and submodule in MODULES else _resolve(source), node.lineno)
    return found


EDGES = {m: _imports(m) for m in MODULES}


def _group(module: str) -> str:
    """The subpackage a module belongs to (itself for packages and top-level modules)."""
    _, is_pkg = MODULES[module]
    parts = module.split(".")
    return module if is_pkg or len(parts) < 3 else ".".join(parts[:-1])


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out = []
    counter = 0
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph.get(w, ())))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        out.append(sorted(component))
    return out


def _describe(component: list[str], group=lambda m: m) -> str:
    members = set(component)
    lines = [" <-> ".join(component)]
    for a in sorted(MODULES):
        for b, line in sorted(EDGES[a].items()):
            if group(a) in members and group(b) in members and group(a) != group(b) \
                    and (a, b) not in KNOWN_EXCEPTIONS:
                lines.append(f"    {a} -> {b}  ({MODULES[a][0].relative_to(ROOT)}:{line})")
    return "\n".join(lines)


def _graph(group=lambda m: m) -> dict[str, set[str]]:
    graph: dict[str, set[str]] = {group(m): set() for m in MODULES}
    for a, targets in EDGES.items():
        for b in targets:
            if (a, b) not in KNOWN_EXCEPTIONS and group(a) != group(b):
                graph[group(a)].add(group(b))
    return graph


def test_the_graph_sees_the_packages_and_their_imports():
    """The scan is not vacuous: it finds every package and edges known to exist."""
    assert {m.split(".")[0] for m in MODULES} == set(PACKAGES)
    assert "native_model.denoc" in EDGES["native_model.wheelset.mechanism"]
    assert "railcore.creep.coefficients" in EDGES["railcore.creep"]             # a package __init__
    assert "native_model.denoc.chain" in EDGES["native_model.denoc"]             # relative imports
    assert "validation.report" in EDGES["validation.cli"]                        # a function-level import
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_between_modules():
    cycles = _cycles(_graph())
    assert not cycles, "import cycles:\n" + "\n".join(_describe(c) for c in cycles)


def test_no_import_cycle_between_subpackages():
    cycles = _cycles(_graph(_group))
    assert not cycles, "import cycles between subpackages:\n" + "\n".join(_describe(c, _group) for c in cycles)


@pytest.mark.parametrize("importer, forbidden", [
    ("railcore", ("native_model", "exudyn_models", "validation")),
    ("native_model", ("exudyn_models", "validation")),
    ("exudyn_models", ("native_model", "validation")),
])
def test_layering(importer, forbidden):
    bad = [f"{a} -> {b}  ({MODULES[a][0].relative_to(ROOT)}:{line})"
           for a in sorted(MODULES) if a.split(".")[0] == importer
           for b, line in sorted(EDGES[a].items()) if b.split(".")[0] in forbidden]
    assert not bad, f"{importer} must not import {', '.join(forbidden)}:\n" + "\n".join(bad)


def test_known_exceptions_are_still_needed():
    """An exception whose edge has gone must be removed from KNOWN_EXCEPTIONS."""
    stale = [edge for edge in KNOWN_EXCEPTIONS if edge[1] not in EDGES.get(edge[0], {})]
    assert not stale, f"edges no longer imported, drop them from KNOWN_EXCEPTIONS: {stale}"
