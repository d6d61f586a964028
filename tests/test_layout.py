"""The layout of the packages (docs/architecture.md): which module may import which.

Every ``.py`` under ``homog/``, ``simulators/`` and ``calib/`` is parsed with :mod:`ast` (nothing is
imported) and every ``import`` statement is collected: module level, inside functions, under
``if TYPE_CHECKING:``, all of them. A lazy import only moves a circle from import time to run time,
so it counts. ``from X import Y`` is an import of ``X`` and, when ``Y`` is a submodule, of ``X.Y``.
Imports made by name at run time (``importlib.import_module``, the engine registry) are not
statements and are not in the graph.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("homog", "simulators", "calib")


def _module_name(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    """Every project module, ``dotted.name -> path``."""
    return {_module_name(p): p for pkg in PACKAGES for p in sorted((ROOT / pkg).rglob("*.py"))}


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules that ``name`` (at ``path``) imports, anywhere in its body.

    Importing ``a.b.c`` runs ``a``, ``a.b`` and ``a.b.c``; the packages that hold ``name`` itself
    are left out (they are imported before ``name`` is, so importing a submodule of one's own
    package needs nothing more from its ``__init__``), but a name taken from such a package
    (``from . import something_its_init_defines``) is an import of that ``__init__``.
    """
    is_package = path.name == "__init__.py"
    package = name if is_package else name.rpartition(".")[0]
    parts = name.split(".")
    ancestors = {".".join(parts[:i]) for i in range(1, len(parts) + (1 if is_package else 0))}
    found: set[str] = set()

    def add(module: str) -> None:
        bits = module.split(".")
        found.update(p for p in (".".join(bits[:i]) for i in range(1, len(bits) + 1)) if p not in ancestors)

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                add(a.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module
            add(source)
            for a in node.names:
                if f"{source}.{a.name}" in modules:
                    add(f"{source}.{a.name}")
                else:  # a name the module defines: its body must have run
                    found.add(source)
    return {m for m in found if m in modules and m != name}


def import_graph() -> dict[str, set[str]]:
    """``module -> the project modules it imports``."""
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle ``[a, b, ..., a]``, or None (depth-first search, deterministic order)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def all_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected group of more than one module, each as one circle through it."""
    cycles = []
    remaining = {k: set(v) for k, v in graph.items()}
    while (cycle := find_cycle(remaining)) is not None:
        cycles.append(cycle)
        remaining[cycle[-2]].discard(cycle[-1])  # break this edge, look for another circle
    return cycles


def engines() -> list[str]:
    """The engine packages: every folder of ``simulators/`` with a ``simulator.py``."""
    return sorted(p.parent.name for p in (ROOT / "simulators").glob("*/simulator.py"))


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_engines_found():
    assert {"dem", "linear", "lammps", "pymunk2d"} <= set(engines())


def test_no_import_circle():
    graph = import_graph()
    assert len(graph) > 100 and graph["calib.calibrate"]  # the walk found the code
    cycles = all_cycles(graph)
    assert not cycles, "import circles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_engine_imports_another():
    graph = import_graph()
    wrong = [f"{m} -> {t}" for e in engines() for m, targets in graph.items() if _within(m, f"simulators.{e}")
             for t in sorted(targets) for other in engines()
             if other != e and _within(t, f"simulators.{other}")]
    assert not wrong, "engine imports another engine:\n" + "\n".join(wrong)


def test_packages_import_only_to_their_left():
    graph = import_graph()
    forbidden = {"homog": ("simulators", "calib"), "simulators": ("calib",)}
    wrong = [f"{m} -> {t}" for m, targets in graph.items() for t in sorted(targets)
             for pkg, banned in forbidden.items() if _within(m, pkg) and any(_within(t, b) for b in banned)]
    assert not wrong, "import against the layout homog <- simulators <- calib:\n" + "\n".join(wrong)


def test_walk_sees_lazy_and_type_checking_imports(tmp_path):
    """The walk itself: a circle made only of a function-level and a TYPE_CHECKING import is found."""
    pkg = tmp_path / "calib"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("def f():\n    from .b import g\n")
    (pkg / "b.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from . import a\n")
    (pkg / "c.py").write_text("from . import a, name_from_init\n")
    other = tmp_path / "simulators"
    other.mkdir()
    (other / "__init__.py").write_text("")
    (other / "d.py").write_text("import calib.c\nfrom calib import b\n")
    modules = {_module_name(p, tmp_path): p for p in sorted(tmp_path.rglob("*.py"))}
    graph = {n: _imports(n, p, modules) for n, p in modules.items()}
    assert graph["calib.a"] == {"calib.b"}
    assert graph["calib.b"] == {"calib.a"}
    assert graph["calib.c"] == {"calib", "calib.a"}
    assert graph["simulators.d"] == {"calib", "calib.b", "calib.c"}
    assert find_cycle(graph) == ["calib.a", "calib.b", "calib.a"]



def _reach(graph: dict[str, set[str]], start: str) -> set[str]:
    seen, todo = set(), [start]
    while todo:
        for nxt in graph[todo.pop()] - seen:
            seen.add(nxt)
            todo.append(nxt)
    return seen


def test_settings_import_no_behaviour():
    """Checking a method name and its options needs the method table's names, not the solvers."""
    reached = _reach(import_graph(), "calib.settings")
    assert "calib.method_specs" in reached
    assert not reached & {"calib.methods", "calib.calibrate", "calib.descent", "calib.scaled", "calib.evaluate",
                          "calib.problem"}, sorted(reached)
