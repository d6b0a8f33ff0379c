"""Stages of a long study kept in a work directory as checksummed aeroctrl artifacts (no pickle).

:func:`staged` computes a stage once and stores its value in ``<work>/<name>_<key>.npz``
(:func:`aeroctrl.io.save_artifact`: atomic, SHA-256 checksum), the key hashing the arguments
the stage depends on (:func:`aeroctrl.io.artifact_key`), so a rerun with other arguments
computes again instead of loading a stale result; a rerun with the same ones loads it
(:func:`aeroctrl.io.load_artifact`, ``allow_pickle=False``).

Values are trees of ``None``, booleans, numbers (complex too), strings, NumPy arrays (any
numeric dtype, the writeable flag kept), lists, tuples, dicts with string keys,
:class:`~aeroctrl.lti.DiscreteLTI` models and the dataclasses of :func:`dataclass_registry`:
:func:`to_artifact` turns one into arrays and JSON metadata, :func:`from_artifact` back;
anything else is a ``TypeError`` naming its type.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from aeroctrl.io import artifact_key, load_artifact, safe_name, save_artifact
from aeroctrl.lti import DiscreteLTI

KIND = "study_stage"
"""The ``kind`` of a stage artifact."""


def dataclass_registry() -> dict[str, type]:
    """The dataclasses a stage may hold, by class name (imported when first needed)."""
    from aeroctrl.workflows.free_flight import FlightRun

    return {"FlightRun": FlightRun}


def to_artifact(value: Any) -> tuple[dict[str, np.ndarray], Any]:
    """``value`` as ``(arrays, tree)``: the arrays by name and a JSON-ready tree naming them.

    Parameters
    ----------
    value
        A tree of the types of the module docstring.
    """
    arrays: dict[str, np.ndarray] = {}
    return arrays, _encode(value, arrays)


def from_artifact(arrays: dict[str, np.ndarray], tree: Any) -> Any:
    """The inverse of :func:`to_artifact`.

    Parameters
    ----------
    arrays, tree
        As returned by :func:`to_artifact` (e.g. read back by :func:`aeroctrl.io.load_artifact`).
    """
    return _decode(tree, arrays)


def _encode(v: Any, arrays: dict[str, np.ndarray]) -> Any:
    if v is None or isinstance(v, bool | int | float | str) and not isinstance(v, np.generic):
        return v
    if isinstance(v, complex | np.complexfloating):
        return {"t": "complex", "v": [float(v.real), float(v.imag)]}
    if isinstance(v, np.generic):
        return {"t": "scalar", "dtype": str(v.dtype), "v": v.item()}
    if isinstance(v, np.ndarray):
        name = f"a{len(arrays)}"
        arrays[name] = v
        return {"t": "array", "v": name, "writeable": bool(v.flags.writeable)}
    if isinstance(v, list | tuple):
        return {"t": type(v).__name__, "v": [_encode(x, arrays) for x in v]}
    if isinstance(v, dict):
        if not all(isinstance(k, str) for k in v):
            raise TypeError("a stage's dict keys must be strings")
        return {"t": "dict", "v": {k: _encode(x, arrays) for k, x in v.items()}}
    if isinstance(v, DiscreteLTI):
        prefix = f"lti{len(arrays)}_"
        mats, meta = v.to_arrays(prefix)
        arrays.update(mats)
        return {"t": "lti", "prefix": prefix, "v": meta}
    classes = dataclass_registry()
    name = type(v).__name__
    if dataclasses.is_dataclass(v) and classes.get(name) is type(v):
        return {"t": "dataclass", "class": name,
                "v": {f.name: _encode(getattr(v, f.name), arrays)
                      for f in dataclasses.fields(v)}}
    raise TypeError(f"a stage cannot hold a {type(v).__name__} (allowed: None, bool, numbers, "
                    f"str, arrays, list, tuple, dict, DiscreteLTI, {', '.join(classes)})")


def _decode(node: Any, arrays: dict[str, np.ndarray]) -> Any:
    if not isinstance(node, dict):
        return node
    t, v = node["t"], node["v"]
    if t == "complex":
        return complex(v[0], v[1])
    if t == "scalar":
        return np.dtype(node["dtype"]).type(v)
    if t == "array":
        a = np.array(arrays[v])
        a.flags.writeable = node["writeable"]
        return a
    if t in ("list", "tuple"):
        items = [_decode(x, arrays) for x in v]
        return items if t == "list" else tuple(items)
    if t == "dict":
        return {k: _decode(x, arrays) for k, x in v.items()}
    if t == "lti":
        return DiscreteLTI.from_arrays(arrays, v, node["prefix"])
    if t == "dataclass":
        return dataclass_registry()[node["class"]](**{k: _decode(x, arrays) for k, x in v.items()})
    raise ValueError(f"unknown stage node type {t!r}")


def stage_path(work: Path, name: str, key_parts: Sequence[Any]) -> Path:
    """The file of a stage: ``<work>/<slug of name>_<key of name and key_parts>.npz``.

    Parameters
    ----------
    work
        The work directory.
    name
        The stage's name.
    key_parts
        The JSON-ready arguments its value depends on.
    """
    return Path(work) / f"{safe_name(name)}_{artifact_key(KIND, name, list(key_parts))}.npz"


def staged(work: Path | None, name: str, key_parts: Sequence[Any], fn: Callable[[], Any]
           ) -> Any:
    """``fn()``, or with a work directory its value stored there once (:func:`stage_path`)
    and loaded on later calls with the same ``name`` and ``key_parts``.

    Parameters
    ----------
    work
        The work directory, or ``None`` to compute without storing.
    name
        The stage's name.
    key_parts
        The JSON-ready arguments the value depends on (hashed into the file name).
    fn
        Computes the value (a tree of the module docstring's types).

    Raises
    ------
    aeroctrl.errors.ArtifactError
        A stored stage that is corrupt or edited (checksum): delete the file to compute it
        again.
    """
    if work is None:
        return fn()
    path = stage_path(work, name, key_parts)
    if path.is_file():
        arrays, meta = load_artifact(path)
        return from_artifact(arrays, meta["tree"])
    value = fn()
    arrays, tree = to_artifact(value)
    save_artifact(path, arrays, {"kind": KIND, "name": name, "key_parts": list(key_parts),
                                 "tree": tree})
    return value
