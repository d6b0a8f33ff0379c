"""Numba's on-disk kernel cache in a directory keyed on all kernel sources.

Numba validates a cached kernel against its own source file only: a kernel that calls a kernel
of another file, compiled into it, keeps the callee's old machine code after only the callee's
file changed (an edit, a package update). So the kernels of a source tree are cached in::

    <parent>/<name>-<tree>-<key>/

``<key>`` hashes the sources of every kernel module of the tree and every module of the tree
they import at module level (constants such as layouts and tolerances are frozen into the
compiled code), the tree's location and the Python, Numba and llvmlite versions; ``<tree>``
hashes the location alone. Any change of any of those sources gives a fresh, separate cache and
unchanged sources share one: nothing is ever flushed. ``<parent>`` is ``NUMBA_CACHE_DIR`` when
it is set, else the tree's own ``__pycache__``, else (not writable) Numba's user-wide cache
directory. For aeroctrl the modules are :data:`KERNEL_MODULES` and :data:`KERNEL_IMPORTS` (a
test checks both lists against the package's sources).

The key is of the sources as the process imports them: they are read when the tree is
registered (for aeroctrl at ``import aeroctrl``, before any submodule; :func:`snapshot`), and
each kernel definition compares the files' times and sizes with that (:func:`changed_source`,
``os.stat`` only). After a change (an update under a running process, before a late import of
a kernel module) the tree's kernels go to a private temporary directory for the rest of the
process, with one warning: never to the shared directory under a key that does not describe
what they were compiled from, and never to Numba's unkeyed default.

The location is a cache locator put in front of Numba's (``CacheImpl._locator_classes``), which
Numba asks when a kernel is defined; it answers only for files inside a registered tree, so a
user's own kernels and other libraries keep Numba's default places. ``import aeroctrl`` does not
import Numba: the locator is installed as soon as ``numba.core.caching`` is imported (at once
when it already is), and again (idempotently) by each kernel module after its ``import numba``,
in case another import hook ran that import. Where the keyed directory cannot be used -- it
cannot be created or written, ``NUMBA_CACHE_LOCATOR_CLASSES`` replaces Numba's locators, the
locator is not in Numba's list (:func:`installed`), this Numba has no locator list, or keying
failed -- Numba's default behaviour applies, and one warning per process gives the reason
(:func:`fallback_reason`).

A new key's directory prunes the tree's older ones: it keeps the :data:`KEEP_GENERATIONS` most
recently used (a process marks its directory used when it starts using it) and those used in
the last :data:`MIN_IDLE_S` seconds, and never one a running process holds a shared lock on
(each holds one on its directory's lock file for its life); directories of another tree go
when that tree no longer exists or after :data:`OTHER_TREE_IDLE_S` unused. A directory is
renamed away before it is deleted, so that no process sees half of one; a process still using
a pruned one finds its cache empty and recompiles into it (Numba creates the directory again
when it saves). It also deletes Numba's own cache files of the tree's sources from the tree's
``__pycache__`` directories (:func:`remove_in_tree_caches`: what an older aeroctrl left, never
read again).
"""

from __future__ import annotations

import functools
import os
import sys
import time
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, NamedTuple

if TYPE_CHECKING:
    from pathlib import Path

# nothing heavier at module level (hashlib, tempfile, ... where used): ``import aeroctrl``
# runs this module

KERNEL_MODULES = (
    "aeroctrl.aero.kernels", "aeroctrl.aero.farfield", "aeroctrl.aero.linear_kernels",
    "aeroctrl.aero.rigid", "aeroctrl.aero.step_kernels", "aeroctrl.aero.vertex_kernels",
    "aeroctrl.beam.rotations", "aeroctrl.beam.linalg3", "aeroctrl.beam.quaternions",
    "aeroctrl.beam.points", "aeroctrl.beam.elements", "aeroctrl.beam.scatter",
    "aeroctrl.beam.band_newton",
    "aeroctrl.coupling.kernels", "aeroctrl.control.backends.ldl",
    "aeroctrl.control.backends.fast", "aeroctrl.control.backends.fast_dual",
    "aeroctrl.control.backends.fast_primal",
    "aeroctrl.control.lqr",
)
"""The modules that define ``njit(cache=True)`` kernels."""

