"""The Numba kernel cache keyed on all kernel sources (aeroctrl._kernel_cache): a callee's edit
gives its callers a fresh cache without any warm-up, different trees use different caches, the
key is the same in every process, an unwritable location falls back to Numba's default with
one warning, and old cache directories are pruned. Throwaway kernel trees in temporary
directories, run in fresh interpreters; nothing is written into the source tree."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from aeroctrl import _kernel_cache as K

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "aeroctrl"

CALLEE = "import numba\n@numba.njit(cache=True)\ndef value():\n    return {}\n"
CALLER = ("import numba\nfrom wu_callee import value\n"
          "@numba.njit(cache=True)\ndef twice():\n    return 2.0 * value()\n")
# a fresh interpreter: register the tree (or not), import the caller, call it; no .pyc files
# (an edit within the same second could otherwise load the callee's old bytecode)
RUN = """
import json, sys, warnings
sys.dont_write_bytecode = True
from aeroctrl import _kernel_cache as K
root, keyed = sys.argv[1], sys.argv[2] in ("keyed", "broken")
if keyed:
    K.register_tree("wu", root, ["wu_callee.py", "wu_caller.py"])
if sys.argv[2] == "broken":  # a bug in the key: the kernels must still be defined
    def source_key(name):
        raise ZeroDivisionError("a bug")
    K.source_key = source_key
sys.path.insert(0, root)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import wu_caller
    out = {"result": wu_caller.twice(), "hits": sum(wu_caller.twice.stats.cache_hits.values()),
           "path": wu_caller.twice._cache.cache_path,
           "dir": str(K.cache_dir("wu")) if keyed else None,
           "key": K.source_key("wu") if sys.argv[2] == "keyed" else None,
           "reason": K.fallback_reason("wu") if keyed else None}
print(json.dumps({**out, "warnings": [str(w.message) for w in caught]}))
"""


def _tree(where: Path, value: str) -> Path:
    where.mkdir(parents=True, exist_ok=True)
    (where / "wu_callee.py").write_text(CALLEE.format(value))
    (where / "wu_caller.py").write_text(CALLER)
    return where


def _env(numba_dir: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["NUMBA_CACHE_DIR"] = str(numba_dir)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _run(tree: Path, numba_dir: Path, keyed: bool | str = True, **env: str) -> dict:
    mode = keyed if isinstance(keyed, str) else "keyed" if keyed else "plain"
    out = subprocess.run([sys.executable, "-c", RUN, str(tree), mode],
                         capture_output=True, text=True, env={**_env(numba_dir), **env},
                         check=True)
    return json.loads(out.stdout.splitlines()[-1])


def test_a_callee_edit_reaches_its_caller_without_a_warm_up(tmp_path):
    """A cached caller that inlines a kernel of another file: after only the callee's file is
    edited (another value and size), Numba's own cache still returns the old callee's result
    (it checks the caller's file), the keyed cache a new key's directory and the new result;
    the original sources again give the first key and load from its cache; Numba's own cache
    files of the tree's modules in the tree are removed. Results exact (2 x 1.0, 2 x 5.25 in
    binary floating point)."""
    tree = _tree(tmp_path / "tree", "1.0")
    numba_dir = tmp_path / "numba"
    # what Numba alone would have cached in the tree (stale): the first keyed directory
    # removes it; files of other modules and bytecode stay
    legacy = tree / "__pycache__"
    legacy.mkdir()
    for name in ("wu_caller.twice-4.py311.nbi", "wu_caller.twice-4.py311.1.nbc",
                 "wu_caller.cpython-311.pyc", "other.f-1.py311.nbi"):
        (legacy / name).write_text("x")
    plain, first = _run(tree, numba_dir, keyed=False), _run(tree, numba_dir)
    assert sorted(p.name for p in legacy.iterdir()) == ["other.f-1.py311.nbi",
                                                        "wu_caller.cpython-311.pyc"]
    assert plain["result"] == first["result"] == 2.0
    assert Path(first["path"]).parent == Path(first["dir"])  # the locator chose it
    assert Path(first["dir"]).parent == numba_dir  # NUMBA_CACHE_DIR is the parent
    assert first["hits"] == 0 and first["warnings"] == [] and first["reason"] is None
    again = _run(tree, numba_dir)
    assert (again["key"], again["dir"], again["hits"]) == (first["key"], first["dir"], 1)

    (tree / "wu_callee.py").write_text(CALLEE.format("5.25"))
    assert _run(tree, numba_dir, keyed=False)["result"] == 2.0  # Numba's cache: stale
    edited = _run(tree, numba_dir)
    assert edited["result"] == 10.5 and edited["hits"] == 0
    assert edited["key"] != first["key"] and edited["dir"] != first["dir"]
    # the new key's directory pruned its siblings: the first one, just used, stays
    assert sorted(p.name for p in numba_dir.glob("wu-*")) == sorted(
        Path(r["dir"]).name for r in (first, edited))

    (tree / "wu_callee.py").write_text(CALLEE.format("1.0"))
    back = _run(tree, numba_dir)
    assert (back["result"], back["key"], back["dir"], back["hits"]) == (
        2.0, first["key"], first["dir"], 1)


def test_two_trees_use_separate_caches(tmp_path):
    """Two trees of the same module names, different callees, one ``NUMBA_CACHE_DIR``: each
    gets its own directory and result, and loads it again. Two trees of the same sources at
    different places get different directories too (the location is part of the key, as it
    is of Numba's own paths, so that a warm-up stamp never claims another checkout's
    kernels)."""
    numba_dir = tmp_path / "numba"
    a, b = _tree(tmp_path / "a", "1.0"), _tree(tmp_path / "b", "3.0")
    ra, rb = _run(a, numba_dir), _run(b, numba_dir)
    assert (ra["result"], rb["result"]) == (2.0, 6.0)
    assert ra["dir"] != rb["dir"] and Path(ra["dir"]).parent == Path(rb["dir"]).parent
    assert (_run(a, numba_dir)["hits"], _run(b, numba_dir)["hits"]) == (1, 1)
    c = _tree(tmp_path / "c", "1.0")
    rc = _run(c, numba_dir)
    assert rc["result"] == 2.0 and rc["dir"] not in (ra["dir"], rb["dir"])


STABLE = """
import json, sys, os
if sys.argv[1] == "numba-first":
    import numba
