"""The house's floors: imports run one way, and no seapot module imports itself round a loop.

Running (`seapot.run`) uses what a scenario file says (`seapot.scenario`), never the other way;
voxelhome knows nothing of the agent or the viewer; the agent core knows nothing of running,
scenario files, experiments, the command line or the viewer. Every import counts, at module
level or inside a function, but those under `if TYPE_CHECKING:` (they never run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("seapot", "voxelhome", "web")

RUNNING = "seapot.run"
# The agent: the paper's nouns, the baselines and what they stand on. Not here: the registry
# (it names every method), the driver and events (shared with running), the command line.
CORE = ("seapot.transfer", "seapot.explorers", "seapot.composition", "seapot.potentials", "seapot.change",
        "seapot.changepoint", "seapot.subspace", "seapot.region", "seapot.target_model", "seapot.model",
        "seapot.planning", "seapot.rmax", "seapot.mdp", "seapot.experience", "seapot.widening", "seapot.source",
        "seapot.task_difference", "seapot.policy_evaluation", "seapot.baselines")
ABOVE_CORE = (RUNNING, "seapot.scenario", "seapot.experiments", "seapot.commands", "seapot.cli", "web")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def all_modules() -> dict[str, Path]:
    return {module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _runtime_imports(node: ast.AST):
    """Import nodes anywhere in `node`, but inside `if TYPE_CHECKING:` bodies."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and _type_checking(child.test):
            for sub in child.orelse:
                yield from _runtime_imports_of(sub)
            continue
        yield from _runtime_imports_of(child)


def _runtime_imports_of(node: ast.AST):
    if isinstance(node, (ast.Import, ast.ImportFrom)):
        yield node
    yield from _runtime_imports(node)


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The modules `name` imports: `from a import b` is `a.b` when that is a module, else `a`."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in _runtime_imports(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
            continue
        base = node.module or ""
        if node.level:
            anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
            base = ".".join(anchor + ([base] if base else []))
        for alias in node.names:
            out.add(f"{base}.{alias.name}" if f"{base}.{alias.name}" in modules else base)
    return out


def import_graph() -> dict[str, set[str]]:
    modules = all_modules()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def _inside(module: str, prefixes) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def offending(graph: dict[str, set[str]], importers, forbidden) -> list[str]:
    return sorted(f"{m} imports {t}" for m, targets in graph.items() if _inside(m, importers)
                  for t in targets if _inside(t, forbidden))


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def test_the_core_modules_named_exist(graph):
    assert [c for c in CORE if not any(_inside(m, [c]) for m in graph)] == []
    assert any(_inside(m, [RUNNING]) for m in graph)


def test_scenario_files_never_import_running(graph):
    assert offending(graph, ["seapot.scenario"], [RUNNING]) == []


def test_voxelhome_imports_neither_the_agent_nor_the_viewer(graph):
    assert offending(graph, ["voxelhome"], ["seapot", "web"]) == []


def test_the_agent_core_imports_nothing_above_it(graph):
    assert offending(graph, CORE, ABOVE_CORE) == []


def test_no_import_loop_among_seapot_modules(graph):
    seapot = {m: {t for t in ts if _inside(t, ["seapot"]) and t in graph and t != m}
              for m, ts in graph.items() if _inside(m, ["seapot"])}
    loops = _cycles(seapot)
    assert loops == [], "modules importing each other round a loop: " + "; ".join(", ".join(c) for c in loops)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def test_the_checks_see_function_level_imports_and_skip_type_only_ones(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import a.typed\nelse:\n    import a.other\n"
                   "def f():\n    from b import c\n")
    assert imports_of("m", src, {"b.c": src}) == {"typing", "a.other", "b.c"}
    assert _cycles({"x": {"y"}, "y": {"z"}, "z": {"x"}, "w": {"x"}}) == [["x", "y", "z"]]