KERNEL_IMPORTS = (
    "aeroctrl._kernel_cache", "aeroctrl.case.beam", "aeroctrl.case.load",
    "aeroctrl.case.schema", "aeroctrl.case.sections",
    "aeroctrl.control.backends.base", "aeroctrl.control.backends.fast_layout",
    "aeroctrl.control.estimation", "aeroctrl.control.law", "aeroctrl.control.model",
    "aeroctrl.control.qp", "aeroctrl.errors", "aeroctrl.io.files", "aeroctrl.lattice",
    "aeroctrl.lti", "aeroctrl.scaling",
)
"""The other modules of the package that the kernel modules import at module level, directly or
through one another: their values (a layout's offsets, a constant) can be compiled in (this
module among them: each kernel module makes sure the keyed locator is installed)."""

NAME = "aeroctrl"
"""The package's tree name (the prefix of its cache directories)."""

KEEP_GENERATIONS = 3
"""Cache directories of one tree kept by the pruning, the current one included."""

MIN_IDLE_S = 600.0
"""A tree's directory used more recently than this (s) is never pruned."""

OTHER_TREE_IDLE_S = 30 * 86400.0
"""Another tree's directory unused for this long (s) is pruned (at once if the tree is gone)."""

_TREE_FILE = "source-tree"  # in each cache directory: the tree's root


class Tree(NamedTuple):
    """A source tree whose kernels are cached under one key.

    Attributes
    ----------
    name
        Prefix of its cache directories (letters, digits, ``_``).
    root
        Its directory (resolved); kernels defined in files under it are located here.
    sources
        The files hashed into the key, relative to ``root``.
    """

    name: str
    root: str
    sources: tuple[str, ...]


_TREES: dict[str, Tree] = {}
_DIRS: dict[str, tuple[Path | None, str]] = {}  # name -> (directory, fallback reason)
_INSTALL: dict[str, str] = {}  # "reason": why no locator could be installed
_WARNED: set[str] = set()
# name -> {source: (mtime_ns, size, contents) or None (missing)}: the sources as they were when
# the tree was registered (the package's: at ``import aeroctrl``, before its submodules); the
# contents are hashed when the key is first needed (hashlib's import alone takes 3 ms), then
# replaced by their SHA-256
_SNAPSHOT: dict[str, dict[str, tuple[int, int, bytes | str] | None]] = {}
_PRIVATE: dict[str, str] = {}  # name -> this process's own directory after a source changed
_LOCKS: dict[str, int] = {}  # name -> descriptor holding the shared lock on its directory
_LOCK_FILE = "in-use.lock"  # in each cache directory: shared-locked by the processes using it


def _module_file(module: str) -> str:
    """The file of a package module, relative to the package's directory."""
    parts = module.split(".")[1:]
    return "/".join(parts) + ".py"


def register_tree(name: str, root: str | os.PathLike[str], sources: Iterable[str]) -> Tree:
    """Cache the kernels defined under ``root`` in a directory keyed on ``sources``.

    To be called before the tree's first kernel is defined (aeroctrl registers itself in its
    package import). Registering the same name again replaces the tree (for this process's
    later kernels).

    Parameters
    ----------
    name
        Prefix of the cache directories: letters, digits and ``_``.
    root
        The tree's directory.
    sources
        Files relative to ``root`` whose contents make the key: every file that defines a
        cached kernel and every file of the tree those import.

    Returns
    -------
    Tree
        The registered tree.
    """
    if not name or not name.replace("_", "").isalnum():
        raise ValueError(f"register_tree: name = {name!r}; allowed: letters, digits and '_'")
    tree = Tree(name, os.path.realpath(root), tuple(sorted(set(sources))))
    _TREES[name] = tree
    _DIRS.pop(name, None)
    _PRIVATE.pop(name, None)
    _SNAPSHOT[name] = snapshot(tree)
    _tree_of.cache_clear()
    activate()
    return tree


def snapshot(tree: Tree) -> dict[str, tuple[int, int, bytes | str] | None]:
    """The state of a tree's sources now: each file's modification time (ns), size (bytes) and
    contents, ``None`` for a missing file (:func:`source_key` hashes them). Stat before
    reading: a change while it is read shows as a changed time later.

    Parameters
    ----------
    tree
        The tree.

    Returns
    -------
    dict
        ``{source: (mtime_ns, size, contents) or None}``.
    """
    out: dict[str, tuple[int, int, bytes | str] | None] = {}
    for rel in tree.sources:
        path = os.path.join(tree.root, rel)
        try:
            st = os.stat(path)
            with open(path, "rb") as fh:
                out[rel] = (st.st_mtime_ns, st.st_size, fh.read())
        except OSError:
            out[rel] = None
    return out


