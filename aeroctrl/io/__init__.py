"""Files and the artifact cache (:mod:`aeroctrl.io.files`: JSON, names, atomic writes and
checked reads; :mod:`aeroctrl.io.cache`: ``.npz`` artifacts, build locks, :func:`cached`).
Every name of both is importable from here, as before the split.

Artifacts on disk: atomic writes (temporary file, then rename) and checked reads.

Nothing here unpickles: results are JSON, arrays are ``.npz`` loaded with
``allow_pickle=False``. :func:`save_mat` writes MATLAB files (``scipy.io.savemat``) the same
atomic way.

File-system rules:

* names never reach the file system: artifact and figure names are :func:`safe_name` slugs of
  the case name plus the key, and :func:`artifact_path` checks that the file lies in the cache;
* every write goes through :func:`atomic_write`: a temporary file ``.<name>.<pid>-<random>.tmp``
  next to the target, then an atomic rename; the orphans of a killed writer (its process is
  gone, or the file is a day old) are removed by the next write of the same target;
* :func:`check_output` refuses, before any computation, an output file that exists (unless
  the caller passes ``overwrite=True``, the command line's ``--overwrite``), is a directory or
  lies under a file;
* one build per key: :func:`cached` builds a missing artifact while holding its build lock
  (:func:`build_lock`: ``flock`` on ``.<name>.lock`` next to the artifact, and a thread lock in
  the process), so that two processes or threads asking for the same uncached key (workers of
  a Dask sweep) build it once: the second waits and loads the first one's file;
* :func:`read_text_file` reads input files (case files, controller specs) with a size limit and
  refuses directories, FIFOs and devices, :func:`read_toml` parses them (nesting at most
  :data:`MAX_DEPTH`); :func:`cache_dir` checks ``$AEROCTRL_CACHE``.
"""

from __future__ import annotations

from .cache import (
    ARTIFACT_FORMAT,
    LOCK_TIMEOUT_S,
    CacheInfo,
    artifact_key,
    artifact_path,
    build_lock,
    cache_dir,
    cache_file,
    cached,
    load_artifact,
    lock_path,
    save_artifact,
)
from .cache import _checksum as _checksum
from .files import (
    MAX_DEPTH,
    MAX_INPUT_BYTES,
    MAX_NAME,
    ORPHAN_AGE_S,
    SOURCE_ROOT,
    atomic_write,
    check_output,
    check_writable,
    clean_orphans,
    dumps_json,
    json_safe,
    read_json,
    read_text_file,
    read_toml,
    safe_name,
    save_mat,
    write_json_atomic,
)
from .files import _json_default as _json_default

__all__ = [
    "SOURCE_ROOT",
    "json_safe",
    "dumps_json",
    "MAX_NAME",
    "safe_name",
    "check_output",
    "MAX_INPUT_BYTES",
    "read_text_file",
    "MAX_DEPTH",
    "read_toml",
    "ORPHAN_AGE_S",
    "clean_orphans",
    "check_writable",
    "atomic_write",
    "write_json_atomic",
    "read_json",
    "save_mat",
    "LOCK_TIMEOUT_S",
    "lock_path",
    "build_lock",
    "ARTIFACT_FORMAT",
    "artifact_key",
    "cache_dir",
    "save_artifact",
    "load_artifact",
    "artifact_path",
    "cache_file",
    "CacheInfo",
    "cached",
]
