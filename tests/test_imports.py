"""The layering of the package (README "Layout"), checked on every import statement.

Every ``import`` and ``from ... import`` in the package -- at module level or inside a function
-- is read with :mod:`ast` (imports under ``if TYPE_CHECKING:`` are not run and are skipped).
The rules:

* the leaves ``errors``, ``scaling``, ``io``, ``_exports`` (the lazy namespaces),
  ``_kernel_cache`` (the keyed Numba cache location) and
  ``_progress`` (progress bars, the first-compilation notice) import no
  other part of the package but ``errors``; ``lti`` imports only the leaves (``scaling``, and
  ``io``/``errors`` to save and load itself); ``case`` only the leaves;
* ``aero`` and ``beam`` build on ``case``, ``lattice``, ``lti`` and the leaves and never import
  each other;
* ``rom`` imports only ``lti`` and the leaves; ``control`` the same plus the generic schema
  machinery ``case.schema`` (which controller specs validate with) and the memory budget
  ``case.budget`` (which an MPC's condensed QP is checked against); both import only
  ``errors``; ``sim`` only ``control``, ``lti`` and the leaves;
* ``coupling`` and ``analysis`` may use ``aero``, ``beam``, ``case``, ``lattice``, ``lti``,
  ``rom`` (analysis) and the leaves;
* no core module imports ``cli``, ``plotting``, ``workflows``, ``benchmarks`` or
  ``__main__`` (``python -m aeroctrl``: the command line) (figures are drawn from results, the
  command line only parses and prints);
* no import cycles between modules.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "aeroctrl"
LEAVES = {"errors", "scaling", "io", "_exports", "_kernel_cache", "_progress"}
FRONT = {"cli", "plotting", "workflows", "benchmarks", "__main__"}
CASE_LEAVES = {"case.schema", "case.budget"}
"""Modules of ``case`` that import only ``errors``, layered on their own."""
ALLOWED = {
    "errors": set(),
    "_exports": set(),
    "_kernel_cache": set(),
    "_progress": set(),
    "scaling": set(),
    "io": {"errors"},
    "lti": LEAVES,
    "case": LEAVES,
    "case.schema": {"errors"},
    "case.budget": {"errors"},
    "lattice": LEAVES | {"case"},
    "aero": LEAVES | {"case", "lattice", "lti"},
    "beam": LEAVES | {"case", "lti"},
    "rom": LEAVES | {"lti"},
    "control": LEAVES | {"lti", "case.schema", "case.budget"},
    "sim": LEAVES | {"lti", "control"},
    "coupling": LEAVES | {"case", "lattice", "lti", "aero", "beam"},
    "analysis": LEAVES | {"case", "lattice", "lti", "aero", "beam", "coupling", "rom"},
}


def _module(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _type_checking_lines(tree: ast.AST) -> set[int]:
    skip: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            for sub in node.body:
                skip.update(range(sub.lineno, (sub.end_lineno or sub.lineno) + 1))
    return skip


def imports() -> dict[str, set[str]]:
    """``module -> {aeroctrl modules it imports at run time}``."""
    out: dict[str, set[str]] = {}
    modules = {_module(p) for p in PACKAGE.rglob("*.py")}
    for path in PACKAGE.rglob("*.py"):
        mod = _module(path)
        tree = ast.parse(path.read_text())
        skip = _type_checking_lines(tree)
        pkg = mod.split(".") if path.name == "__init__.py" else mod.split(".")[:-1]
        found: set[str] = set()
        for node in ast.walk(tree):
            if getattr(node, "lineno", None) in skip:
                continue
            if isinstance(node, ast.ImportFrom):
                base = (".".join(pkg[:len(pkg) - node.level + 1] + ([node.module] if node.module
                                                                    else []))
                        if node.level else node.module or "")
                if not base.startswith("aeroctrl"):
                    continue
                for alias in node.names:
                    sub = f"{base}.{alias.name}"
                    found.add(sub if sub in modules else base)
            elif isinstance(node, ast.Import):
                found.update(a.name for a in node.names if a.name.startswith("aeroctrl"))
        out[mod] = {m for m in found if m != mod}
    return out


def _area(module: str) -> str:
    """``aeroctrl.case.schema`` -> ``case.schema`` if listed (:data:`CASE_LEAVES`), else the
    first component."""
    rest = module.split(".")[1:]
    if not rest:
        return ""
    two = ".".join(rest[:2])
    return two if two in CASE_LEAVES else rest[0]


def violations() -> list[str]:
    bad = []
    for mod, deps in sorted(imports().items()):
        area = _area(mod)
        if area in ("", *FRONT):  # the flat namespace and the front ends may import anything
            continue
        for dep in sorted(deps):
            target = _area(dep)
            if target == area or (target in CASE_LEAVES and area == "case"):
                continue
            if target in FRONT:
                bad.append(f"{mod} imports {dep}: no core module imports {target}")
            elif area in ALLOWED and target not in ALLOWED[area] and not (
                    target in CASE_LEAVES and "case" in ALLOWED[area]):
                bad.append(f"{mod} imports {dep}: {area} may import only "
                           f"{', '.join(sorted(ALLOWED[area])) or 'nothing'}")
            elif area not in ALLOWED:
                bad.append(f"{mod}: area {area!r} has no layering rule")
    return bad


def cycles() -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    graph = imports()
    for deps in graph.values():
        for d in deps:
            graph.setdefault(d, set())
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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
    return out


def test_the_scanner_sees_function_level_and_relative_imports():
    deps = imports()
    assert "aeroctrl.lti" in deps["aeroctrl.rom.core"]
    assert "aeroctrl.errors" in deps["aeroctrl.io.files"]
    assert any(d.startswith("aeroctrl.coupling.linear") for d in
    deps["aeroctrl.coupling.interface"])


def test_layering():
    assert violations() == []


def test_no_import_cycles():
    assert cycles() == []


@pytest.mark.parametrize("area", sorted(ALLOWED))
def test_every_area_exists(area):
    root = PACKAGE / area.replace(".", "/")
    assert root.is_dir() or root.with_suffix(".py").is_file()


PACKAGES = ("aeroctrl", "aeroctrl.aero", "aeroctrl.analysis", "aeroctrl.beam", "aeroctrl.case",
            "aeroctrl.control", "aeroctrl.coupling", "aeroctrl.rom", "aeroctrl.sim",
            "aeroctrl.workflows.gla")


@pytest.mark.parametrize("package", PACKAGES)
def test_every_exported_name_resolves(package):
    """The flat namespaces are lazy (:func:`aeroctrl._exports.lazy_exports`): every name of
    ``__all__`` must import, and ``dir()`` lists them for completion."""
    import importlib

    mod = importlib.import_module(package)
    missing = [n for n in mod.__all__ if getattr(mod, n, None) is None]
    assert missing == []
    assert set(mod.__all__) <= set(dir(mod))


def test_import_aeroctrl_loads_no_solver():
    """``import aeroctrl`` (and so every command-line call) loads neither Numba nor SciPy."""
    import subprocess
    import sys

    code = ("import sys, aeroctrl; bad = [m for m in ('numba', 'scipy', 'casadi', 'cvxpy') "
            "if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
