"""Benchmark ``mpc_c``: the exported C MPC (:mod:`aeroctrl.control.codegen`) against the
Numba ``fast`` backend and the peers' generated or compiled solvers on the same QPs, at
H = 10-100, with the measured iteration bound of each horizon.

The design is the GLA controller ``controllers/goland_gla_mpc.toml`` (unit state and flap
weights, |flap| <= 10 deg, state feedback) at each horizon on the 8-state balanced ROM of the
coarse Goland GLA case (``--smoke``: a seeded 8-state modal model, H = 10). The gusts are
'1 - cos' at 1-2 times the case's 17.07 m/s, so that the flap saturates and the constraints
are active on a third of the steps (the thesis's bending design at 10 deg never touched its
bound on the ROM, so its iteration counts measured nothing). A closed gust run (20 m at 1.5
times 17.07 m/s) on the ROM is flown by the Python controller (``fast``); the per-step times of

* ``c_from_c``: the exported C replaying the run's measurements from a C loop (clock_gettime
  around each ``step``: estimator, QP and limits);
* ``c_ctypes``: the same C called from Python through ctypes;
* ``fast``: the Python MPC's ``step`` (Numba kernel; estimator in Python);
* ``daqp`` (peer, bench extra): ``daqp.solve`` of each step's condensed QP (setup and solve
  per call, the Python interface);
* ``cvxpygen`` (peer): CVXPYgen's C of the same QP (``q, l, u`` as parameters, OSQP inside,
  eps 1e-6), each entry updated and ``cpg_solve`` called from a C driver; the QP only;
* ``osqp_codegen`` (peer): OSQP 1.x's generated C (``OSQP.codegen``, embedded mode 1: vectors
  updated per step, warm-started ADMM, eps 1e-6, no polish) of the same condensed QP, compiled
  with a C driver replaying each step's ``q, l, u`` (``osqp_update_data_vec`` +
  ``osqp_solve``) from C; the QP only, no estimator;

are taken in the same process. ``worst_step_us`` is the run's slowest step with each step at
its fastest over the replays (the worst case without a loaded machine's preemptions; ``max``
keeps them). Code size: ``text + data`` of the compiled shared library
(``size``; the C driver included); RAM: the export's static report (constants, working storage),
for OSQP the ``bss + data`` of its library. The iteration bound
(:func:`aeroctrl.control.codegen.bound.iteration_study`): the worst count over 15 design gusts,
the cap twice that, 8 held-out gusts flown capped and uncapped. The thesis's figure (muAO-MPC C
through Python, 2.93 GHz i7): 1.31 ms mean, 2.9 ms max at H = 60.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from . import common

HORIZONS = {"full": (10, 20, 40, 60, 80, 100), "quick": (10, 60), "smoke": (10,)}
"""Horizons of a run by size."""
TAIL_REPLAYS = {"full": 2000, "quick": 1000, "smoke": 5}
"""Replays of the C step's tail study (at H = 60, or the largest horizon of the size)."""
PEERS = {"daqp": "daqp", "osqp_codegen": "osqp", "cvxpygen": "cvxpygen",
         "tinympc": "tinympc"}
"""Peer name -> package."""
UNAVAILABLE = {
    "tinympc": "not installed: tinympc 0.0.8 (the newest on the package index; checked with "
               "pip download tinympc==0.0.8 --no-deps, a source distribution only) declares "
               "Requires-Dist scipy<1.12.0,>=0.13.2 for python_version < 3.13, and aeroctrl "
               "runs on Python 3.11 with scipy 1.17 (numpy 2), so it cannot join the bench "
               "extra without downgrading scipy for the whole environment; not timed",
}
"""Peers that cannot run here, and why (recorded in ``peers`` and ``peer_status``)."""

NAME = "mpc_c"
THESIS = {"mean_ms": 1.31, "max_ms": 2.9, "horizon": 60, "source": "thesis fig 6.16, "
          "muAO-MPC C through Python on a 2.93 GHz Core i7"}
