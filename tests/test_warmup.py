"""The Numba warm-up (aeroctrl.workflows.warmup): it compiles what the library and a user pass, one
specialisation per kernel, its stamp follows the sources and lives in the keyed kernel cache,
and it holds the compile lock."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from aeroctrl.workflows import warmup as _warmup


def test_aero_paths_and_public_calls_share_one_specialisation():
    """The UVLM, its linearisation and the public kernel calls with plain arrays (the aero
    part) pass the same argument types: each ring kernel is compiled once. Before the library
    passed column views of its read-only index arrays, a second specialisation each (a third
    for a test's writable view). With ``aero_free`` (the velocity-matrix kernel, which the
    library never calls, is warmed there). A fresh interpreter, so that nothing else ran in
    it."""
    code = ("import json; from aeroctrl.workflows import warmup as w; "
            "w.warm_up(['aero', 'aero_free']); print(json.dumps(w.kernel_signatures()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    sigs = json.loads(out.stdout.splitlines()[-1])
    for name in ("aero.kernels.influence_matrix_soa", "aero.kernels.velocity_matrix_soa",
                 "aero.linear_kernels.source_jacobian", "aero.linear_kernels.weighted_influence",
                 "aero.linear_kernels.velocity_gradient"):
        assert len(sigs[f"aeroctrl.{name}"]) == 1, (name, sigs[f"aeroctrl.{name}"])


def test_stamp_follows_the_sources(tmp_path, monkeypatch):
    """The stamp is kept in the kernels' keyed cache directory (one per kernel sources, so that
    a kernel edit starts without one) and records the package's sources: another fingerprint
    is not warm."""
    from aeroctrl import _kernel_cache

    monkeypatch.setattr(_kernel_cache, "cache_dir", lambda name=_kernel_cache.NAME: tmp_path)
    assert _warmup.stamp_path().parent == tmp_path
    assert not _warmup.is_warm()
    _warmup._write_stamp()
    assert _warmup.is_warm()
    assert set(json.loads(_warmup.stamp_path().read_text())) == {"fingerprint", "parts"}
    monkeypatch.setattr(_warmup, "_fingerprint", lambda: "an edited kernel")
    assert not _warmup.is_warm()


def test_stamp_without_a_keyed_cache_is_where_numba_caches(tmp_path, monkeypatch):
    """Where the keyed directory cannot be used (a read-only installation), the stamp is kept
    where it was before: ``NUMBA_CACHE_DIR``, else the package's ``__pycache__``."""
    import numba

    from aeroctrl import _kernel_cache

    monkeypatch.setattr(_kernel_cache, "cache_dir", lambda name=_kernel_cache.NAME: None)
    monkeypatch.setattr(numba.config, "CACHE_DIR", str(tmp_path))
    assert _warmup.stamp_path() == tmp_path / "aeroctrl-warm-up.json"
    monkeypatch.setattr(numba.config, "CACHE_DIR", "")
    assert _warmup.stamp_path() == _kernel_cache.cache_parent() / "aeroctrl-warm-up.json"


def test_arguments_are_checked():
    with pytest.raises(ValueError, match="unknown part"):
        _warmup.warm_up(["beams"])
    with pytest.raises(ValueError, match="processes"):
        _warmup.warm_up(["control"], processes=0)
    assert set(_warmup.AFTER) <= set(_warmup.PARTS)
    assert all(set(d) <= set(_warmup.PARTS) for d in _warmup.AFTER.values())
    # a part is listed after the parts it reuses (the order of a single-process run)
    order = list(_warmup.PARTS)
    assert all(order.index(d) < order.index(p) for p, ds in _warmup.AFTER.items() for d in ds)


