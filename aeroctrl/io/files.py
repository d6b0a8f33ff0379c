"""Files on disk: strict JSON, safe names, output checks, size-limited reads, atomic writes.

Nothing here unpickles: results are JSON. :func:`save_mat` writes MATLAB files
(``scipy.io.savemat``) the same atomic way. The file-system rules (names never reach the file
system unchecked, every write atomic with its orphans cleaned, outputs refused before any
computation, input files size-limited) are listed in :mod:`aeroctrl.io`, which re-exports
every name of this module; the cache is :mod:`aeroctrl.io.cache`.
"""

from __future__ import annotations

import json
import math
import os
import re
import secrets
import stat
import time
import tomllib
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np

from ..errors import ArtifactError, CaseError, SetupError

SOURCE_ROOT = Path(__file__).resolve().parents[2]
"""The source checkout the package runs from (``models/``, ``controllers/``, ``studies/``)."""


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, complex):
        return {"real": obj.real, "imag": obj.imag}
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def json_safe(data: Any) -> tuple[Any, list[str]]:
    """``data`` with every non-finite float replaced by ``None`` (JSON ``null``), and the dotted
    keys where that happened, so that JSON output never holds ``NaN`` or ``Infinity`` (which
    strict JSON parsers reject).

    Parameters
    ----------
    data
        JSON-ready data (numpy arrays and scalars, complex numbers and paths are converted).

    Returns
    -------
    data, replaced
        The cleaned copy and the keys (``"a.b[3]"``) whose values were not finite.
    """
    replaced: list[str] = []

    def clean(v: Any, where: str) -> Any:
        if isinstance(v, dict):
            return {k: clean(x, f"{where}.{k}" if where else str(k)) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [clean(x, f"{where}[{i}]") for i, x in enumerate(v)]
        if isinstance(v, float | np.floating) and not math.isfinite(v):
            replaced.append(where)
            return None
        if isinstance(v, bool | int | float | str) or v is None:
            return v
        return clean(_json_default(v), where)

    return clean(data, ""), replaced


def dumps_json(data: Any, indent: int | None = None) -> str:
    """Strict JSON text of ``data`` (:func:`json_safe`: non-finite numbers become ``null``).

    Parameters
    ----------
    data
        JSON-ready data.
    indent
        ``json.dumps`` indentation (``None``: one line).
    """
    return json.dumps(json_safe(data)[0], indent=indent, allow_nan=False)


# --- names and output paths --------------------------------------------------------------------
_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")
MAX_NAME = 64
"""Longest slug :func:`safe_name` returns (characters)."""


def safe_name(text: str, default: str = "case") -> str:
    """A file-name slug of a (case) name: runs of anything but ``A-Z a-z 0-9 . _ -`` become
    ``_``, leading and trailing ``. _ -`` are dropped (no hidden files, no ``..``), at most
    :data:`MAX_NAME` characters.

    Parameters
    ----------
    text
        The name, any string (``"../../x"`` gives ``"x"``).
    default
        The slug of a name with no safe character left.
    """
    slug = _UNSAFE.sub("_", str(text)).strip("._-")[:MAX_NAME].rstrip("._-")
    return slug or default


def _inside(path: Path, root: Path) -> bool:
    try:
        path.resolve().relative_to(root.resolve())
    except ValueError:
        return False
    return True


def check_output(path: str | Path, *, overwrite: bool = False, what: str = "output",
                 flag: str = "--overwrite", suffixes: Sequence[str] | None = None) -> Path:
    """Check an output file before the work that produces it: it must not exist (unless
    ``overwrite``), must not be a directory and must not lie under a file.

    Parameters
    ----------
    path
        The file to be written.
    overwrite
        Allow replacing an existing file.
    what
        What the file is, for the message (``"figure"``, ``"results"``).
    flag
        The option that allows overwriting, named in the message.
    suffixes
        Allowed suffixes (lower case, with the dot), e.g. the figure formats; ``None``: any.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SetupError
        One line naming the path and what to do.
    """
    p = Path(path)
    if "\0" in str(p) or not str(p):
        raise SetupError(f"{what} path {str(p)!r}: not a valid file name")
    if p.is_dir():
        raise SetupError(f"{p}: is a directory; give a file name for the {what}")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise SetupError(f"{p}: unsupported {what} format {p.suffix or '(none)'!r}; use one of "
                         f"{', '.join(sorted(suffixes))}")
    if (p.exists() or p.is_symlink()) and not overwrite:
        raise SetupError(f"{p}: exists; pass {flag} to replace it")
    for parent in p.parents:
        if parent.exists():
            if not parent.is_dir():
                raise SetupError(f"{p}: {parent} is not a directory")
            break
    return p


# --- input files -------------------------------------------------------------------------------
MAX_INPUT_BYTES = 4 << 20
"""Largest case file or controller specification read (bytes; the shipped ones are < 10 kB)."""


def read_text_file(path: str | Path, what: str = "case file",
                   limit: int = MAX_INPUT_BYTES) -> str:
    """Read a small UTF-8 input file: missing, unreadable, non-regular (directory, FIFO,
    device), too large or non-UTF-8 files are one-line :class:`CaseError` s.

    Parameters
    ----------
    path
        The file.
    what
        What it is, for messages (``"case file"``, ``"controller specification"``).
    limit
        Largest size read (bytes).
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise CaseError(f"{p}: no such file") from None
    except ValueError:  # an embedded NUL byte
        raise CaseError(f"{str(p)!r}: not a valid file name") from None
    except OSError as exc:
        raise CaseError(f"{p}: cannot read the {what} ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise CaseError(f"{p}: is a directory, expected a {what} (.toml)")
    if not stat.S_ISREG(st.st_mode):
        raise CaseError(f"{p}: not a regular file (a FIFO, device or socket); expected a "
                        f"{what} (.toml)")
    if st.st_size > limit:
        raise CaseError(f"{p}: {st.st_size} bytes; a {what} may have at most {limit} bytes")
    try:
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise CaseError(f"{p}: cannot read the {what} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise CaseError(f"{p}: more than {limit} bytes; a {what} may have at most {limit} bytes")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        bom = " (a UTF-16 byte-order mark)" if data[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise CaseError(f"{p}: not UTF-8 text: byte {data[exc.start]:#04x} at offset "
                        f"{exc.start}{bom}; TOML files are UTF-8") from None


# --- atomic writes -----------------------------------------------------------------------------
ORPHAN_AGE_S = 86400.0
"""Age (s) after which a temporary file is an orphan whatever its process id says."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    except OSError:
        return False
    return True


def clean_orphans(path: str | Path) -> list[Path]:
    """Remove the temporary files a killed writer of ``path`` left behind.

    A temporary file ``.<name>.<pid>-<random>.tmp`` is an orphan when process ``pid`` is gone
    or the file is older than :data:`ORPHAN_AGE_S`; temporary files of older versions
    (``.<name>.<random>.tmp``) when they are older than ten minutes.

    Parameters
    ----------
    path
        The target file.

    Returns
    -------
    list of Path
        The files removed.
    """
    import glob

    p = Path(path)
    removed = []
    now = time.time()
    for tmp in glob.glob(os.path.join(glob.escape(str(p.parent)), f".{glob.escape(p.name)}.*")):
        t = Path(tmp)
        tag = t.name[len(p.name) + 2:]
        m = re.fullmatch(r"(\d+)-[0-9a-f]+\.tmp", tag)
        try:
            age = now - t.lstat().st_mtime
        except OSError:
            continue
        if m:
            orphan = not _alive(int(m.group(1))) or age > ORPHAN_AGE_S
        else:
            orphan = re.fullmatch(r"[A-Za-z0-9_]{8}(\.tmp|\.[A-Za-z0-9]+)", tag) is not None \
                and age > 600.0
        if orphan:
            try:
                t.unlink()
                removed.append(t)
            except OSError:
                pass
    return removed


def _make_dir(d: Path) -> Path:
    """``mkdir -p`` with one-line :class:`SetupError` s."""
    try:
        d.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise SetupError(f"{d}: not a directory (or under a file)") from None
    except OSError as exc:
        raise SetupError(f"{d}: cannot create the directory ({exc.strerror or exc})") from None
    return d


def check_writable(directory: str | Path) -> Path:
    """Create ``directory`` if needed and check that files can be written in it (by writing
    and removing a probe file), before a long computation whose result goes there.

    Parameters
    ----------
    directory
        The directory (e.g. the cache).

    Raises
    ------
    SetupError
        One line naming the directory and the reason.
    """
    d = _make_dir(Path(directory))
    probe = d / f".probe.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644))
        probe.unlink()
    except OSError as exc:
        raise SetupError(f"{d}: cannot write there ({exc.strerror or exc})") from None
    return d


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> Path:
    """Write a file through a temporary file in the same directory and an atomic rename, so
    that an interrupted run never leaves a half-written file; first remove the orphans of
    earlier killed writes (:func:`clean_orphans`).

    Parameters
    ----------
    path
        Target file; parent directories are created.
    write
        ``write(fh)`` writes the content to the binary file ``fh``.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    SetupError
        When the directory cannot be created or written (read-only, a file in the way).
    """
    path = Path(path)
    _make_dir(path.parent)
    clean_orphans(path)
    tmp = path.parent / f".{path.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    except OSError as exc:
        raise SetupError(f"{path.parent}: cannot write there ({exc.strerror or exc})") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, 0o644)  # artifacts are meant to be shared, whatever the umask
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_json_atomic(path: str | Path, data: Any, indent: int | None = 1) -> Path:
    """Write ``data`` as JSON to ``path`` through a temporary file in the same directory and an
    atomic rename (:func:`atomic_write`), so that an interrupted run never leaves a half-written
    file.

    Parameters
    ----------
    path
        Target file; parent directories are created.
    data
        JSON-serialisable data (numpy arrays and scalars, complex numbers and paths are
        converted; non-finite numbers become ``null``, :func:`json_safe`).
    indent
        ``json.dump`` indentation (``None``: one line).

    Returns
    -------
    Path
        ``path``.
    """
    text = (dumps_json(data, indent=indent) + "\n").encode()
    return atomic_write(path, lambda fh: fh.write(text))