from aeroctrl import _kernel_cache as K
from aeroctrl.beam import linalg3
print(json.dumps({"key": K.source_key(), "dir": str(K.cache_dir()),
                  "path": linalg3.cross._cache.cache_path}))
"""


def test_the_package_key_is_the_same_in_every_process(tmp_path):
    """This process, a fresh interpreter that imports Numba before aeroctrl, one that imports
    aeroctrl first, and one with the environment of a warm-up's child (as the suite's warm-up
    starts them; an xdist worker is another such interpreter) compute the same key and cache
    directory, and a kernel module's kernels are located in it."""
    numba_dir = tmp_path / "numba"
    outs = []
    for order, extra in (("numba-first", {}), ("aeroctrl-first", {}),
                         ("aeroctrl-first", {"AEROCTRL_WARM_UP_CHILD": "1"})):
        env = {**_env(numba_dir), **extra}
        out = subprocess.run([sys.executable, "-c", STABLE, order], capture_output=True,
                             text=True, env=env, check=True, cwd=tmp_path)
        outs.append(json.loads(out.stdout.splitlines()[-1]))
    assert all(o["key"] == K.source_key() for o in outs)
    assert len({o["dir"] for o in outs}) == 1
    where = Path(outs[0]["dir"])
    assert where.parent == numba_dir and where.name.endswith(K.source_key()[:16])
    assert all(Path(o["path"]).parent == where for o in outs)


