"""The artifact cache: ``.npz`` artifacts with checksums, build locks, and :func:`cached`.

Arrays are ``.npz`` files loaded with ``allow_pickle=False``, their metadata and a checksum of
data and metadata stored inside (:func:`save_artifact`, :func:`load_artifact`); artifact names
are :func:`~aeroctrl.io.files.safe_name` slugs checked to lie in the cache
(:func:`artifact_path`, :func:`cache_dir` with ``$AEROCTRL_CACHE``). One build per key:
:func:`cached` builds a missing artifact while holding its build lock (:func:`build_lock`:
``flock`` on ``.<name>.lock`` next to the artifact, and a thread lock in the process), so that
two processes or threads asking for the same uncached key build it once: the second waits and
loads the first one's file. Every name is importable from :mod:`aeroctrl.io`.
"""

from __future__ import annotations

import json
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..errors import ArtifactError, SetupError
from .files import (
    _inside,
    _json_default,
    _make_dir,
    atomic_write,
    check_writable,
    safe_name,
)

T = TypeVar("T")


# --- build locks -------------------------------------------------------------------------------
LOCK_TIMEOUT_S = 7200.0
"""Longest wait (s) for another process's build of the same artifact (:func:`build_lock`)."""


_THREAD_LOCKS: dict[str, threading.Lock] = {}


_THREAD_LOCKS_GUARD = threading.Lock()


def _thread_lock(path: Path) -> threading.Lock:
    with _THREAD_LOCKS_GUARD:
        return _THREAD_LOCKS.setdefault(str(path), threading.Lock())


def lock_path(path: str | Path) -> Path:
    """The build-lock file of ``path``: ``.<name>.lock`` in the same directory.

    Parameters
    ----------
    path
        The file to be built (an artifact).
    """
    p = Path(path)
    return p.parent / f".{p.name}.lock"