COARSE = {"aero.chordwise_panels": 6, "aero.spanwise_panels": 8, "aero.wake_chords": 5.0}
_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "@P@.h"
int @P@_replay(const @P@_real *meas, const @P@_real *prev, int steps, int plen,
               double *times, int *iters)
{
    int k;
    @P@_real u[@PU@_NU];
    struct timespec a, b;
    @P@_init();
    for (k = 0; k < steps; ++k) {
        clock_gettime(CLOCK_MONOTONIC, &a);
        @P@_step(meas + (long)k * @PU@_NMEAS, plen ? prev + (long)k * plen : 0, u);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[k] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
        iters[k] = @P@_iterations();
    }
    return 0;
}
"""
_OSQP_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "osqp.h"
#include "pk_workspace.h"
int pk_replay(const double *q, const double *l, const double *u, int steps, int n, int m,
              double *times, double *first, int *iters, int *status)
{
    int k;
    struct timespec a, b;
    for (k = 0; k < steps; ++k) {
        clock_gettime(CLOCK_MONOTONIC, &a);
        osqp_update_data_vec(&pk_solver, q + (long)k * n, l + (long)k * m, u + (long)k * m);
        osqp_solve(&pk_solver);
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[k] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
        first[k] = pk_solver.solution->x[0];
        iters[k] = (int)pk_solver.info->iter;
        status[k] = (int)pk_solver.info->status_val;
    }
    return 0;
}
"""

_CPG_DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <time.h>
#include "cpg_workspace.h"
#include "cpg_solve.h"
int cg_replay(const double *q, const double *l, const double *u, int steps, int n, int m,
              double *times, double *first, int *iters)
{
    int k, i;
    struct timespec a, b;
    for (k = 0; k < steps; ++k) {
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (i = 0; i < n; ++i)
            cpg_update_q(i, q[(long)k * n + i]);
        for (i = 0; i < m; ++i) {
            cpg_update_lo(i, l[(long)k * m + i]);
            cpg_update_hi(i, u[(long)k * m + i]);
        }
        cpg_solve();
        clock_gettime(CLOCK_MONOTONIC, &b);
        times[k] = (double)(b.tv_sec - a.tv_sec) + 1e-9 * (double)(b.tv_nsec - a.tv_nsec);
        first[k] = CPG_Result.prim->v[0];
        iters[k] = (int)CPG_Result.info->iter;
    }
    return 0;
}
"""


def _design(smoke: bool, horizon: int, rom: Any = None) -> Any:
    """The MPC of a horizon."""
    if smoke:
        from ..control.mpc import MPC
        from ..sim.synthetic import modal_model

        return MPC(modal_model(4, seed=3), Q=1.0, R=1.0, H=horizon, u_max=np.radians(5.0),
                   disturbance_inputs=[1])
    import dataclasses

    from ..control.spec import build_controller, load_controller_spec
    from ..io import SOURCE_ROOT

    spec = load_controller_spec(SOURCE_ROOT / "controllers/goland_gla_mpc.toml")
    spec = dataclasses.replace(spec, mpc={**spec.mpc, "horizon": horizon})
    return build_controller(spec, rom.model)


def _rom_and_gusts(smoke: bool) -> tuple[Any, float, float, str]:
    """The ROM (``None`` for the smoke model), the gust unit (model input per 17.07 m/s), the
    metres per sample and a label."""
    if smoke:
        return None, 6.0, 1.0, "modal 8-state, |u| <= 5 deg"
    from ..io import SOURCE_ROOT
    from ..workflows import gla

    case = gla.gust_case(str(SOURCE_ROOT / "models/goland_gla.toml"), 20.0, overrides=COARSE)
    rom = gla.reduced_model(gla.full_order_model(case), 8)
    v = case.flight.velocity
    return (rom, 17.07 / v, v * case.aero.time_step,
            "controllers/goland_gla_mpc.toml on the coarse Goland ROM (8 states)")


def _gust_run(mpc: Any, w: np.ndarray) -> dict[str, np.ndarray]:
    """Closed loop on the controller's own model flown by the Python MPC: measurements,
    commands, per-step times and the QP parameter vectors."""
    cm = mpc.model
    thetas: list[np.ndarray] = []
    solve = mpc.backend.solve

    def recording(theta: np.ndarray, advance: bool = True) -> int:
        thetas.append(np.array(theta))
        return solve(theta, advance)

    mpc.backend.solve = recording
    mpc.reset()
    x = np.zeros(cm.n)
    meas, cmds, times = [], [], []
    try:
        for k in range(w.size):
            meas.append(x.copy())
            t0 = time.perf_counter()
            u = mpc.step(x, w[k:k + 1, None])
            times.append(time.perf_counter() - t0)
            cmds.append(u)
            x = cm.A @ x + cm.B @ u + cm.Bw @ w[k:k + 1]
    finally:
        del mpc.backend.solve
    if not thetas:  # the lean path (state feedback, no preview) calls the kernel directly
        lay = mpc.problem.layout
        for k, xk in enumerate(meas):
            th = np.zeros(lay.size)
            th[lay.x] = xk
            th[lay.u_prev] = cmds[k - 1] if k else 0.0
            thetas.append(th)
    return {"meas": np.array(meas), "cmds": np.array(cmds), "times": np.array(times),
            "w": w, "thetas": np.array(thetas)}


def _c_loop(ctl: Any, run: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Replay the run's measurements through ctypes: commands, times, iterations."""
    ctl.init()
    cmds, times, its = [], [], []
    w = run["w"]
    for k, x in enumerate(run["meas"]):
        t0 = time.perf_counter()
        u = ctl.step(x, w[k:k + 1, None])
        times.append(time.perf_counter() - t0)
        cmds.append(u)
        its.append(ctl.iterations)
    return np.array(cmds), np.array(times), np.array(its)