def test_an_unwritable_location_falls_back_to_numbas_default(tmp_path):
    """``NUMBA_CACHE_DIR`` under a regular file (nothing can be created there, even as root):
    one warning naming the directory and ``NUMBA_CACHE_DIR``, the kernel cached where Numba
    puts it by default (here the tree's ``__pycache__``), and it still computes."""
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    tree = _tree(tmp_path / "tree", "1.0")
    out = _run(tree, blocker / "numba")
    assert out["result"] == 2.0 and out["dir"] == "None"
    assert len(out["warnings"]) == 1, out["warnings"]
    assert "cannot write the keyed kernel cache" in out["warnings"][0]
    assert "NUMBA_CACHE_DIR" in out["warnings"][0] and out["reason"] in out["warnings"][0]
    assert Path(out["path"]) == tree / "__pycache__"


def test_numbas_locator_override_is_respected(tmp_path):
    """``NUMBA_CACHE_LOCATOR_CLASSES`` replaces Numba's locator list (the keyed one with it):
    Numba's choice stands; the reason names the variable, in one warning when the tree's
    directory is asked for (as the warm-up does for its stamp)."""
    tree = _tree(tmp_path / "tree", "1.0")
    out = _run(tree, tmp_path / "numba", NUMBA_CACHE_LOCATOR_CLASSES="InTreeCacheLocator")
    assert out["result"] == 2.0 and out["dir"] == "None"
    assert Path(out["path"]) == tree / "__pycache__"
    assert "NUMBA_CACHE_LOCATOR_CLASSES=InTreeCacheLocator" in out["reason"]
    assert out["warnings"] == [f"wu: {out['reason']}"]


def test_a_failing_key_falls_back_instead_of_failing_the_kernels(tmp_path):
    """An exception while keying (here a broken ``source_key``) leaves the kernel to Numba's
    default location, with one warning naming the exception, instead of failing the import
    that defines it."""
    tree = _tree(tmp_path / "tree", "1.0")
    out = _run(tree, tmp_path / "numba", keyed="broken")
    assert out["result"] == 2.0 and out["dir"] == "None"
    assert Path(out["path"]).parent == tmp_path / "numba"  # Numba's: NUMBA_CACHE_DIR/<dir>_<h>
    assert out["warnings"] == [f"wu: {out['reason']}"]
    assert "ZeroDivisionError('a bug')" in out["reason"]


def test_register_tree_checks_its_name(tmp_path):
    with pytest.raises(ValueError, match="name = 'a-b'; allowed: letters, digits and '_'"):
        K.register_tree("a-b", tmp_path, [])


def test_pruning_keeps_the_recent_and_the_current(tmp_path):
    """Of one tree's directories the current one (even the least recently used) and the
    newest others up to ``KEEP_GENERATIONS`` stay, and any used within ``MIN_IDLE_S``;
    another tree's stay until that tree is gone (then after ``MIN_IDLE_S``) or unused for
    ``OTHER_TREE_IDLE_S``; other names are never touched; a killed pruner's renamed directory
    goes after ``MIN_IDLE_S``. A second prune deletes nothing."""
    now = 1.0e9
    day = 86400.0

    def make(name: str, age: float, root: Path | None = None) -> Path:
        path = tmp_path / name
        path.mkdir()
        (path / "index.nbi").write_text("x")
        if root is not None:
            (path / "source-tree").write_text(f"{root}\n")
        os.utime(path, (now - age, now - age))
        return path

    alive = tmp_path / "alive"
    alive.mkdir()
    current = make("wu-aaaaaaaa-0000", 10 * day)
    mine = [make(f"wu-aaaaaaaa-000{i}", i * day) for i in range(1, 6)]
    recent = make("wu-aaaaaaaa-0009", K.MIN_IDLE_S / 2)
    other_alive = make("wu-bbbbbbbb-0001", 20 * day, alive)
    other_old = make("wu-bbbbbbbb-0002", K.OTHER_TREE_IDLE_S + day, alive)
    other_gone = make("wu-cccccccc-0001", 2 * K.MIN_IDLE_S, tmp_path / "deleted")
    other_gone_recent = make("wu-cccccccc-0002", K.MIN_IDLE_S / 2, tmp_path / "deleted")
    foreign = make("aero-aaaaaaaa-0001", 100 * day)
    left_old = make(".wu-aaaaaaaa-0007.pruned.123", 2 * K.MIN_IDLE_S)  # a killed pruner's
    left_new = make(".wu-aaaaaaaa-0008.pruned.124", K.MIN_IDLE_S / 2)  # another's, working
    removed = K.prune(tmp_path, "wu", keep=current, now=now)
    # the current, then the newest others: recent and mine[0] (KEEP_GENERATIONS = 3)
    kept_mine = {recent, *mine[:K.KEEP_GENERATIONS - 2]}
    assert set(removed) == (set(mine) - kept_mine) | {other_old, other_gone}
    for path in (current, *kept_mine, other_alive, other_gone_recent, foreign):
        assert path.is_dir(), path
    assert [p for p in tmp_path.iterdir() if ".pruned." in p.name] == [left_new]
    assert not left_old.exists()
    assert K.prune(tmp_path, "wu", keep=current, now=now) == []