@functools.cache
def _paths(tree: Tree) -> tuple[tuple[str, str], ...]:
    return tuple((rel, os.path.join(tree.root, rel)) for rel in tree.sources)


def changed_source(name: str = NAME) -> str | None:
    """The first of a tree's sources whose modification time or size differ from the snapshot
    the key is computed from (a file that appeared or disappeared counts), or ``None``. Only
    ``os.stat`` per file (about 2 us each): run at every kernel definition, since a kernel
    module is compiled from what is on disk when it is imported, which may be after an update.

    Parameters
    ----------
    name
        A registered tree (default the package).

    Returns
    -------
    str or None
        The changed file, relative to the tree's root.
    """
    tree = _TREES[name]
    snap = _SNAPSHOT[name]
    stat = os.stat
    for rel, path in _paths(tree):
        then = snap.get(rel)
        try:
            st = stat(path)
        except OSError:
            if then is not None:
                return rel
            continue
        if then is None or (st.st_mtime_ns, st.st_size) != then[:2]:
            return rel
    return None


def source_key(name: str = NAME) -> str:
    """The key of a tree's sources: SHA-256 (hex) of its location, the Python, Numba and
    llvmlite versions and each source file's relative path and contents' hash as the snapshot
    taken when the tree was registered has them (:func:`snapshot`; a missing file counts as
    such) -- not as they are when the key is asked for (:func:`changed_source`).

    Parameters
    ----------
    name
        A registered tree (default the package).

    Returns
    -------
    str
        64 hex digits.
    """
    import hashlib

    import llvmlite
    import numba

    tree = _TREES[name]
    snap = _SNAPSHOT[name]
    h = hashlib.sha256()
    h.update(f"{tree.root}|{sys.version}|{getattr(numba, '__version__', '')}|"
             f"{getattr(llvmlite, '__version__', '')}".encode())
    for rel in tree.sources:
        then = snap.get(rel)
        if then is not None and isinstance(then[2], bytes):  # hashed once, contents dropped
            then = snap[rel] = (*then[:2], hashlib.sha256(then[2]).hexdigest())
        h.update(b"\0" + rel.encode() + b"\0" + (b"<missing>" if then is None
                                                   else str(then[2]).encode()))
    return h.hexdigest()


def cache_parent(name: str = NAME) -> Path:
    """Where a tree's cache directories are: ``NUMBA_CACHE_DIR`` (Numba's configuration) when
    set, else the tree's ``__pycache__``.

    Parameters
    ----------
    name
        A registered tree (default the package).

    Returns
    -------
    Path
        The parent directory (it may not exist yet).
    """
    from pathlib import Path

    import numba

    configured = numba.config.CACHE_DIR
    return Path(configured) if configured else Path(_TREES[name].root) / "__pycache__"


def cache_dir(name: str = NAME) -> Path | None:
    """The keyed cache directory of a tree in this process (created, marked used, its older
    siblings pruned, once per process), or ``None`` where Numba's default location applies
    (:func:`fallback_reason` says why); the process's private directory once a source changed
    on disk (:func:`changed_source`), so that a warm-up's stamp never describes the shared
    directory after compiling elsewhere.

    Parameters
    ----------
    name
        A registered tree (default the package).

    Returns
    -------
    Path or None
        ``<parent>/<name>-<tree>-<key>`` (see the module's description).
    """
    if name in _PRIVATE:
        from pathlib import Path

        return Path(_PRIVATE[name])
    if name not in _DIRS:
        _DIRS[name] = _open_dir(_TREES[name])
        if _DIRS[name][0] is None:
            _warn_once(name, _DIRS[name][1])
    return _DIRS[name][0]


def fallback_reason(name: str = NAME) -> str | None:
    """Why a tree's kernels are cached where Numba puts them by default (``None``: they are
    keyed).

    Parameters
    ----------
    name
        A registered tree (default the package).

    Returns
    -------
    str or None
        One line naming the cause and what to do about it.
    """
    if _INSTALL.get("reason"):
        return _INSTALL["reason"]
    cache_dir(name)
    return _DIRS[name][1] or None


def _warn_once(name: str, reason: str, force: bool = False) -> None:
    import warnings

    if name not in _WARNED or force:
        _WARNED.add(name)
        warnings.warn(f"{name}: {reason}", RuntimeWarning, stacklevel=3)