def _c_replay(ctl: Any, run: dict[str, np.ndarray], repeats: int) -> np.ndarray:
    """The C driver's per-step times (s) over ``repeats`` replays."""
    import ctypes

    fn = ctl.lib.bench_mpc_replay
    steps = len(run["meas"])
    meas = np.ascontiguousarray(run["meas"], float)
    prev = np.ascontiguousarray(run["w"], float)
    tc = np.zeros(steps)
    itc = np.zeros(steps, np.int32)
    dp = ctypes.POINTER(ctypes.c_double)
    out = []
    for _ in range(repeats):
        fn(meas.ctypes.data_as(dp), prev.ctypes.data_as(dp), steps, 1,
           tc.ctypes.data_as(dp), itc.ctypes.data_as(ctypes.POINTER(ctypes.c_int)))
        out.append(tc.copy())
    return np.concatenate(out)


def _binary_size(lib: Path) -> dict[str, int] | None:
    """``text``, ``data``, ``bss`` bytes of a shared library (binutils ``size``), or ``None``."""
    import shutil
    import subprocess

    exe = shutil.which("size")
    if exe is None:
        return None
    res = subprocess.run([exe, str(lib)], capture_output=True, text=True, check=False)
    if res.returncode != 0:
        return None
    text, data, bss = (int(v) for v in res.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _daqp(mpc: Any, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    from ctypes import c_int

    import daqp

    qp = mpc.qp
    h = np.ascontiguousarray(qp.P, float)
    a = np.ascontiguousarray(qp.A, float)
    sense = np.zeros(a.shape[0], dtype=c_int)
    times, first = [], []
    for th in thetas:
        q, lo, hi = qp.vectors(th)
        lo = np.maximum(lo, -1e30)
        hi = np.minimum(hi, 1e30)
        t0 = time.perf_counter()
        x, _, exitflag, _ = daqp.solve(h, q, a, hi, lo, sense)
        times.append(time.perf_counter() - t0)
        first.append(x[:mpc.model.m] if exitflag >= 0 else np.full(mpc.model.m, np.nan))
    return np.array(times), np.array(first)


def _osqp_codegen(mpc: Any, thetas: np.ndarray, tmp: Path, repeats: int) -> dict[str, Any]:
    """OSQP 1.x's generated C of the condensed QP, replayed from C: times (s), first moves,
    iterations, statuses, library size."""
    import ctypes

    import osqp
    import scipy.sparse as sp

    qp = mpc.qp
    q, lo, hi = _qp_vectors(mpc, thetas)
    solver = osqp.OSQP()
    solver.setup(sp.triu(sp.csc_matrix(np.asarray(qp.P, float))).tocsc(), q[0],
                 sp.csc_matrix(np.asarray(qp.A, float)), lo[0], hi[0], verbose=False,
                 eps_abs=1e-6, eps_rel=1e-6, polishing=False, warm_starting=True,
                 max_iter=10000)
    folder = tmp / "osqp"
    solver.codegen(str(folder), parameters="vectors", extension_name=None,
                   force_rewrite=True, prefix="pk_")
    drv = folder / "driver.c"
    drv.write_text(_OSQP_DRIVER)
    lib = folder / "libpk.so"
    srcs = [str(p) for p in sorted((folder / "src").glob("*.c"))]
    _build(folder, [*srcs, str(folder / "pk_workspace.c"), str(drv)],
           [folder, folder / "inc/public", folder / "inc/private"], lib)
    dll = ctypes.CDLL(str(lib))
    n, m, steps = q.shape[1], lo.shape[1], q.shape[0]
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    times, first = np.zeros(steps), np.zeros(steps)
    its, st = np.zeros(steps, np.int32), np.zeros(steps, np.int32)
    all_t = []
    for _ in range(repeats):
        dll.pk_replay(q.ctypes.data_as(dp), lo.ctypes.data_as(dp), hi.ctypes.data_as(dp),
                      steps, n, m, times.ctypes.data_as(dp), first.ctypes.data_as(dp),
                      its.ctypes.data_as(ip), st.ctypes.data_as(ip))
        all_t.append(times.copy())
    src_bytes = sum(p.stat().st_size for p in folder.rglob("*.[ch]"))
    return {"times": np.concatenate(all_t), "first": first.copy(), "iterations": its.copy(),
            "status": st.copy(), "size": _binary_size(lib), "source_bytes": src_bytes}


def _qp_vectors(mpc: Any, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each step's ``q, l, u`` of the condensed QP (infinite bounds at +-1e30)."""
    vec = [mpc.qp.vectors(th) for th in thetas]
    return (np.ascontiguousarray([v[0] for v in vec], float),
            np.ascontiguousarray([np.maximum(v[1], -1e30) for v in vec], float),
            np.ascontiguousarray([np.minimum(v[2], 1e30) for v in vec], float))


def _build(folder: Path, sources: list[str], includes: list[Path], lib: Path) -> None:
    import subprocess

    from ..control.codegen import find_compiler

    cmd = [find_compiler(), "-O3", "-fPIC", "-shared",
           *(a for d in includes for a in ("-I", str(d))), "-o", str(lib), *sources, "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=folder)
    if res.returncode != 0:
        raise RuntimeError(f"generated code did not compile: {res.stderr[-400:]}")


def _cvxpygen(mpc: Any, thetas: np.ndarray, tmp: Path, repeats: int) -> dict[str, Any]:
    """CVXPYgen's C (OSQP inside) of the condensed QP with ``q, l, u`` as parameters, replayed
    from C (each parameter entry updated, then ``cpg_solve``)."""
    import contextlib
    import ctypes
    import io

    import cvxpy as cp
    from cvxpygen import cpg

    qp = mpc.qp
    q, lo, hi = _qp_vectors(mpc, thetas)
    nv, nc = q.shape[1], lo.shape[1]
    v = cp.Variable(nv, name="v")
    qpar, lpar, upar = (cp.Parameter(nv, name="q"), cp.Parameter(nc, name="lo"),
                        cp.Parameter(nc, name="hi"))
    a = np.asarray(qp.A, float)
    prob = cp.Problem(cp.Minimize(0.5 * cp.quad_form(v, cp.psd_wrap(np.asarray(qp.P, float)))
                                  + qpar @ v), [a @ v >= lpar, a @ v <= upar])
    qpar.value, lpar.value, upar.value = q[0], lo[0], hi[0]
    folder = tmp / "cpg"
    with contextlib.redirect_stdout(io.StringIO()):
        cpg.generate_code(prob, code_dir=str(folder), solver="OSQP", wrapper=False,
                          solver_opts={"eps_abs": 1e-6, "eps_rel": 1e-6, "max_iter": 10000})
    c = folder / "c"
    (c / "driver.c").write_text(_CPG_DRIVER)
    srcs = [str(p) for p in sorted((c / "solver_code" / "src").glob("*.c"))]
    srcs += [str(c / "solver_code" / "workspace.c"), str(c / "src" / "cpg_solve.c"),
             str(c / "src" / "cpg_workspace.c"), str(c / "driver.c")]
    lib = c / "libcpg.so"
    _build(c, srcs, [c / "include", c / "solver_code", c / "solver_code/inc/public",
                     c / "solver_code/inc/private"], lib)
    dll = ctypes.CDLL(str(lib))
    steps = q.shape[0]
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    times, first, its = np.zeros(steps), np.zeros(steps), np.zeros(steps, np.int32)
    all_t = []
    for _ in range(repeats):
        dll.cg_replay(q.ctypes.data_as(dp), lo.ctypes.data_as(dp), hi.ctypes.data_as(dp),
                      steps, nv, nc, times.ctypes.data_as(dp), first.ctypes.data_as(dp),
                      its.ctypes.data_as(ip))
        all_t.append(times.copy())
    src_bytes = sum(p.stat().st_size for p in c.rglob("*.[ch]"))
    return {"times": np.concatenate(all_t), "first": first.copy(), "iterations": its.copy(),
            "status": np.ones(steps, np.int32), "size": _binary_size(lib),
            "source_bytes": src_bytes}


def _worst_step_us(times: np.ndarray, repeats: int) -> float:
    """The closed-loop run's slowest step, each step at its fastest over the replays (us):
    the worst case of the run without the preemptions of a loaded machine."""
    return float(np.asarray(times).reshape(repeats, -1).min(axis=0).max() * 1e6)


GOAL_P99_US = 30.0
"""The tail goal of the C step at H = 60 (us, ``c_from_c``)."""


def tail_study(times: np.ndarray, iterations: np.ndarray, replays: int,
               load_before: list[float] | None, goal_us: float = GOAL_P99_US,
               slowest: int = 20) -> dict[str, Any]:
    """The tail of the C step's times over many replays of one run, and its cause.

    Every replay flies the same measurements from ``init``, so a step's iteration count (its
    work) is the same in every replay and a step's fastest replay is its time without
    preemption. A sample far above its own step's fastest replay was preempted (the OS, a
    loaded machine); a step whose fastest replay is itself slow is slow by its work.

    Parameters
    ----------
    times
        ``(replays * steps,)`` per-step times (s), replay after replay.
    iterations
        ``(steps,)`` active-set iterations of each step (both attempts).
    replays
        Replays in ``times``.
    load_before
        Load averages (1, 5, 15 min) when the replays started.
    goal_us
        The p99 goal (us).
    slowest
        How many of the slowest samples to list.

    Returns
    -------
    dict
        ``p50/p99/p99_9/max`` of all samples (us); the same of each step's fastest replay
        (``work_*``); the iteration count's median, p99 and max over the steps; the slowest
        samples with their step, iteration count and that step's fastest replay; how many
        samples exceed the goal and how many of those are preempted (more than 5 times their
        step's fastest replay); how many steps exceed it even at their fastest replay (slow by
        their work) and their fewest iterations; the median time per iteration of the
        multi-iteration steps at their fastest; the load averages before and after; whether
        the goal is met.
    """
    its = np.asarray(iterations, int)
    t = np.asarray(times, float).reshape(replays, its.size) * 1e6
    best = t.min(axis=0)
    flat = t.ravel()
    order = np.argsort(flat)[::-1][:slowest]
    rows = [{"us": float(flat[i]), "step": int(i % its.size),
             "iterations": int(its[i % its.size]),
             "step_fastest_us": float(best[i % its.size])} for i in order]
    over = flat > goal_us
    steps_over = np.nonzero(over.reshape(replays, its.size))[1]
    preempted = flat[over] > 5.0 * best[steps_over]
    slow_work = best > goal_us
    multi = its >= 2
    load_after = common.load_average()

    def pct(a: np.ndarray) -> dict[str, float]:
        return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)),
                "p99_9": float(np.percentile(a, 99.9)), "max": float(a.max())}

    p = pct(flat)
    return {"replays": replays, "samples": int(flat.size), "unit": "us", **p,
            **{f"work_{k}": v for k, v in pct(best).items()},
            "iterations_median": float(np.median(its)),
            "iterations_p99": float(np.percentile(its, 99)), "iterations_max": int(its.max()),
            "slowest": rows, "goal_p99_us": goal_us, "goal_met": p["p99"] <= goal_us,
            "samples_over_goal": int(over.sum()),
            "over_goal_preempted": int(preempted.sum()),
            "over_goal_max_iterations": int(its[steps_over].max()) if over.any() else None,
            "steps_over_goal_at_fastest": int(slow_work.sum()),
            "steps_over_goal_at_fastest_min_iterations": (
                int(its[slow_work].min()) if slow_work.any() else None),
            "work_us_per_iteration_median": (
                float(np.median(best[multi] / its[multi])) if multi.any() else None),
            "load_average_before": load_before, "load_average_after": load_after,
            "cpus": os.cpu_count()}


def _one_horizon(mpc: Any, unit: float, metres: float, steps: int, repeats: int,
                 peers: bool, table: dict[str, str], smoke: bool,
                 tail_replays: int = 0) -> dict[str, Any]:
    """Every case and the iteration bound at one horizon (``tail_replays``: the C step's tail
    over that many more replays, :func:`tail_study`)."""
    from ..control.codegen import NativeController, compile_shared, export_c
    from ..control.codegen.bound import iteration_study, one_minus_cos

    def gusts(lengths: tuple[float, ...], amps: tuple[float, ...]) -> list[np.ndarray]:
        return [one_minus_cos(steps, max(2, round(ln / metres)), a * unit, start=2)
                for ln in lengths for a in amps]

    if smoke:
        design, held = gusts((10, 20), (1.0, 2.0)), gusts((15,), (1.5,))
        w = one_minus_cos(steps, 20, 1.5 * unit, start=2)
    else:
        design = gusts((10, 20, 40, 80, 120), (1.0, 1.5, 2.0))
        held = gusts((15, 30, 60, 100), (1.25, 1.75))
        w = one_minus_cos(steps, max(2, round(20.0 / metres)), 1.5 * unit, start=2)
    h = mpc.horizon
    run_ = _gust_run(mpc, w)
    cases: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as tmp_s:
        tmp = Path(tmp_s)
        exp = export_c(mpc, tmp, name="bench_mpc")
        drv = tmp / "driver.c"
        drv.write_text(_DRIVER.replace("@PU@", "BENCH_MPC").replace("@P@", "bench_mpc"))
        lib = compile_shared(exp, extra_sources=[drv], extra_flags=["-O3"])
        ctl = NativeController(exp, lib)
        cmds_c, t_ctypes, its = _c_loop(ctl, run_)
        for _ in range(repeats - 1):
            t_ctypes = np.concatenate([t_ctypes, _c_loop(ctl, run_)[1]])
        t_c = _c_replay(ctl, run_, repeats)
        tail = None
        if tail_replays:
            load0 = common.load_average()
            tail = tail_study(_c_replay(ctl, run_, tail_replays), its, tail_replays, load0)
        err = float(np.abs(cmds_c - run_["cmds"]).max())
        bound = iteration_study(ctl, mpc.model, design, held)
        size = _binary_size(lib)
        export = {"memory_bytes": exp.memory, "sizes": exp.sizes,
                  "first_move_vs_fast_max_abs_rad": err,
                  "source_bytes": exp.source.stat().st_size + exp.header.stat().st_size,
                  "library_bytes": size}
        code = None if size is None else size["text"] + size["data"]
        ram = exp.memory["constants"] + exp.memory["work"]
        common_kw = {"horizon": h, "code_bytes": code, "ram_bytes": ram,
                     "max_iterations_in_run": int(its.max())}
        active = np.tile(its > 1, repeats)
        cases.append({"name": "c_from_c", **common.stats(t_c, "us", mean=True), "peer": False,
                      **common_kw, "worst_step_us": _worst_step_us(t_c, repeats),
                      "median_multi_iteration_steps_us": (
                          float(np.median(t_c[active]) * 1e6) if active.any() else None),
                      **({"tail": tail} if tail else {})})
        cases.append({"name": "c_ctypes", **common.stats(t_ctypes, "us", mean=True),
                      "peer": False, **common_kw,
                      "worst_step_us": _worst_step_us(t_ctypes, repeats)})
        cases.append({"name": "fast", **common.stats(run_["times"], "us", mean=True),
                      "peer": False, "horizon": h})
        if peers:
            try:
                t_d, first = _daqp(mpc, run_["thetas"])
                cases.append({"name": "daqp", **common.stats(t_d, "us", mean=True),
                              "peer": True, "horizon": h,
                              "first_move_vs_fast_max_abs_rad": float(np.nanmax(np.abs(
                                  first[:, 0] - run_["cmds"][:len(first), 0])))})
                common.record_peer(table, "daqp", common.RAN)
            except ImportError as exc:
                common.record_peer(table, "daqp", common.not_installed(exc))
            except Exception as exc:  # pragma: no cover - a peer's failure is reported
                common.record_peer(table, "daqp", common.failed(exc))
            for peer, fn in (("osqp_codegen", _osqp_codegen), ("cvxpygen", _cvxpygen)):
                try:
                    o = fn(mpc, run_["thetas"], tmp, repeats)
                except ImportError as exc:
                    common.record_peer(table, peer, common.not_installed(exc))
                    continue
                except Exception as exc:  # pragma: no cover - a peer's failure is reported
                    common.record_peer(table, peer, common.failed(exc))
                    continue
                osz = o["size"]
                cases.append({
                    "name": peer, **common.stats(o["times"], "us", mean=True),
                    "peer": True, "horizon": h,
                    "code_bytes": None if osz is None else osz["text"] + osz["data"],
                    "ram_bytes": None if osz is None else osz["data"] + osz["bss"],
                    "source_bytes": o["source_bytes"],
                    "max_iterations_in_run": int(o["iterations"].max()),
                    "worst_step_us": _worst_step_us(o["times"], repeats),
                    "first_move_vs_fast_max_abs_rad": float(np.abs(
                        o["first"] - run_["cmds"][:len(o["first"]), 0]).max())})
                if peer == "osqp_codegen":
                    cases[-1]["unsolved"] = int(np.sum(o["status"] != 1))
                common.record_peer(table, peer, common.RAN)
    return {"cases": cases, "iteration_bound": {"horizon": h, **bound}, "export": export}


def run(quick: bool = False, peers: bool = True, progress: bool = False,
        smoke: bool = False) -> dict[str, Any]:
    """Run the benchmark.

    Parameters
    ----------
    quick
        H = 10 and 60, fewer replays.
    peers
        Also time DAQP and OSQP's generated code (the bench extra).
    progress
        Unused (accepted for ``aeroctrl bench``).
    smoke
        The modal model at H = 10, a short run.
    """
    size = common.size_name(quick, smoke)
    rom, unit, metres, label = _rom_and_gusts(smoke)
    steps = 120 if smoke else 300
    repeats = 2 if smoke else (5 if quick else 30)
    table = common.peer_table(PEERS, peers)
    if peers:
        for name, why in UNAVAILABLE.items():
            common.record_peer(table, name, why)
    cases: list[dict[str, Any]] = []
    bounds, exports = [], {}
    for h in HORIZONS[size]:
        tail = (TAIL_REPLAYS[size] if h == (60 if 60 in HORIZONS[size] else HORIZONS[size][-1])
                else 0)
        one = _one_horizon(_design(smoke, h, rom), unit, metres, steps, repeats, peers, table,
                           smoke, tail)
        fast_med = next(c["median"] for c in one["cases"] if c["name"] == "fast")
        for c in one["cases"]:
            c["ratio_to_fast_median"] = c["median"] / fast_med
        cases += one["cases"]
        bounds.append(one["iteration_bound"])
        exports[str(h)] = one["export"]
    ref = str(60 if "60" in exports else HORIZONS[size][-1])
    b_ref = next(b for b in bounds if str(b["horizon"]) == ref)
    result = common.result_header(NAME, size, table, packages=("daqp", "osqp"))
    result.update(
        design=label, horizons=list(HORIZONS[size]), steps=steps, repeats=repeats, cases=cases,
        thesis=THESIS, export=exports[ref], exports=exports,
        iteration_bound={"cap": b_ref["cap"], "horizon": int(ref), "by_horizon": bounds,
                         "proven": "per step at most 2 attempts x cap iterations of bounded "
                                   "work; every command within the hard input/rate bounds; "
                                   "bit-identical to the uncapped loop on any run whose steps "
                                   "all stay within the cap (a capped step is flagged)",
                         "measured": "worst count over the design gusts; cap = 2 x worst; "
                                     "held-out gusts flown capped vs uncapped"})
    return result


def _tail_lines(result: dict[str, Any]) -> list[str]:
    """The text of the tail studies of a result."""
    out = []
    for c in result["cases"]:
        t = c.get("tail")
        if t:
            out.append(
                f"c_from_c tail at H = {c['horizon']} ({t['replays']} replays, {t['samples']} "
                f"steps): p50 {t['p50']:.3g}, p99 {t['p99']:.3g}, p99.9 {t['p99_9']:.3g}, max "
                f"{t['max']:.4g} us (goal p99 <= {t['goal_p99_us']:g}: "
                f"{'met' if t['goal_met'] else 'NOT met'}); without preemption (each step's "
                f"fastest replay) p99 {t['work_p99']:.3g}, max {t['work_max']:.3g} us; "
                f"iterations p99 {t['iterations_p99']:g}, max {t['iterations_max']}; "
                f"{t['samples_over_goal']} samples over the goal, {t['over_goal_preempted']} of "
                f"them preempted, {t['steps_over_goal_at_fastest']} steps over it at their "
                f"fastest (>= {t['steps_over_goal_at_fastest_min_iterations']} iterations); "
                f"load {t['load_average_before']} -> {t['load_average_after']}")
    return out


def format_table(result: dict[str, Any]) -> str:
    """The text of a result.

    Parameters
    ----------
    result
        Of :func:`run`.
    """
    lines = [f"{b['horizon']:>4}: worst {b['worst_design']} (held out {b['worst_held_out']}), "
             f"cap {b['cap']}, capped vs exact {b['max_abs_command_difference']:.3g}, "
             f"active {b['active_fraction']:.2f}, on a hard bound {b['hard_bounds_active']:.2f}"
             for b in result["iteration_bound"]["by_horizon"]]
    return "\n".join([
        f"{NAME}: {result['design']}, {result['steps']} steps x {result['repeats']}",
        common.format_cases(result["cases"], ("horizon",)),
        "iteration bound by horizon:", *lines, *_tail_lines(result),
        f"thesis: {THESIS['mean_ms']} ms mean, {THESIS['max_ms']} ms max at H = 60",
        common.format_peers(result)])


def main(argv: list[str] | None = None) -> None:
    """``python -m aeroctrl.benchmarks.mpc_c``.

    Parameters
    ----------
    argv
        Command-line arguments (default ``sys.argv[1:]``).
    """
    common.bench_main(NAME, run, format_table, argv)


if __name__ == "__main__":
    main()