def _module_level_imports(path: Path, module: str) -> set[str]:
    """The package's modules that ``module`` imports at module level."""
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    out: set[str] = set()
    stack = list(ast.parse(path.read_text()).body)
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.If, ast.Try)):
            stack += node.body + node.orelse + getattr(node, "finalbody", [])
            stack += [s for h in getattr(node, "handlers", []) for s in h.body]
        else:
            out |= _imports_of(node, package)
    return out


def _imports_of(node: ast.AST, package: str) -> set[str]:
    """The package's modules an import statement of a module of ``package`` imports: the named
    modules, and for a package's lazy export the module defining it."""
    out: set[str] = set()
    if isinstance(node, ast.ImportFrom):
        if node.level:
            base = package.split(".")[:len(package.split(".")) - node.level + 1]
            name = ".".join(base + ([node.module] if node.module else []))
        else:
            name = node.module or ""
        for cand in [name] + [f"{name}.{a.name}" for a in node.names]:
            if cand.split(".")[0] == "aeroctrl" and _file(cand) is not None:
                out.add(cand)
        for alias in node.names:  # a package's lazy export: the module defining it
            if name.split(".")[0] == "aeroctrl" and _file(f"{name}.{alias.name}") is None:
                out |= {m for m in [_lazy_target(name, alias.name)] if m}
    elif isinstance(node, ast.Import):
        out |= {a.name for a in node.names if a.name.split(".")[0] == "aeroctrl"}
    return out


def _lazy_target(package: str, name: str) -> str | None:
    """The module defining ``name`` when ``package`` exports it lazily (its ``__init__``'s
    ``_EXPORTS`` table, :mod:`aeroctrl._exports`), else ``None``."""
    init = _file(package)
    if init is None or init.name != "__init__.py":
        return None
    for node in ast.parse(init.read_text()).body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict)
                and any(getattr(t, "id", "") == "_EXPORTS" for t in node.targets)):
            table = ast.literal_eval(node.value)
            if name in table:
                return f"{package}.{table[name]}"
    return None


def test_a_lazy_export_resolves_to_its_defining_module():
    """``from aeroctrl.beam import BeamModel`` (a lazy export) reaches the module defining it,
    not only the package's ``__init__``; a plain submodule import and an unknown name do not
    go through the table."""
    assert _lazy_target("aeroctrl.beam", "BeamModel") == "aeroctrl.beam.model"
    assert _lazy_target("aeroctrl.beam", "no_such_name") is None
    assert _lazy_target("aeroctrl.beam.linalg3", "cross") is None  # a module, not a package
    found = set()
    for node in ast.parse("from . import BeamModel\nfrom .linalg3 import cross\n").body:
        found |= _imports_of(node, "aeroctrl.beam")
    assert found == {"aeroctrl.beam", "aeroctrl.beam.model", "aeroctrl.beam.linalg3"}


def _file(module: str) -> Path | None:
    base = ROOT.joinpath(*module.split("."))
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


def _caches(node: ast.AST) -> bool:
    """Whether a node calls ``jit``/``njit`` (any spelling, as a decorator or not) with
    ``cache=True`` or with ``**options`` (which may hold it)."""
    if not isinstance(node, ast.Call):
        return False
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
    return name in ("jit", "njit") and any(
        k.arg is None or (k.arg == "cache" and isinstance(k.value, ast.Constant)
                          and k.value.value is True) for k in node.keywords)


