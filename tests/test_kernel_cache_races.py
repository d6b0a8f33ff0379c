"""The keyed Numba kernel cache (aeroctrl._kernel_cache) when the sources change while a
process runs, when an import hook bypasses the locator's installation, when the tree's own
location is read-only, and when a pruner meets a directory a running process uses.

Throwaway kernel trees in temporary directories, run in fresh interpreters (the results are
what the compiled kernels return: exact small binary floats); nothing is written into the
source tree or the user's home (``XDG_CACHE_HOME`` points into the test's directory).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

from aeroctrl import _kernel_cache as K

ROOT = Path(__file__).resolve().parents[1]

KERNEL = "import numba\n@numba.njit(cache=True)\ndef {name}():\n    return {body}\n"
CALLER = ("import numba\nfrom wu_callee import value\n"
          "@numba.njit(cache=True)\ndef twice():\n    return 2.0 * value()\n")
CONST_KERNEL = ("import numba\nfrom wu_const import C\n"
                "@numba.njit(cache=True)\ndef value():\n    return C\n")


def _env(tmp: Path, numba_dir: Path | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    if numba_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(numba_dir)
    env["XDG_CACHE_HOME"] = str(tmp / "xdg")  # Numba's user-wide cache, inside the test
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    return env


def _python(code: str, tmp: Path, *args: str, numba_dir: Path | None = None) -> dict:
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], capture_output=True,
                         text=True, env=_env(tmp, numba_dir), check=True, cwd=tmp)
    return json.loads(out.stdout.splitlines()[-1])


def _edit(path: Path, text: str) -> None:
    """Write ``text`` and move the file's time 1 s past its old one (as a later save; a
    filesystem with coarse timestamps could otherwise keep the old time)."""
    old = path.stat().st_mtime_ns
    path.write_text(text)
    os.utime(path, ns=(old + 10**9, old + 10**9))


# register the tree (all its files), import the modules named (after optional edits), report
LATE = """
import json, sys, warnings, os
sys.dont_write_bytecode = True
from aeroctrl import _kernel_cache as K
root, plan = sys.argv[1], json.loads(sys.argv[2])
K.register_tree("wu", root, sorted(f for f in os.listdir(root) if f.endswith(".py")))
sys.path.insert(0, root)
import importlib
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    for step in plan:
        if step[0] == "import":
            mod = importlib.import_module(step[1])
        else:  # edit: rewrite a file, its time 1 s later
            path = os.path.join(root, step[1])
            old = os.stat(path).st_mtime_ns
            with open(path, "w") as fh:
                fh.write(step[2])
            os.utime(path, ns=(old + 10**9, old + 10**9))
    fn = getattr(mod, plan[-1][2])
    out = {"result": fn(), "hits": sum(fn.stats.cache_hits.values()),
           "path": fn._cache.cache_path, "dir": str(K.cache_dir("wu")),
           "private": getattr(K, "_PRIVATE", {}).get("wu")}
