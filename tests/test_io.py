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


def _refused(path) -> str:
    with pytest.raises(ArtifactError) as exc:
        load_artifact(path)
    text = str(exc.value)
    assert "\n" not in text and "allow_pickle" not in text, text
    return text


def test_what_is_not_an_npz_is_named(tmp_path):
    spec = tmp_path / "goland_gla_mpc.toml"
    spec.write_text('name = "x"\n')
    assert "not an .npz artifact (a TOML file: a controller spec? use load_controller_spec " \
        "+ build_controller" in _refused(spec)
    np.save(tmp_path / "a.npy", np.eye(2))
    assert "not an .npz artifact (a single .npy array)" in _refused(tmp_path / "a.npy")
    (tmp_path / "empty.npz").write_bytes(b"")
    assert "not an .npz artifact (an empty file)" in _refused(tmp_path / "empty.npz")
    (tmp_path / "text.npz").write_text("hello")
    assert "not an .npz artifact (no zip header)" in _refused(tmp_path / "text.npz")
    assert "is a directory, not an .npz artifact" in _refused(tmp_path)
    np.savez(tmp_path / "pickled.npz", a=np.array([object()], dtype=object))
    assert "holds pickled (object) arrays" in _refused(tmp_path / "pickled.npz")


def _forged(tmp_path, meta) -> object:
    """An artifact whose metadata is ``meta`` as JSON, written as save_artifact lays it out."""
    import json

    from aeroctrl.io import cache

    arr = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    path = tmp_path / "forged.npz"
    np.savez(path, A=np.ones(2), **{cache._META_KEY: arr})
    return path


def test_newer_and_forged_metadata_are_one_line_errors(tmp_path):
    from aeroctrl.io import cache

    newer = {"kind": "test", "artifact_format": cache.ARTIFACT_FORMAT + 1}
    newer["checksum"] = cache._checksum({"A": np.ones(2)}, newer)  # a valid checksum
    assert f"written by a newer aeroctrl (format {cache.ARTIFACT_FORMAT + 1} > " \
        f"{cache.ARTIFACT_FORMAT})" in _refused(_forged(tmp_path, newer))
    assert "corrupt metadata (a JSON list, not an object)" in _refused(_forged(tmp_path, [1]))
    older = {"kind": "test", "artifact_format": 1}
    assert "artifact format 1, expected" in _refused(_forged(tmp_path, older))


def test_a_controller_design_with_a_valid_checksum_but_missing_parts(tmp_path):
    from aeroctrl.control import LQR
    from aeroctrl.control.persist import load_controller
    from aeroctrl.sim.synthetic import modal_model

    law = LQR(modal_model(2, seed=1), Q=1.0, R=1.0, disturbance_inputs=[1])
    arrays, meta = load_artifact(law.save(tmp_path / "lqr.npz"))
    meta = {k: v for k, v in meta.items() if k not in ("checksum", "artifact_format")}
    save_artifact(tmp_path / "no_r.npz", {k: v for k, v in arrays.items() if k != "R"}, meta)
    with pytest.raises(ArtifactError, match=r"no_r.npz: the design is incomplete or malformed "
                                            r"\(KeyError: missing entry 'R'\)"):
        load_controller(tmp_path / "no_r.npz")
    save_artifact(tmp_path / "no_law.npz", arrays, dict(meta, controller=[1, 2]))
    with pytest.raises(ArtifactError, match=r"controller.law = None; allowed values are 'MPC'"):
        load_controller(tmp_path / "no_law.npz")