def installed() -> bool:
    """Whether the keyed locator is in Numba's list (installing it first if Numba's caching
    module is imported and it is not: an import hook ahead of ours may have run that import).

    Returns
    -------
    bool
        ``True`` when Numba asks the keyed locator first.
    """
    activate()
    caching = sys.modules.get("numba.core.caching")
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None) or []
    return any(getattr(c, "__name__", "") == "KeyedCacheLocator" for c in classes)


def _writable(where: Path) -> None:
    """Create ``where`` and check that a file can be written in it (Numba's own check); raises
    ``OSError`` if not."""
    import tempfile

    where.mkdir(parents=True, exist_ok=True)
    tempfile.TemporaryFile(dir=where).close()


def _user_wide_parent() -> Path | None:
    """Numba's user-wide cache directory (where its ``UserWideCacheLocator`` puts kernels of a
    read-only installation), or ``None`` if this Numba has none."""
    from pathlib import Path

    try:
        from numba.misc.appdirs import AppDirs
    except ImportError:
        return None
    return Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)


def _open_dir(tree: Tree) -> tuple[Path | None, str]:
    import numba  # (imports numba.core.caching)

    if _INSTALL.get("reason"):  # no locator: the directory would hold no kernel
        return None, _INSTALL["reason"]
    override = getattr(numba.config, "CACHE_LOCATOR_CLASSES", "")
    if override:
        return None, (f"NUMBA_CACHE_LOCATOR_CLASSES={override} replaces Numba's cache locators: "
                      "kernels are cached by Numba's rules, not keyed on all kernel sources (a "
                      "kernel can keep an inlined callee's old code after an update)")
    if not installed():
        return None, ("the keyed kernel cache locator is not in Numba's locator list (another "
                      "import hook or code replaced it): kernels are cached by Numba's rules, "
                      "not keyed on all kernel sources")
    name = f"{tree.name}-{_tree_hash(tree.root)}-{source_key(tree.name)[:16]}"
    parents = [cache_parent(tree.name)]
    if not numba.config.CACHE_DIR:  # a read-only tree: Numba's user-wide place, keyed
        user = _user_wide_parent()
        parents += [user] if user is not None else []
    failed: list[str] = []
    for parent in parents:
        where = parent / name
        existed = where.is_dir()
        try:
            _writable(where)
            mark = where / _TREE_FILE
            if not mark.exists():
                tmp = where / f".{_TREE_FILE}.{os.getpid()}.tmp"
                tmp.write_text(tree.root + "\n")
                os.replace(tmp, mark)
            os.utime(where)  # used now (the pruning keeps the most recently used)
        except OSError as exc:
            failed.append(f"{where} ({exc.strerror or exc})")
            continue
        _hold(tree.name, where)
        if not existed:
            prune(parent, tree.name, keep=where)
            remove_in_tree_caches(tree)
        return where, ""
    return None, (f"cannot write the keyed kernel cache {' or '.join(failed)}: Numba's default "
                  "cache location is used, where a kernel can keep an inlined callee's old "
                  "code after an update; set NUMBA_CACHE_DIR to a writable directory")


def _hold(name: str, where: Path) -> None:
    """Hold a shared lock on ``where``'s lock file for the rest of the process (the pruning
    skips a directory it cannot lock exclusively). Without ``fcntl`` (Windows) nothing."""
    try:
        import fcntl
    except ImportError:
        return
    old = _LOCKS.pop(name, None)
    try:
        fd = os.open(where / _LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)
    except OSError:
        os.close(fd)
        return
    _LOCKS[name] = fd
    if old is not None:
        os.close(old)


def _lock_exclusive(path: Path) -> int | None:
    """A descriptor holding an exclusive lock on ``path``'s lock file; ``-1`` when there is
    nothing to lock (no lock file, no ``fcntl``); ``None`` when a process holds it."""
    try:
        import fcntl
    except ImportError:
        return -1
    try:
        fd = os.open(path / _LOCK_FILE, os.O_RDWR)
    except OSError:
        return -1
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _private_dir(tree: Tree, changed: str) -> str:
    """This process's own cache directory of a tree (created on the first call, removed at
    exit), after ``changed`` differed from the snapshot the key is computed from."""
    if tree.name not in _PRIVATE:
        import atexit
        import shutil
        import tempfile

        where = tempfile.mkdtemp(prefix=f"{tree.name}-private-")
        atexit.register(shutil.rmtree, where, True)
        _PRIVATE[tree.name] = where
        _warn_once(tree.name, (
            f"{os.path.join(tree.root, changed)} changed on disk after the kernel cache key "
            f"was computed from it: this process's kernels of {tree.root} are cached in the "
            f"private directory {where} (removed at exit); restart to use the shared cache"),
            force=True)
    return _PRIVATE[tree.name]