@contextmanager
def build_lock(path: str | Path, timeout: float = LOCK_TIMEOUT_S,
               poll: float = 0.05) -> Iterator[Path]:
    """Hold the build lock of the file ``path`` (exclusive between processes and threads).

    The lock is an ``fcntl.flock`` on :func:`lock_path` (created if needed, removed on
    release) plus a thread lock of this process (``flock`` on a network file system may be
    per process). The kernel releases a ``flock`` when its holder dies, so a killed builder
    never leaves a held lock: a lock file left behind is free and is taken at once (no stale
    locks to break). Without ``fcntl`` (Windows) only threads are excluded; a duplicate build
    there is wasteful but harmless (atomic writes).

    Parameters
    ----------
    path
        The file to be built.
    timeout
        Longest wait for the lock (s).
    poll
        Interval between attempts (s).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    SetupError
        When the lock is not obtained within ``timeout`` (naming the lock file and its holder)
        or the lock file cannot be created.
    """
    lp = lock_path(path)
    _make_dir(lp.parent)
    deadline = time.monotonic() + timeout
    tl = _thread_lock(Path(path))
    if not tl.acquire(timeout=max(timeout, 0.0)):
        raise SetupError(f"{lp}: another thread has been building {Path(path).name} for more "
                         f"than {timeout:g} s")
    try:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows
            yield lp
            return
        while True:
            try:
                fd = os.open(lp, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise SetupError(f"{lp.parent}: cannot create a lock there "
                                 f"({exc.strerror or exc})") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                if time.monotonic() > deadline:
                    try:
                        holder = lp.read_text().strip() or "unknown"
                    except OSError:
                        holder = "unknown"
                    raise SetupError(f"{lp}: another process ({holder}) has been building "
                                     f"{Path(path).name} for more than {timeout:g} s; remove "
                                     "the lock file if that process is gone") from None
                time.sleep(poll)
                continue
            # the file may have been removed (released) between open and flock: lock the
            # file that is there now
            try:
                same = os.stat(lp).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        try:
            import socket

            os.ftruncate(fd, 0)
            os.write(fd, f"pid {os.getpid()} on {socket.gethostname()}\n".encode())
            yield lp
        finally:
            lp.unlink(missing_ok=True)  # before unlocking: waiters then retry on a new file
            os.close(fd)
    finally:
        tl.release()


# --- array artifacts ---------------------------------------------------------------------------
ARTIFACT_FORMAT = 2  # 2: the checksum covers the metadata too


_META_KEY = "__meta__"


def artifact_key(*parts: Any) -> str:
    """A 16-hex-digit key from JSON-serialisable parts (case dicts, settings, versions).

    Dicts are serialised with sorted keys, so equal content gives equal keys whatever the order
    in which it was written.
    """
    import hashlib

    text = json.dumps(parts, sort_keys=True, default=_json_default, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def cache_dir(root: str | Path | None = None) -> Path:
    """The artifact cache: ``$AEROCTRL_CACHE`` if set, else ``models/generated`` under ``root``.

    A missing cache directory is created at the first write; one that is a file, or that cannot
    be created or written, is a one-line :class:`~aeroctrl.errors.SetupError`.

    Parameters
    ----------
    root
        Directory holding ``models/`` (default: the current directory); ignored when
        ``$AEROCTRL_CACHE`` is set.
    """
    env = os.environ.get("AEROCTRL_CACHE")
    if env:
        p = Path(env)
        if "\0" in env:
            raise SetupError("AEROCTRL_CACHE: not a valid directory name")
        if p.exists() and not p.is_dir():
            raise SetupError(f"AEROCTRL_CACHE = {env}: not a directory")
        return p
    return Path(root or ".") / "models" / "generated"


def _checksum(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> str:
    import hashlib

    h = hashlib.sha256()
    h.update(json.dumps(meta, sort_keys=True, default=_json_default).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode())
        h.update(str(a.dtype).encode())
        h.update(repr(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def save_artifact(path: str | Path, arrays: dict[str, np.ndarray], meta: dict[str, Any]
                  ) -> Path:
    """Save numeric arrays and JSON metadata as one ``.npz`` file, atomically.

    Parameters
    ----------
    path
        Target file (``.npz``); parent directories are created.
    arrays
        Name -> numeric array (no object arrays; sparse matrices must be split into their
        ``data``/``indices``/``indptr`` arrays by the caller).
    meta
        JSON-serialisable metadata (case, settings, kind, units...). A SHA-256 checksum of the
        arrays and the format version are added and checked by :func:`load_artifact`.
    """
    path = Path(path)
    if _META_KEY in arrays:
        raise ArtifactError(f"array name {_META_KEY!r} is reserved")
    arrays = {k: np.asarray(v) for k, v in arrays.items()}
    for k, v in arrays.items():
        if v.dtype == object:
            raise ArtifactError(f"array {k!r} has dtype object; artifacts hold numeric arrays only")
    full_meta = dict(meta, artifact_format=ARTIFACT_FORMAT)
    full_meta = json.loads(json.dumps(full_meta, default=_json_default))  # as it will be read
    full_meta["checksum"] = _checksum(arrays, full_meta)
    meta_arr = np.frombuffer(json.dumps(full_meta, default=_json_default).encode(), dtype=np.uint8)
    return atomic_write(path, lambda fh: np.savez(fh, **arrays, **{_META_KEY: meta_arr}))


_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")  # a zip's first local header, an empty zip


def _first_line(exc: BaseException) -> str:
    text = str(exc)
    return text.splitlines()[0] if text else ""


def _check_npz(path: Path) -> None:
    """Refuse what is not an ``.npz`` (zip) file before NumPy reads it, naming what it is."""
    if path.is_dir():
        raise ArtifactError(f"{path}: is a directory, not an .npz artifact")
    try:
        with open(path, "rb") as fh:
            head = fh.read(6)
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such artifact") from None
    except OSError as exc:
        raise ArtifactError(f"{path}: unreadable artifact ({type(exc).__name__}: "
                            f"{_first_line(exc)})") from None
    if head[:4] in _ZIP_MAGIC:
        return
    if path.suffix.lower() == ".toml":
        what = ("a TOML file: a controller spec? use load_controller_spec + build_controller; "
                "a case? use load_case")
    elif head == b"\x93NUMPY":
        what = "a single .npy array"
    elif not head:
        what = "an empty file"
    else:
        what = "no zip header"
    raise ArtifactError(f"{path}: not an .npz artifact ({what})")


def load_artifact(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Load an artifact written by :func:`save_artifact`, verifying format and checksum.

    A missing, truncated, tampered or foreign file raises :class:`ArtifactError` naming the
    path and the reason; nothing is unpickled.

    Parameters
    ----------
    path
        The ``.npz`` file.

    Returns
    -------
    arrays, meta
        Name -> array, and the metadata (with ``artifact_format`` and ``checksum``).
    """
    path = Path(path)
    _check_npz(path)
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such artifact") from None
    except ValueError as exc:
        if "pickle" in str(exc):  # numpy's text invites allow_pickle=True: never
            raise ArtifactError(f"{path}: holds pickled (object) arrays, which aeroctrl never "
                                "writes or loads: not an aeroctrl artifact") from None
        raise ArtifactError(f"{path}: unreadable artifact ({type(exc).__name__}: "
                            f"{_first_line(exc)})") from None
    except Exception as exc:  # zipfile errors on truncated files
        raise ArtifactError(f"{path}: unreadable artifact ({type(exc).__name__}: "
                            f"{_first_line(exc)})") from None
    if _META_KEY not in arrays:
        raise ArtifactError(f"{path}: not an aeroctrl artifact (no metadata)")
    try:
        meta = json.loads(arrays.pop(_META_KEY).tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ArtifactError(f"{path}: corrupt metadata ({exc})") from None
    if not isinstance(meta, dict):
        raise ArtifactError(f"{path}: corrupt metadata (a JSON {type(meta).__name__}, not an "
                            "object): not an aeroctrl artifact")
    fmt = meta.get("artifact_format")
    if isinstance(fmt, int) and not isinstance(fmt, bool) and fmt > ARTIFACT_FORMAT:
        raise ArtifactError(f"{path}: written by a newer aeroctrl (format {fmt} > "
                            f"{ARTIFACT_FORMAT}); update aeroctrl or rebuild it")
    if fmt != ARTIFACT_FORMAT:
        raise ArtifactError(f"{path}: artifact format {fmt!r}, expected {ARTIFACT_FORMAT}; "
                            "rebuild it")
    checksum = meta.pop("checksum", None)
    if checksum != _checksum(arrays, meta):
        raise ArtifactError(f"{path}: checksum mismatch (file corrupted or edited); rebuild it")
    meta["checksum"] = checksum
    return arrays, meta


def artifact_path(kind: str, key_parts: Sequence[Any], label: str = "",
                  root: str | Path | None = None) -> tuple[Path, str]:
    """The file and key of an artifact of :func:`cached` (which may not exist yet).

    Parameters
    ----------
    kind, key_parts, label, root
        As :func:`cached`.

    Returns
    -------
    path, key
        ``cache_dir(root) / f"{kind}_{safe_name(label)}_{key}.npz"`` and
        ``artifact_key(kind, *key_parts)``.
    """
    key = artifact_key(kind, *key_parts)
    return cache_file(f"{kind}_{safe_name(label) + '_' if label else ''}{key}.npz", root), key


def cache_file(name: str, root: str | Path | None = None) -> Path:
    """A file of the cache directory, checked to lie in it.

    Parameters
    ----------
    name
        The file name (built from :func:`safe_name` slugs and keys).
    root
        As :func:`cache_dir`.

    Raises
    ------
    SetupError
        If the name would leave the cache (a programming error: names are slugs).
    """
    base = cache_dir(root)
    path = base / name
    if path.parent != base or not _inside(path, base) or name in ("", ".", ".."):
        raise SetupError(f"{name!r}: an artifact name must stay in the cache {base}")
    return path


@dataclass(frozen=True)
class CacheInfo:
    """Where a cached artifact lives and how it was obtained.

    Attributes
    ----------
    path
        The artifact file (``None`` when caching was off).
    key
        The artifact key (:func:`artifact_key` of the kind and the key parts).
    loaded
        ``True`` if read from the cache, ``False`` if built.
    seconds
        Time to load or build (s).
    """

    path: Path | None
    key: str
    loaded: bool
    seconds: float


def cached(kind: str, key_parts: Sequence[Any], build: Callable[[], T],
           encode: Callable[[T], tuple[dict[str, np.ndarray], dict[str, Any]]],
           decode: Callable[[dict[str, np.ndarray], dict[str, Any]], T], *, label: str = "",
           root: str | Path | None = None, cache: bool = True, rebuild: bool = False
           ) -> tuple[T, CacheInfo]:
    """Build a value once and keep it as an artifact: the one cache of the project.

    The file is ``cache_dir(root) / f"{kind}_{safe_name(label)}_{key}.npz"`` with
    ``key = artifact_key(kind, *key_parts)``: equal content gives the same file, whichever
    command or function asks for it. A valid artifact is loaded (checksum verified); a missing
    one is built and saved atomically; an unreadable one is rebuilt and overwritten, with a
    warning naming the reason. A build holds the artifact's :func:`build_lock`: processes and
    threads that ask for the same missing key meanwhile wait, then load the file it wrote (one
    build per key, e.g. between the workers of a Dask sweep sharing the cache).

    Parameters
    ----------
    kind
        What the artifact holds (e.g. ``"linear_physical"``, ``"rom"``); the file's prefix.
    key_parts
        JSON-serialisable parts the value depends on (case content, settings, versions).
    build
        ``() -> value``.
    encode
        ``value -> (arrays, meta)`` for :func:`save_artifact`.
    decode
        ``(arrays, meta) -> value``, the inverse of ``encode``.
    label
        Human-readable part of the file name (e.g. the case name, made a
        :func:`safe_name` slug); not part of the key.
    root
        Root of the cache directory (:func:`cache_dir`).
    cache
        ``False``: build, never read or write.
    rebuild
        Build and overwrite even if a valid artifact exists.

    Returns
    -------
    value, info
        The value and a :class:`CacheInfo`.
    """
    import warnings

    path, key = artifact_path(kind, key_parts, label, root)
    t0 = time.perf_counter()
    if not cache:
        value = build()
        return value, CacheInfo(None, key, False, time.perf_counter() - t0)
    check_writable(path.parent)

    def load() -> tuple[T, CacheInfo] | None:
        try:
            arrays, meta = load_artifact(path)
            if meta.get("key") != key or meta.get("kind") != kind:
                raise ArtifactError(f"{path}: holds {meta.get('kind')!r} {meta.get('key')!r}, "
                                    f"expected {kind!r} {key!r}")
            value = decode(arrays, meta)
            return value, CacheInfo(path, key, True, time.perf_counter() - t0)
        except (ArtifactError, KeyError, ValueError, TypeError, IndexError) as exc:
            warnings.warn(f"rebuilding the {kind} artifact: {exc}", stacklevel=3)
            return None

    seen = None  # (inode, mtime) of a file found unreadable
    if not rebuild and path.is_file():
        st = path.stat()
        got = load()
        if got is not None:
            return got
        seen = (st.st_ino, st.st_mtime_ns)
    with build_lock(path):
        # another process or thread may have built it while this one waited for the lock
        if not rebuild and path.is_file():
            st = path.stat()
            if (st.st_ino, st.st_mtime_ns) != seen and (got := load()) is not None:
                return got
        value = build()
        seconds = time.perf_counter() - t0
        arrays, meta = encode(value)
        save_artifact(path, arrays, {**meta, "kind": kind, "key": key, "build_time_s": seconds})
    return value, CacheInfo(path, key, False, seconds)