print(json.dumps({**out, "warnings": [str(w.message) for w in caught]}))
"""


def test_a_callee_edited_after_the_key_never_reaches_the_shared_cache(tmp_path):
    """The reviewer's first reproduction: ``wu_a`` (a kernel) defined first computes the key;
    the callee is then edited on disk (1.0 -> 2.0) and the caller imported: it computes with
    the new callee (4.0) but into a private directory, with one warning naming the file, and
    that directory is gone after the process. With the callee reverted, a fresh process gets
    2.0 (the old code stored 4.0 under the original key, and the fresh process loaded it).
    ``cache_dir`` names the private directory in the late process."""
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "wu_a.py").write_text(KERNEL.format(name="a", body="0.5"))
    (tree / "wu_callee.py").write_text(KERNEL.format(name="value", body="1.0"))
    (tree / "wu_caller.py").write_text(CALLER)
    numba_dir = tmp_path / "numba"
    plan = [["import", "wu_a"], ["edit", "wu_callee.py", KERNEL.format(name="value", body="2.0")],
            ["import", "wu_caller", "twice"]]
    late = _python(LATE, tmp_path, tree, json.dumps(plan), numba_dir=numba_dir)
    assert late["result"] == 4.0 and late["hits"] == 0
    private = Path(late["private"])
    assert Path(late["path"]).parent == private and numba_dir not in private.parents
    assert Path(late["dir"]) == private  # what the warm-up's stamp would use
    assert not private.exists()  # removed at exit
    assert len(late["warnings"]) == 1, late["warnings"]
    assert str(tree / "wu_callee.py") in late["warnings"][0]
    assert "private directory" in late["warnings"][0]

    _edit(tree / "wu_callee.py", KERNEL.format(name="value", body="1.0"))
    fresh = _python(LATE, tmp_path, tree, json.dumps([["import", "wu_a"],
                                                      ["import", "wu_caller", "twice"]]),
                    numba_dir=numba_dir)
    assert fresh["result"] == 2.0 and fresh["private"] is None and fresh["warnings"] == []
    assert Path(fresh["path"]).parent == Path(fresh["dir"]) and numba_dir in Path(
        fresh["dir"]).parents


def test_a_constant_edited_before_the_first_kernel_is_not_keyed_on_its_new_value(tmp_path):
    """The reviewer's second reproduction: a constants module (``C = 1.0``) imported, then
    edited on disk to ``C = 2.0``, then the first kernel defined: the kernel has 1.0 compiled
    in and goes to a private directory (the snapshot, taken at registration, still has 1.0;
    the old code keyed it on 2.0). A fresh process with ``C = 2.0`` gets 2.0."""
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "wu_const.py").write_text("C = 1.0\n")
    (tree / "wu_kernel.py").write_text(CONST_KERNEL)
    numba_dir = tmp_path / "numba"
    plan = [["import", "wu_const"], ["edit", "wu_const.py", "C = 2.0\n"],
            ["import", "wu_kernel", "value"]]
    late = _python(LATE, tmp_path, tree, json.dumps(plan), numba_dir=numba_dir)
    assert late["result"] == 1.0 and late["private"] is not None
    assert Path(late["path"]).parent == Path(late["private"])
    assert len(late["warnings"]) == 1 and str(tree / "wu_const.py") in late["warnings"][0]
    fresh = _python(LATE, tmp_path, tree, json.dumps([["import", "wu_kernel", "value"]]),
                    numba_dir=numba_dir)
    assert fresh["result"] == 2.0 and fresh["private"] is None and fresh["hits"] == 0


def test_changed_source_compares_the_snapshot(tmp_path):
    """``changed_source``: nothing after registration; a file's new time, a new size, a
    removed file and a file that appeared are each reported by name."""
    tree = tmp_path / "t"
    tree.mkdir()
    for name in ("a.py", "b.py"):
        (tree / name).write_text("x = 1\n")
    K.register_tree("wu_probe", tree, ["a.py", "b.py", "c.py"])
    try:
        assert K.changed_source("wu_probe") is None
        st = (tree / "b.py").stat()
        os.utime(tree / "b.py", ns=(st.st_atime_ns, st.st_mtime_ns + 1))
        assert K.changed_source("wu_probe") == "b.py"
        os.utime(tree / "b.py", ns=(st.st_atime_ns, st.st_mtime_ns))
        assert K.changed_source("wu_probe") is None
        (tree / "c.py").write_text("")
        assert K.changed_source("wu_probe") == "c.py"
        (tree / "c.py").unlink()
        (tree / "a.py").unlink()
        assert K.changed_source("wu_probe") == "a.py"
    finally:
        K._TREES.pop("wu_probe")
        K._tree_of.cache_clear()


HOOKED = """
import importlib.machinery, json, sys, warnings
import aeroctrl
from aeroctrl import _kernel_cache as K

class Finder:  # a generic hook (tracing, type checking): resolves numba* itself
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in ("numba", "llvmlite"):
            return importlib.machinery.PathFinder.find_spec(name, path, target)
        return None

sys.meta_path.insert(0, Finder())
if sys.argv[1] == "blocked":  # and code that keeps the locator out of Numba's list
    K._install = lambda caching: None
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from aeroctrl.beam import linalg3
    import numba.core.caching as caching
    out = {"path": linalg3.cross._cache.cache_path, "dir": str(K.cache_dir()),
           "reason": K.fallback_reason(), "installed": getattr(K, "installed", lambda: None)(),
           "first": caching.CacheImpl._locator_classes[0].__name__}