def remove_in_tree_caches(tree: Tree) -> list[str]:
    """Delete Numba's own cache files of a tree's sources from the tree's ``__pycache__``
    directories, where Numba puts them without the keyed locator (an older aeroctrl, or Numba
    alone): never read while the keyed directory is used. Run when a new keyed directory is
    created; only files named as Numba names them (``<module>.<function>-<line>.py<version>``
    ``.nbi`` and ``.nbc``) for the tree's source files are touched.

    Parameters
    ----------
    tree
        A registered tree.

    Returns
    -------
    list of str
        The files deleted.
    """
    stems: dict[str, set[str]] = {}
    for rel in tree.sources:
        folder, base = os.path.split(rel)
        stems.setdefault(os.path.join(tree.root, folder, "__pycache__"), set()).add(base[:-3])
    removed: list[str] = []
    for folder, names in stems.items():
        try:
            files = os.listdir(folder)
        except OSError:
            continue
        for file in files:
            if file.endswith((".nbi", ".nbc")) and file.split(".", 1)[0] in names:
                try:
                    os.unlink(os.path.join(folder, file))
                    removed.append(os.path.join(folder, file))
                except OSError:  # another process removed it, or it cannot be removed
                    pass
    return removed


def _tree_hash(root: str) -> str:
    import hashlib

    return hashlib.sha256(root.encode()).hexdigest()[:8]


def prune(parent: Path, name: str, keep: Path, now: float | None = None) -> list[Path]:
    """Delete cache directories ``<name>-*`` of ``parent`` that are no longer used.

    Of the directories of ``keep``'s tree, the :data:`KEEP_GENERATIONS` most recently used
    (``keep`` among them, whatever its time) and those used in the last :data:`MIN_IDLE_S`
    stay; another tree's go when that tree's root no longer exists or after
    :data:`OTHER_TREE_IDLE_S` unused. Each is renamed to a hidden name first (one process wins
    it; concurrent pruners skip it), then deleted; such a hidden directory left by a pruner
    that was killed meanwhile goes once it is :data:`MIN_IDLE_S` old.

    Parameters
    ----------
    parent
        The directory holding the cache directories.
    name
        The tree name (their prefix).
    keep
        The current cache directory (never deleted).
    now
        The time to compare with (s since the epoch; default now).

    Returns
    -------
    list of Path
        The directories deleted.
    """
    import shutil

    now = time.time() if now is None else now
    tree_prefix = keep.name.rsplit("-", 1)[0] + "-"
    mine: list[tuple[float, Path]] = []
    removed: list[Path] = []
    try:
        listed = list(parent.iterdir())
    except OSError:
        return removed
    entries = [p for p in listed if p.name.startswith(f"{name}-") and p.is_dir()]
    for left in listed:  # what a pruner killed while deleting left behind
        if left.name.startswith(f".{name}-") and ".pruned." in left.name:
            try:
                if now - left.stat().st_mtime > MIN_IDLE_S:
                    shutil.rmtree(left, ignore_errors=True)
            except OSError:
                pass
    doomed: list[Path] = []
    for path in entries:
        if path == keep:
            continue
        try:
            used = path.stat().st_mtime
        except OSError:
            continue
        if path.name.startswith(tree_prefix):
            mine.append((used, path))
        else:
            try:
                root = (path / _TREE_FILE).read_text().strip()
            except OSError:
                root = ""
            gone = bool(root) and not os.path.isdir(root)
            if (gone and now - used > MIN_IDLE_S) or now - used > OTHER_TREE_IDLE_S:
                doomed.append(path)
    mine.sort(reverse=True)
    doomed += [p for used, p in mine[KEEP_GENERATIONS - 1:] if now - used > MIN_IDLE_S]
    for path in doomed:
        lock = _lock_exclusive(path)
        if lock is None:  # a running process holds it (shared lock): not idle
            continue
        trash = parent / f".{path.name}.pruned.{os.getpid()}"
        try:
            os.rename(path, trash)
        except OSError:  # another process took it, or it is in use elsewhere
            continue
        finally:
            if lock >= 0:
                os.close(lock)
        shutil.rmtree(trash, ignore_errors=True)
        removed.append(path)
    return removed