def read_json(path: str | Path) -> Any:
    """Read a JSON artifact; a missing or corrupt file is an :class:`ArtifactError`.

    Parameters
    ----------
    path
        The file.
    """
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such artifact") from None
    except json.JSONDecodeError as exc:
        raise ArtifactError(f"{path}: corrupt JSON ({exc})") from None


def save_mat(path: str | Path, data: dict[str, Any]) -> Path:
    """Write variables to a MATLAB ``.mat`` file (``scipy.io.savemat``, format 5), atomically.

    Parameters
    ----------
    path
        Target file; parent directories are created.
    data
        Variable name -> value: arrays, scalars, strings, dicts (MATLAB structs) and object
        arrays of strings (cell arrays).

    Returns
    -------
    Path
        ``path``.
    """
    import scipy.io

    return atomic_write(path, lambda fh: scipy.io.savemat(fh, data, do_compression=True,
                                                          oned_as="column"))


MAX_DEPTH = 16
"""Deepest nesting of tables and arrays accepted in a TOML input (the shipped files use 4)."""


def _depth(value: Any) -> int:
    """Nesting depth of parsed TOML (iterative: safe on any depth)."""
    deepest, stack = 0, [(value, 0)]
    while stack:
        v, d = stack.pop()
        deepest = max(deepest, d)
        if isinstance(v, dict):
            stack.extend((x, d + 1) for x in v.values())
        elif isinstance(v, list):
            stack.extend((x, d + 1) for x in v)
    return deepest


def read_toml(path: str | Path, what: str = "case file") -> dict[str, Any]:
    """Read a TOML input file; every problem is a one-line :class:`CaseError`.

    Missing, unreadable, non-regular (directory, FIFO, device), oversized (more than
    :data:`aeroctrl.io.MAX_INPUT_BYTES`) or non-UTF-8 files (:func:`aeroctrl.io.read_text_file`),
    malformed TOML and nesting deeper than :data:`MAX_DEPTH` are refused.

    Parameters
    ----------
    path
        The file.
    what
        What the file is, for messages (``"case file"``, ``"controller specification"``).
    """
    p = Path(path)
    text = read_text_file(p, what)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{p}: not valid TOML: {exc}") from None
    except RecursionError:
        raise CaseError(f"{p}: not valid TOML here: nested deeper than Python's parser allows; "
                        f"a {what} nests at most {MAX_DEPTH} levels") from None
    if _depth(data) > MAX_DEPTH:
        raise CaseError(f"{p}: tables and arrays nested {_depth(data)} levels deep; a {what} "
                        f"nests at most {MAX_DEPTH}")
    return data