def test_the_key_covers_every_kernel_module_and_what_it_imports():
    """``KERNEL_MODULES`` are exactly the package's modules that call ``njit(cache=True)``
    (read with :mod:`ast`), and ``KERNEL_IMPORTS`` exactly the other package modules they
    import at module level, directly or through each other (whose values a kernel can have
    compiled in); the package's tree hashes those files."""
    cached = set()
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        if any(_caches(n) for n in ast.walk(tree)):
            rel = path.relative_to(ROOT).with_suffix("")
            cached.add(".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts))
    assert cached == set(K.KERNEL_MODULES)
    seen: set[str] = set()
    todo = list(K.KERNEL_MODULES)
    while todo:
        mod = todo.pop()
        if mod not in seen:
            seen.add(mod)
            todo += _module_level_imports(_file(mod), mod)
    assert seen - set(K.KERNEL_MODULES) == set(K.KERNEL_IMPORTS)
    files = {str(_file(m).relative_to(PACKAGE)) for m in seen}
    assert set(K._TREES[K.NAME].sources) == files


LOADS = """
import json, sys
from aeroctrl.workflows import warmup as w
if sys.argv[1] == "warm":
    w.warm_up(["control"])
    print(json.dumps({}))
else:
    with w.CompileMeter() as meter:
        w.PARTS["control"]()
    from aeroctrl import _kernel_cache as K
    print(json.dumps({"kernels": meter.kernels, "dir": str(K.cache_dir())}))
"""


def test_a_fresh_interpreter_loads_what_a_warm_up_compiled(tmp_path):
    """The suite's warm-up compiles in the xdist controller (and its children) and the workers
    load: a warm-up of the control part in one interpreter, then that part's calls in another
    (started elsewhere, Numba's cache where the suite has it) compile no kernel -- the second
    process computed the same key. (Loads, once the suite's warm-up ran; else the first
    interpreter compiles the part, about half a minute.)"""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT),
                                                        os.environ.get("PYTHONPATH", "")])}
    for step in ("warm", "load"):
        out = subprocess.run([sys.executable, "-c", LOADS, step], capture_output=True,
                             text=True, env=env, check=True, cwd=tmp_path)
    got = json.loads(out.stdout.splitlines()[-1])
    assert got["kernels"] == 0, got
    assert Path(got["dir"]).name.endswith(K.source_key()[:16])


def _defines_cached_kernel(node: ast.AST) -> bool:
    """Whether a function definition carries an ``njit``/``jit`` decorator with ``cache=True``."""
    if not isinstance(node, ast.FunctionDef):
        return False
    for dec in node.decorator_list:
        if isinstance(dec, ast.Call) and any(
                k.arg == "cache" and isinstance(k.value, ast.Constant) and k.value.value is True
                for k in dec.keywords):
            return True
    return False


def test_every_kernel_module_installs_the_keyed_locator_before_its_first_kernel():
    """Each package module that defines a ``cache=True`` kernel calls the locator's installer
    (``_keyed_kernel_cache()``, i.e. :func:`aeroctrl._kernel_cache.activate`) at module level
    before its first such kernel, so that no kernel depends on the import hook alone (another
    hook can run Numba's caching import first), and is listed in ``KERNEL_MODULES``."""
    missing, unlisted = [], []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        module = ".".join(rel.parts)
        if module == "aeroctrl._kernel_cache":
            continue
        body = ast.parse(path.read_text()).body
        first = next((i for i, n in enumerate(body) if _defines_cached_kernel(n)), None)
        if first is None:
            continue
        calls = [n for n in body[:first] if isinstance(n, ast.Expr)
                 and isinstance(n.value, ast.Call) and isinstance(n.value.func, ast.Name)
                 and n.value.func.id == "_keyed_kernel_cache"]
        if not calls:
            missing.append(module)
        if module not in K.KERNEL_MODULES:
            unlisted.append(module)
    assert not missing, f"modules defining cached kernels without the installer call: {missing}"
    assert not unlisted, f"modules defining cached kernels not in KERNEL_MODULES: {unlisted}"