@functools.cache
def _tree_of(py_file: str) -> Tree | None:
    path = os.path.realpath(py_file)
    for tree in _TREES.values():
        if path.startswith(tree.root + os.sep):
            return tree
    return None


@functools.cache
def _file_hash(path: str, mtime_ns: int, size: int) -> str:
    import hashlib

    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


_ENSURED: set[str] = set()


def _make_locator(base: type) -> type:
    class KeyedCacheLocator(base):  # type: ignore[misc, valid-type]
        """Numba cache locator of a registered tree: the keyed directory, Numba's subpath."""

        def __init__(self, py_func: Any, py_file: str, cache_path: str) -> None:
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            self._cache_path = cache_path

        def get_cache_path(self) -> str:
            return self._cache_path

        def get_source_stamp(self) -> str:
            st = os.stat(self._py_file)
            return _file_hash(self._py_file, st.st_mtime_ns, st.st_size)

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> KeyedCacheLocator | None:
            tree = _tree_of(py_file)
            if tree is None or not os.path.exists(py_file):
                return None
            try:
                changed = None if tree.name in _PRIVATE else changed_source(tree.name)
                # (once private, cache_dir names the private directory)
                where = (cache_dir(tree.name) if changed is None
                         else _private_dir(tree, changed))
            except Exception as exc:  # never keep a kernel from being defined: Numba's default
                _DIRS[tree.name] = None, (f"the keyed kernel cache failed ({exc!r}): Numba's "
                                          "default cache location is used")
                _warn_once(tree.name, _DIRS[tree.name][1])
                return None
            if where is None:
                return None
            self = cls(py_func, py_file,
                       os.path.join(where, cls.get_suitable_cache_subpath(py_file)))
            if self._cache_path not in _ENSURED:
                try:
                    self.ensure_cache_path()
                except OSError:
                    return None
                _ENSURED.add(self._cache_path)
            return self

    return KeyedCacheLocator


def _install(caching: Any) -> None:
    """Put the keyed locator first in Numba's list (once per process)."""
    impl = getattr(caching, "CacheImpl", None) or getattr(caching, "_CacheImpl", None)
    classes = getattr(impl, "_locator_classes", None)
    base = getattr(caching, "_CacheLocator", None)
    if not isinstance(classes, list) or base is None:
        _INSTALL["reason"] = ("this Numba has no CacheImpl._locator_classes list: kernels are "
                              "cached by Numba's rules, not keyed on all kernel sources")
        for name in _TREES:
            _warn_once(name, _INSTALL["reason"])
        return
    if not any(getattr(c, "__name__", "") == "KeyedCacheLocator" for c in classes):
        classes.insert(0, _make_locator(base))


class _AfterCachingImport:
    """Installs the locator right after ``numba.core.caching`` is executed (then leaves)."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> Any:
        if fullname != "numba.core.caching":
            return None
        if self in sys.meta_path:
            sys.meta_path.remove(self)
        for finder in sys.meta_path:
            find = getattr(finder, "find_spec", None)
            spec = None if find is None else find(fullname, path, target)
            if spec is not None:
                break
        else:
            return None
        loader = spec.loader
        run = getattr(loader, "exec_module", None)
        if run is None:
            return spec

        def exec_module(module: Any) -> None:
            run(module)
            _install(module)

        loader.exec_module = exec_module  # this spec's own loader instance
        return spec


def activate() -> None:
    """Register the package's tree (first call) and make sure the keyed locator is (or will
    be) in Numba's list. Imports nothing heavy: run by ``import aeroctrl``."""
    if NAME not in _TREES:
        _TREES[NAME] = Tree(NAME, os.path.realpath(os.path.dirname(__file__)),
                            tuple(sorted(_module_file(m)
                                         for m in KERNEL_MODULES + KERNEL_IMPORTS)))
        _SNAPSHOT[NAME] = snapshot(_TREES[NAME])
        _tree_of.cache_clear()
    caching = sys.modules.get("numba.core.caching")
    if caching is not None:
        _install(caching)
    elif not any(isinstance(f, _AfterCachingImport) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterCachingImport())


__all__ = ["KEEP_GENERATIONS", "KERNEL_IMPORTS", "KERNEL_MODULES", "MIN_IDLE_S", "NAME",
           "OTHER_TREE_IDLE_S", "Tree", "activate", "cache_dir", "cache_parent",
           "changed_source", "fallback_reason", "installed", "prune", "register_tree",
           "remove_in_tree_caches", "snapshot", "source_key"]
