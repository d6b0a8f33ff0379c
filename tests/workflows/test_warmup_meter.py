"""The compile meter of aeroctrl.workflows.warmup: it counts Numba compilations (outermost
and nested specialisations), not cache loads or calls of compiled kernels."""

from __future__ import annotations

import numba

from aeroctrl.workflows.warmup import CompileMeter


def test_meter_counts_outermost_and_nested_compilations():
    """A kernel calling another: one outermost compilation of two specialisations; calling it
    again with the same types compiles nothing; an int argument where a float was passed is
    one more outermost compilation (of both functions again, as Numba does)."""

    @numba.njit(cache=False)
    def inner(x):
        return 2.0 * x

    @numba.njit(cache=False)
    def outer(x):
        return inner(x) + 1.0

    with CompileMeter() as meter:
        assert outer(1.5) == 4.0
        assert outer(2.5) == 6.0
    assert meter.kernels == 1
    assert meter.specialisations == 2
    name = f"{__name__}.test_meter_counts_outermost_and_nested_compilations.<locals>"
    assert meter.by_kernel == {f"{name}.outer": 1, f"{name}.inner": 1}
    assert meter.wall_s > 0.0 and meter.cpu_s > 0.0
    with CompileMeter() as again:
        outer(3)
    assert again.kernels == 1 and again.by_kernel[f"{name}.outer"] == 1
    summary = again.summary()
    assert set(summary) == {"wall_s", "cpu_s", "kernels", "specialisations", "by_kernel"}


def test_meter_sees_nothing_outside_its_block():
    @numba.njit(cache=False)
    def f(x):
        return x + 1

    with CompileMeter() as meter:
        pass
    f(1)
    assert meter.kernels == 0 and meter.wall_s == 0.0


def test_stamp_records_parts_and_is_reset_by_a_source_change(tmp_path, monkeypatch):
    """A warm-up of some parts stamps those parts; later parts are added to the same stamp;
    a change of the sources (the fingerprint) drops every part."""
    from aeroctrl.workflows import warmup

    monkeypatch.setattr(warmup, "stamp_path", lambda: tmp_path / "aeroctrl-warm-up.json")
    monkeypatch.setattr(warmup, "_fingerprint", lambda: "sources A")
    assert not warmup.is_warm(["control"])
    warmup._write_stamp(["control"])
    assert warmup.is_warm(["control"]) and not warmup.is_warm(["control", "aero"])
    assert not warmup.is_warm()
    warmup._write_stamp(["aero"])
    assert warmup.is_warm(["control", "aero"])
    warmup._write_stamp()
    assert warmup.is_warm()
    monkeypatch.setattr(warmup, "_fingerprint", lambda: "sources B")
    assert not warmup.is_warm(["control"])
    warmup._write_stamp(["rotations"])
    assert warmup.is_warm(["rotations"]) and not warmup.is_warm(["control"])


def test_demo_skips_the_precompile_when_its_parts_are_stamped(tmp_path, monkeypatch):
    from aeroctrl.workflows import demos, warmup

    monkeypatch.setattr(warmup, "stamp_path", lambda: tmp_path / "aeroctrl-warm-up.json")
    monkeypatch.setattr(warmup, "_fingerprint", lambda: "sources A")
    warmup._write_stamp(demos.GLA_WARM_UP_PARTS)
    assert demos.precompile() == {"ran": False, "wall_s": 0.0, "cpu_s": 0.0, "parts": {}}
    assert set(demos.GLA_WARM_UP_PARTS) <= set(warmup.PARTS)


def test_compile_share_adds_the_children_and_this_process():
    """Children's warm-up 30 s wall / 50 s CPU plus 5 s / 4 s compiled here, of a run of
    70 s wall and 100 s CPU: 35 s and 54 s compiling, half the wall time, 54 % of the CPU.
    Exact arithmetic on binary fractions (tolerance 1e-12)."""
    from aeroctrl.workflows.demos import compile_share, compile_text

    pre = {"ran": True, "wall_s": 30.0, "cpu_s": 50.0, "parts": {"aero": 30.0}}
    meter = {"wall_s": 5.0, "cpu_s": 4.0, "kernels": 2, "specialisations": 3,
             "by_kernel": {"a.f": 2, "a.g": 1}}
    c = compile_share(70.0, 100.0, pre, meter)
    assert c["wall_s"] == 35.0 and c["cpu_s"] == 54.0
    assert c["compute_wall_s"] == 35.0 and c["compute_cpu_s"] == 46.0
    assert abs(c["share_wall"] - 0.5) < 1e-12 and abs(c["share_cpu"] - 0.54) < 1e-12
    assert c["in_process"] == {"wall_s": 5.0, "cpu_s": 4.0, "kernels": 2, "specialisations": 3}
    line = compile_text({"compile": c, "elapsed_s": 70.0, "cpu_s": 100.0})
    assert line.startswith("JIT compile: 35.0 s of 70.0 s wall (50 %), 54.0 s of 100.0 s CPU "
                           "(54 %); parallel warm-up")


def test_warm_up_reports_cpu_per_part_here_and_in_children(tmp_path, monkeypatch):
    """The control part (already in the cache when the suite's warm-up ran; else compiled)
    in this process and then with the rotations part in two child processes: every part
    that ran has a CPU time, the children's positive (each is a Python interpreter that
    imports numpy and numba, far above the clock's resolution).  This process's stamp (and
    lock) is a temporary file, not the kernel cache's: it records exactly the parts run.  (The
    child interpreters record their part in the stamp of the cache they compiled into, which
    is then true of it.)"""
    import json

    from aeroctrl.workflows import warmup

    stamp = tmp_path / "aeroctrl-warm-up.json"
    monkeypatch.setattr(warmup, "stamp_path", lambda: stamp)
    here: dict[str, float] = {}
    warmup.warm_up(["control"], cpu=here)
    assert set(here) == {"control"} and here["control"] >= 0.0
    kids: dict[str, float] = {}
    times = warmup.warm_up(["control", "rotations"], processes=2, cpu=kids)
    assert set(kids) == {"control", "rotations"} and min(kids.values()) > 0.0
    assert times["cpu"] >= sum(kids.values()) - 1e-6
    assert json.loads(stamp.read_text())["parts"] == ["control", "rotations"]
