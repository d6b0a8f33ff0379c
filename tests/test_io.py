"""Artifacts: round trip, checksum verification, atomic writes and keys."""

import numpy as np
import pytest

from aeroctrl.errors import ArtifactError
from aeroctrl.io import artifact_key, load_artifact, save_artifact


def test_round_trip(tmp_path):
    a = {"A": np.arange(6.0).reshape(2, 3), "idx": np.array([1, 2], dtype=np.int32)}
    p = save_artifact(tmp_path / "m.npz", a, {"kind": "test", "dt": 0.1})
    arrays, meta = load_artifact(p)
    assert meta["kind"] == "test" and meta["dt"] == 0.1
    np.testing.assert_array_equal(arrays["A"], a["A"])
    assert arrays["idx"].dtype == np.int32
    assert not list(tmp_path.glob(".*.tmp"))


def test_corruption_detected(tmp_path):
    p = save_artifact(tmp_path / "m.npz", {"A": np.ones(1000)}, {})
    raw = bytearray(p.read_bytes())
    raw[len(raw) // 3] ^= 0xFF
    p.write_bytes(bytes(raw))
    with pytest.raises(ArtifactError, match="m.npz"):
        load_artifact(p)


def test_tampered_arrays_detected(tmp_path):
    p = save_artifact(tmp_path / "m.npz", {"A": np.ones(3)}, {})
    arrays, meta = load_artifact(p)
    with open(p, "rb") as fh:
        npz = dict(np.load(fh, allow_pickle=False))
    npz["A"] = np.zeros(3)
    np.savez(p, **npz)
    with pytest.raises(ArtifactError, match="checksum"):
        load_artifact(p)


def test_missing_and_foreign(tmp_path):
    with pytest.raises(ArtifactError, match="no such"):
        load_artifact(tmp_path / "none.npz")
    np.savez(tmp_path / "f.npz", A=np.ones(2))
    with pytest.raises(ArtifactError, match="not an aeroctrl artifact"):
        load_artifact(tmp_path / "f.npz")


def test_key_is_order_independent():
    assert artifact_key({"a": 1, "b": 2}, "x") == artifact_key({"b": 2, "a": 1}, "x")
    assert artifact_key({"a": 1}) != artifact_key({"a": 2})
