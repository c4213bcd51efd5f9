"""The package's layers: no import cycle, ``laws`` free of skfric, the 1D theory free of 3D.

The import graph is read from the source with :mod:`ast`. :func:`test_no_import_cycle` looks
at the imports a module runs when it is imported (its module body, class bodies and
module-level ``if``/``try`` blocks included): a cycle there can fail at import time.
:func:`test_no_import_cycle_through_functions` counts the imports inside functions too (they
run on first use): a cycle there is a lower layer reaching up into a higher one.
"""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "skfric"

#: Modules that make up the 3D stepping code (``skfric.stepping`` and all below it too).
KERNEL_MODULES = ("skfric.simulation", "skfric.stepping")


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules(root: Path) -> dict[str, Path]:
    return {_module_name(p, root): p for p in sorted(root.rglob("*.py"))}


def _module_level(tree: ast.Module):
    """The import statements that run when the module is imported."""
    todo = list(tree.body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            continue
        else:
            todo.extend(ast.iter_child_nodes(node))


def _all_imports(tree: ast.Module):
    return (n for n in ast.walk(tree) if isinstance(n, (ast.Import, ast.ImportFrom)))


def _targets(node, name: str, is_package: bool, known) -> set[str]:
    """The modules an import statement in module ``name`` loads (within ``known``)."""
    if isinstance(node, ast.Import):
        found = {a.name for a in node.names}
    else:
        if node.level:
            base = name.split(".")
            base = base[:len(base) - node.level + (1 if is_package else 0)]
            mod = ".".join(base + ([node.module] if node.module else []))
        else:
            mod = node.module or ""
        # ``from M import x``: the submodule M.x if there is one, else a name defined in M
        found = {f"{mod}.{a.name}" if f"{mod}.{a.name}" in known else mod for a in node.names}
    # a package is initialised before its submodules run: an edge to an enclosing package
    # is no cycle
    return {m for m in found if m in known and not name.startswith(m + ".")}


def _graph(module_level: bool = True) -> dict[str, set[str]]:
    mods = _modules(PACKAGE)
    graph = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        nodes = _module_level(tree) if module_level else _all_imports(tree)
        is_package = path.name == "__init__.py"
        graph[name] = set().union(*(_targets(n, name, is_package, mods) for n in nodes)) - {
            name}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph as a list of modules, or None."""
    state = {}
    stack = []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == "open":
                return stack[stack.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        state[node] = "done"
        stack.pop()
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_graph_sees_the_imports():
    graph = _graph()
    assert "skfric.analysis.common" in graph["skfric.analysis.sim1d"]
    assert "skfric.files" in graph["skfric.results"]


def test_no_import_cycle():
    cycle = _cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_no_import_cycle_through_functions():
    cycle = _cycle(_graph(module_level=False))
    assert cycle is None, "import cycle (function-level imports included): " + " -> ".join(
        cycle)


def test_laws_import_nothing_from_skfric():
    for path in sorted((ROOT / "laws").rglob("*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in _all_imports(tree):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""])
            assert not any(n == "skfric" or n.startswith("skfric.") for n in names), (
                f"{path.relative_to(ROOT)}:{node.lineno} imports from skfric")


def test_the_1d_theory_loads_no_3d_kernel():
    code = ("import sys, skfric.analysis, skfric.analysis.sim1d, skfric.analysis.plots, "
            "skfric.analysis.fit, skfric.analysis.validate, skfric.analysis.checks\n"
            "print('\\n'.join(sorted(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT).stdout.split()
    loaded = [m for m in out if any(m == k or m.startswith(k + ".") for k in KERNEL_MODULES)]
    assert loaded == []