def test_coupling_kernels_warm_up_compiles_what_the_interface_calls():
    """``coupling.kernels.warm_up`` (dummy arrays, used where only this module is warmed, e.g.
    the plant benchmark) gives the kernels the argument types of the interface and the plant:
    running those afterwards adds no specialisation (``nodal_loads`` and ``frame_nodal_loads``
    have two: the clamped wing's zero body position and the free-flying wing's read-only
    row). A fresh interpreter."""
    code = ("import json; from aeroctrl.coupling import kernels as K; K.warm_up(); "
            "from aeroctrl.workflows import warmup as w; w.PARTS['coupling'](); "
            "print(json.dumps(w.kernel_signatures()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    sigs = json.loads(out.stdout.splitlines()[-1])
    names = ("section_coordinates", "node_frames", "lattice_kinematics", "nodal_loads",
             "generalised_forces", "kinematic_blocks", "force_blocks", "root_strains",
             "lattice_motion", "frame_nodal_loads")
    counts = {n: len(sigs[f"aeroctrl.coupling.kernels.{n}"]) for n in names}
    assert counts == {**dict.fromkeys(names, 1), "nodal_loads": 2,
                      "frame_nodal_loads": 2}, counts


def cold_part_signatures(part: str, cache) -> dict:
    """:func:`~aeroctrl.workflows.warmup.kernel_signatures` after the warm-up ``part`` ran in a
    fresh interpreter with the Numba cache ``cache`` (empty: a kernel loaded from the cache does
    not load its callees, so only a cold run shows what a part compiles)."""
    code = ("import json; from aeroctrl.workflows import warmup as w; "
            f"w.PARTS[{part!r}](); print(json.dumps(w.kernel_signatures()))")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)
    return json.loads(out.stdout.splitlines()[-1])


@pytest.mark.slow
def test_clamped_dense_part_compiles_no_moving_frame_kernels(tmp_path):
    """The ``beam_dense`` part (clamped, dense storage: the GLA demo's beam) compiles the
    fixed-frame element driver and neither the moving-frame inertial point kernel nor the
    lumped-mass kernel (which ``beam_free`` compiles). A fresh interpreter with an empty cache
    (a kernel loaded from the cache does not load its callees, so only a cold run shows what
    the part compiles): about a minute of compilation."""
    dense = cold_part_signatures("beam_dense", tmp_path)
    assert "aeroctrl.beam.elements._element_terms_fixed" in dense
    assert "aeroctrl.beam.points.inertial_point_fixed_into" in dense  # compiled, not loaded
    moving = ("aeroctrl.beam.points.inertial_point", "aeroctrl.beam.elements._lumped",
              "aeroctrl.beam.elements._element")
    assert not set(moving) & set(dense), sorted(set(moving) & set(dense))


def test_a_warm_up_holds_the_cache_lock_and_waits_for_another(tmp_path, monkeypatch):
    """Numba saves a function's cache index without a lock between processes, so two warm-ups
    at once could pair an index entry with the other's code: a warm-up holds a ``flock`` next
    to its stamp while its parts run (another process cannot take it then), waits for one held
    elsewhere (here a short timeout turns the wait into the lock's error), and its children
    (``CHILD_ENV``) run under their parent's lock instead of waiting for it."""
    import fcntl

    from aeroctrl.errors import SetupError
    from aeroctrl.io.cache import build_lock, lock_path

    monkeypatch.setattr(_warmup, "stamp_path", lambda: tmp_path / "aeroctrl-warm-up.json")
    monkeypatch.delenv(_warmup.CHILD_ENV, raising=False)
    held = []

    def probe():  # from another open file description, as another process would
        fd = os.open(lock_path(_warmup.stamp_path()), os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            held.append(False)
            fcntl.flock(fd, fcntl.LOCK_UN)
        except BlockingIOError:
            held.append(True)
        finally:
            os.close(fd)

    monkeypatch.setitem(_warmup.PARTS, "rotations", probe)
    _warmup.warm_up(["rotations"])
    assert held == [True]
    monkeypatch.setattr(_warmup, "COMPILE_LOCK_TIMEOUT_S", 0.2)
    lock = lock_path(_warmup.stamp_path())
    holder = subprocess.Popen(  # another process's warm-up: holds the flock until told to stop
        [sys.executable, "-c", "import fcntl, os, sys; "
         "fd = os.open(sys.argv[1], os.O_RDWR | os.O_CREAT); "
         "fcntl.flock(fd, fcntl.LOCK_EX); print('held', flush=True); sys.stdin.read()",
         str(lock)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "held"
        with pytest.raises(SetupError, match="lock"):
            _warmup.warm_up(["rotations"])
        monkeypatch.setenv(_warmup.CHILD_ENV, "1")
        _warmup.warm_up(["rotations"])  # a child: under the lock its parent holds
    finally:
        holder.communicate("")
    assert held == [True, True]
    monkeypatch.delenv(_warmup.CHILD_ENV)
    with build_lock(_warmup.stamp_path()):  # released by the holder: taken at once
        pass
