"""No import cycles in the package: a static check over every import statement of every module,
those inside functions included (the simulate → compiled → sampled → simulate cycle of old ran
through imports inside functions, which a check of top-level imports alone would miss)."""
import ast
import textwrap
from pathlib import Path

import mm_casadi

PACKAGE = Path(mm_casadi.__file__).parent


def import_graph(package: Path) -> dict:
    """``{module: {modules it imports}}`` within ``package`` (dotted names; a package is its
    ``__init__``), from every ``import`` / ``from … import`` anywhere in each file (``ast.walk``)."""
    modules = {}
    for path in package.rglob("*.py"):
        parts = list(path.relative_to(package.parent).with_suffix("").parts)
        is_package = parts[-1] == "__init__"
        modules[".".join(parts[:-1] if is_package else parts)] = (path, is_package)
    graph = {name: set() for name in modules}
    for name, (path, is_package) in modules.items():
        here = name if is_package else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            targets = []
            if isinstance(node, ast.Import):
                targets = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    up = here.split(".")[:len(here.split(".")) - node.level + 1]
                    base = ".".join(up + ([node.module] if node.module else []))
                # `from pkg import sub` imports the submodule; `from mod import name` the module
                targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names]
            for target in targets:
                while target not in modules and "." in target:
                    target = target.rpartition(".")[0]
                if target in modules and target != name:
                    graph[name].add(target)
    return graph


def cycles(graph: dict) -> list:
    """The strongly connected components of ``graph`` with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_check_finds_a_cycle_through_imports_inside_functions(tmp_path):
    """The old cycle in miniature: top-level imports alone are acyclic, the one inside a function closes it."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "simulate.py").write_text(textwrap.dedent("""
        def simulate():
            from .compiled import compiled_for
            return compiled_for()
    """))
    (pkg / "compiled.py").write_text("from .sampled import sampling_grid\n")
    (pkg / "sampled.py").write_text("from .simulate import simulate\nfrom . import helpers\n")
    (pkg / "helpers.py").write_text("import numpy\n")
    graph = import_graph(pkg)
    assert graph["pkg.sampled"] == {"pkg.simulate", "pkg.helpers"}
    assert cycles(graph) == [["pkg.compiled", "pkg.sampled", "pkg.simulate"]]
    (pkg / "simulate.py").write_text("def simulate():\n    pass\n")
    assert cycles(import_graph(pkg)) == []


def test_the_package_has_no_import_cycle():
    graph = import_graph(PACKAGE)
    assert {"mm_casadi.simulate", "mm_casadi.laws.base", "mm_casadi.compiled"} <= set(graph)
    assert "mm_casadi.backends" in graph["mm_casadi.compiled"]  # imports inside modules are seen
    assert cycles(graph) == []


def test_the_engine_imports_no_backend():
    """simulate imports the backend registry, never an integrator (those register themselves)."""
    reached, todo = set(), ["mm_casadi.simulate"]
    graph = import_graph(PACKAGE)
    while todo:
        for w in graph[todo.pop()] - reached:
            reached.add(w)
            todo.append(w)
    assert not reached & {"mm_casadi.continuous", "mm_casadi.compiled", "mm_casadi.sampled", "mm_casadi.codegen"}