print(json.dumps({**out, "warnings": [str(w.message) for w in caught]}))
"""


def test_a_hook_ahead_of_the_installer_does_not_bypass_the_keyed_locator(tmp_path):
    """The reviewer's reproduction: a finder at ``sys.meta_path[0]`` after ``import aeroctrl``
    executes ``numba.core.caching`` itself (the installing hook never runs): the kernel module
    installs the locator after its ``import numba``, and its kernels are in the keyed
    directory. Where the locator still is not in Numba's list, the directory is not used and
    the reason says so (one warning; the warm-up's stamp then goes to Numba's default
    place)."""
    numba_dir = tmp_path / "numba"
    ok = _python(HOOKED, tmp_path, "plain", numba_dir=numba_dir)
    assert ok["installed"] and ok["first"] == "KeyedCacheLocator" and ok["reason"] is None
    assert Path(ok["path"]).parent == Path(ok["dir"]) and Path(ok["dir"]).parent == numba_dir
    assert ok["warnings"] == []
    blocked = _python(HOOKED, tmp_path, "blocked", numba_dir=numba_dir)
    assert not blocked["installed"] and blocked["dir"] == "None"
    assert "not in Numba's locator list" in blocked["reason"]
    assert blocked["warnings"] == [f"aeroctrl: {blocked['reason']}"]


READ_ONLY = """
import json, sys, warnings, os
sys.dont_write_bytecode = True
from aeroctrl import _kernel_cache as K
root, blocked = sys.argv[1], sys.argv[2].split(",")
K.register_tree("wu", root, ["wu_callee.py", "wu_caller.py"])
real = K._writable

def writable(where):  # the code's own writability check: these places are read-only
    if any(str(where).startswith(b) for b in blocked if b):
        raise PermissionError(13, "Permission denied")
    real(where)

K._writable = writable
sys.path.insert(0, root)
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import wu_caller
    out = {"result": wu_caller.twice(), "path": wu_caller.twice._cache.cache_path,
           "dir": str(K.cache_dir("wu")), "reason": K.fallback_reason("wu")}
print(json.dumps({**out, "warnings": [str(w.message) for w in caught]}))
"""


def test_a_read_only_tree_uses_a_keyed_directory_in_numbas_user_wide_cache(tmp_path):
    """No ``NUMBA_CACHE_DIR`` and the tree's ``__pycache__`` not writable (the writability
    check made to refuse it: as root, permissions would not): the keyed directory goes under
    Numba's user-wide cache directory, without a warning. When that is refused too: Numba's
    default, one warning naming both places."""
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "wu_callee.py").write_text(KERNEL.format(name="value", body="1.0"))
    (tree / "wu_caller.py").write_text(CALLER)
    user = tmp_path / "xdg" / "numba"
    out = _python(READ_ONLY, tmp_path, tree, str(tree / "__pycache__"))
    assert out["result"] == 2.0 and out["reason"] is None and out["warnings"] == []
    assert Path(out["dir"]).parent == user and Path(out["path"]).parent == Path(out["dir"])
    both = _python(READ_ONLY, tmp_path, tree, f"{tree / '__pycache__'},{user}")
    assert both["result"] == 2.0 and both["dir"] == "None"
    assert len(both["warnings"]) == 1 and both["reason"] in both["warnings"][0]
    assert str(tree / "__pycache__") in both["reason"] and str(user) in both["reason"]


HOLD = """
import sys
from aeroctrl import _kernel_cache as K
K.register_tree("wu", sys.argv[1], ["wu_callee.py"])
print(K.cache_dir("wu"), flush=True)
sys.stdin.readline()
"""


def test_the_pruner_skips_a_directory_a_running_process_uses(tmp_path):
    """A process using its cache directory (opened by ``cache_dir``) holds a shared lock on it
    for its life: a pruner that finds the directory idle by its time (3 days unused, beyond
    ``KEEP_GENERATIONS``) leaves it while the process runs, and prunes it after it ended; an
    unlocked sibling as old goes at once."""
    tree = tmp_path / "tree"
    tree.mkdir()
    (tree / "wu_callee.py").write_text("x = 1\n")
    numba_dir = tmp_path / "numba"
    child = subprocess.Popen([sys.executable, "-c", HOLD, str(tree)], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, text=True, env=_env(tmp_path, numba_dir))
    try:
        held = Path(child.stdout.readline().strip())
        assert held.parent == numba_dir and (held / "in-use.lock").is_file()
        now = time.time()
        prefix = held.name.rsplit("-", 1)[0]

        def make(suffix: str, age_days: float) -> Path:
            path = numba_dir / f"{prefix}-{suffix}"
            path.mkdir(exist_ok=True)
            os.utime(path, (now - age_days * 86400.0,) * 2)
            return path

        current = make("c000", 0.0)
        newer = [make("c001", 1.0), make("c002", 2.0)]  # kept: the newest two others
        os.utime(held, (now - 3 * 86400.0,) * 2)
        unlocked = make("c004", 4.0)
        assert K.prune(numba_dir, "wu", keep=current, now=now) == [unlocked]
        assert held.is_dir() and all(p.is_dir() for p in newer)
    finally:
        child.communicate("\n", timeout=60)
    assert K.prune(numba_dir, "wu", keep=current, now=now) == [held]
