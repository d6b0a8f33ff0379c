"""Compile every Numba kernel of the package once, ahead of its first use.

The hot loops are ``numba.njit(cache=True)`` kernels: the first call of each in a fresh
installation compiles it -- minutes for the whole package on two cores; the beam's banded
system kernel and its element drivers, which inline the whole beam physics, take most of it --
and writes it to Numba's on-disk cache, from which every later process loads it in
milliseconds. :func:`warm_up` does that compilation up front. The test suite runs it in the
pytest-xdist controller before the workers start (``tests/conftest.py``), so that the workers
load the kernels instead of each compiling the same ones; users can run it once after
installing, on all cores::

    python -m aeroctrl.workflows.warmup     # or: -j 1, or a list of parts

Numba compiles one specialisation per distinct argument type -- a read-only array, a
non-contiguous view or an ``int`` where a ``float`` was passed before is a new compilation of
the whole kernel -- so the parts run tiny problems through the library's own code paths (a
two-panel wing: UVLM steps and linearisation, interface, beam statics and dynamics, the
nonlinear plant; a small MPC and saturated LQR), which produce exactly the argument types the
library passes, and call the public kernels with plain arrays as a user or a test does.

The parts are units that can be compiled in parallel processes: :data:`AFTER` starts a part
only after the parts whose kernels it reuses, or that compile specialisations of the same
functions, have finished (two processes would compile the same callee twice, and adding to one
function's cache index at the same time can lose an entry). The GLA demo compiles only the parts
it uses (:data:`aeroctrl.workflows.demos.GLA_WARM_UP_PARTS`). Once the
cache holds everything, a stamp (:func:`stamp_path`) records the package sources and versions it
was built from, and :func:`is_warm` lets callers skip the warm-up altogether.

The cache itself lives in a directory keyed on all kernel sources (:mod:`aeroctrl._kernel_cache`):
an edited or updated kernel file gives a fresh cache, so that no kernel keeps an inlined callee's
old code, whether it was compiled here or lazily by a script, a notebook or a test, and two
checkouts of different commits use separate caches (and stamps and locks).
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .._kernel_cache import KERNEL_MODULES

_BEAM = {"start": [0.0, 0.0, 0.0], "end": [2.0, 1.0, 0.5], "normal": [0.0, 0.0, 1.0],
         "nodes_per_element": 3, "EA": 1e7, "GA": 1e7, "GJ": 1e4, "EI2": 2e4, "EI3": 4e4,
         "mass_per_length": 1.0, "I1": 0.1, "tip_force": [0.0, 0.0, -5.0]}
# 2 elements: dense storage (serial element driver); 8: banded (the band system kernel)
_DENSE, _BAND = 2, 8


def _wing_case(boundary: str = "clamped", wake: str = "prescribed") -> dict[str, Any]:
    """A tiny wing with a flap (every interface term non-zero): 2 x 4 panels, 2 elements."""
    return {
        "name": "warm_up_wing",
        "flight": {"velocity": 30.0, "density": 1.0, "alpha_deg": 3.0},
        "aero": {"chordwise_panels": 2, "spanwise_panels": 4, "wake_chords": 1.0,
                 "wake": wake},
        "surfaces": [{
            "name": "wing", "span": 4.0, "chord": [1.0, 0.8], "sweep_deg": 5.0,
            "twist_deg": [1.0, 0.0], "elastic_axis": 0.4,
            "control_surfaces": [{"name": "flap", "hinge": 0.7, "span_start": 0.5,
                                  "span_end": 1.0}]}],
        "beam": {"surface": "wing", "elements": _DENSE, "nodes_per_element": 3,
                 "EA": 1e7, "GA": 1e7, "GJ": 2e4, "EI2": 4e4, "EI3": 1e6,
                 "mass_per_length": 2.0, "I1": 0.2, "centre_of_mass": 0.45,
                 "boundary": boundary},
    }


def _beam_model(elements: int, boundary: str = "clamped", gravity: float = 0.0,
                lumped: bool = False) -> Any:
    from ..beam import build_beam
    from ..case import parse_beam

    spec = dict(_BEAM, elements=elements, boundary=boundary)
    if lumped:
        spec["lumped_masses"] = [{"mass": 0.5, "span_fraction": 0.5,
                                  "offset": [0.0, 0.05, 0.0]}]
    return build_beam(parse_beam(spec, "warm_up"), gravity=gravity)


def _read_only(values: Any) -> np.ndarray:
    out = np.array(values, dtype=float)
    out.flags.writeable = False
    return out


# --- the parts ------------------------------------------------------------------------------
def _aero() -> None:
    """UVLM kernels with a prescribed wake: direct calls of the ring, influence and step
    kernels with plain arrays (serial and ``prange`` twins: which one the library calls depends
    on the problem's size), a steady solution, one step, the linearisation -- what the GLA
    demo's UVLM uses (the ``prange`` vertex velocity kernel, which the demo's sizes never call,
    and the public velocity-matrix kernel, which the library never calls, are in
    ``aero_free``)."""
    from ..aero import kernels, linear_kernels, rigid, step_kernels, vertex_kernels
    from ..aero.linear import LinearUVLM
    from ..aero.uvlm import uvlm_from_case
    from ..case import load_case

    kernels.warm_up(unused=False)
    linear_kernels.warm_up()
    step_kernels.warm_up()
    vertex_kernels.warm_up(parallel=False)
    rigid.matvec(np.eye(2), np.ones(2))
    case = load_case(_wing_case(wake="prescribed"))
    uv, _ = uvlm_from_case(case)
    st = uv.steady()
    uv.step(st, st.zeta, st.zeta_dot)
    LinearUVLM(uv, st, case.scaling)


def _aero_free() -> None:
    """The free wake: the treecode far field's kernels and a free-wake step (not used by the
    GLA demo's prescribed wake), the ``prange`` vertex velocity kernel of larger problems
    (the GLA demo's sizes call its serial twin, which ``aero`` compiles) and the public
    velocity-matrix kernel (:func:`aeroctrl.aero.kernels.velocity_matrix_soa`), which the
    library never calls."""
    from ..aero import farfield, kernels, vertex_kernels
    from ..aero.uvlm import uvlm_from_case
    from ..case import load_case

    farfield.warm_up()
    # what aero compiled is loaded from the cache (the serial twin, the other ring kernels)
    kernels.warm_up()
    vertex_kernels.warm_up()
    uv, _ = uvlm_from_case(load_case(_wing_case(wake="free")))
    st = uv.steady()
    uv.step(st, st.zeta, st.zeta_dot)


def _beam_dense() -> None:
    """Dense beam storage on an A frame at rest (clamped, with and without gravity): statics,
    dynamics (full and modified Newton), root loads, modes -- the serial element driver of a
    fixed frame; what the GLA demo's beam uses."""
    from ..beam import initial_accelerations, linalg3, natural_modes, root_loads, solve_static, step

    # a callee that the band kernel (beam_band) and the interface kernels (coupling), which
    # may compile at the same time, both use: compiled here, before either starts
    linalg3.cross(np.zeros(3), np.ones(3))
    for gravity in (0.0, 9.81):
        model = _beam_model(_DENSE, "clamped", gravity)
        st = solve_static(model)
        s0 = initial_accelerations(model, st)
        for newton in ("full", "modified"):
            step(model, s0, 1e-3, newton=newton)
        root_loads(model, st)
        natural_modes(model, n=2)


def _beam_free() -> None:
    """The rest of dense storage, which a clamped structure without lumped masses stepped in
    time (the GLA demo's) never compiles: a free-flying beam with gravity and a lumped mass
    (full and modified Newton: the general serial element driver with the moving-frame
    inertial terms, the lumped-mass kernel), energy and strains."""
    from ..beam import (
        BeamState,
        energy,
        initial_accelerations,
        nodal_strains,
        solve_static,
        step,
        strain_jacobian,
    )

    model = _beam_model(_DENSE, "free_flying", 9.81, lumped=True)
    st = BeamState.reference(model)
    s0 = initial_accelerations(model, st)
    for newton in ("full", "modified"):
        step(model, s0, 1e-3, newton=newton)
    energy(model, st)
    model = _beam_model(_DENSE)
    st = solve_static(model)
    energy(model, st), nodal_strains(model, st)
    strain_jacobian(model, st, node=model.n_nodes - 1)


def _beam_band() -> None:
    """Banded beam storage without gravity: static and dynamic steps -- the band system
    kernel, which the GLA demo's plant beam (10 clamped elements) uses (and, the modified
    Newton step, the compiled Newton loop of :mod:`aeroctrl.beam.band_newton`)."""
    from ..beam import initial_accelerations, solve_static, step

    model = _beam_model(_BAND)
    st = solve_static(model)
    s0 = initial_accelerations(model, st)
    for newton in ("full", "modified"):
        step(model, s0, 1e-3, newton=newton)


def _beam_band_gravity() -> None:
    """Banded statics with gravity (band assembly of the serial driver's element terms)."""
    from ..beam import solve_static

    solve_static(_beam_model(_BAND, gravity=9.81))


def _beam_parallel() -> None:
    """The ``prange`` element driver of large models."""
    from ..beam import BeamState, state_residual
    from ..beam.elements import PARALLEL_MIN_ELEMENTS

    model = _beam_model(PARALLEL_MIN_ELEMENTS)
    state_residual(model, BeamState.reference(model))


def _rotations() -> None:
    """The rotation kernels as public functions: with plain arrays (a user, a test) and, for
    those the library also calls from Python, with read-only rows of frozen states."""
    from ..beam import rotations as rot

    w = np.array([0.3, 0.1, -0.2])
    for arr in (np.array, _read_only):
        v, q = arr([0.1, -0.2, 0.3]), arr([1.0, 0.0, 0.0, 0.0])
        rot.crv2rot(v), rot.crv2tan(v), rot.quat2rot(q), rot.quat_step(q, w, 0.01)
        rot.quat_multiply(q, np.array([1.0, 0.0, 0.0, 0.0]))
        rot.dxv(v, w, 1), rot.dxtv(v, w, 0)
    v = np.array([0.1, -0.2, 0.3])
    q = np.array([1.0, 0.0, 0.0, 0.0])
    rot.rot2crv(rot.crv2rot(v)), rot.crv_nearest(v, w), rot.quat_rate(q, w)
    rot.rot2quat(np.eye(3)), rot.a1_operator(v, w), rot.coefficients(v, 1)
    for k in (0, 1):
        rot.xmat(v, k), rot.dx(v, w, k), rot.dxv(v, w, k), rot.dxtv(v, w, k)
        rot.hess(v, w, np.array([0.2, 0.4, -0.1]), k)


def _coupling() -> None:
    """Interface and plant kernels: kinematics, loads and their linearisation of a clamped and
    a free-flying wing, one nonlinear plant step (dense beam, prescribed wake)."""
    from ..case import load_case
    from ..coupling import NonlinearPlant
    from ..coupling.model import build_aeroelastic

    for boundary in ("clamped", "free_flying"):
        system = build_aeroelastic(load_case(_wing_case(boundary)))
        st = system.undeformed()
        iface = system.interface
        forces = np.ones((iface.n_vertices, 3))
        iface.lattice_kinematics(st)
        iface.nodal_loads(st, forces)
        iface.frame_loads(iface.lattice_motion(st)[2], forces)
        iface.generalised_forces(st, forces)
        iface.linearise(st, forces)
        if boundary == "clamped":
            NonlinearPlant(system).warm_up()


def _control() -> None:
    """The fast MPC backend (and its LDL updates) and the saturated, rate-limited LQR."""
    from ..control import LQR, MPC
    from ..control.backends import fast
    from ..sim.synthetic import modal_model

    fast.warm_up()
    model = modal_model(2, seed=0)
    x = np.full(model.n_states, 0.5)
    kw = {"Q": 1.0, "R": 1.0, "u_max": 0.01, "rate_max": 1.0, "disturbance_inputs": [1]}
    MPC(model, H=3, **kw).step(x)
    LQR(model, **kw).step(x)


PARTS: dict[str, Callable[[], None]] = {
    "beam_dense": _beam_dense, "aero": _aero, "coupling": _coupling, "beam_free": _beam_free,
    "beam_band": _beam_band, "beam_parallel": _beam_parallel, "aero_free": _aero_free,
    "control": _control, "beam_band_gravity": _beam_band_gravity, "rotations": _rotations,
}
"""The parts of :func:`warm_up`, in the order they are started when a process is free and what
they wait for (:data:`AFTER`) has finished. The two longest, ``beam_dense`` and ``aero``, go
first; ``coupling``, which waits for both, before the rest: in the GLA demo's warm-up
(``beam_dense``, ``aero``, ``coupling``, ``beam_band``, ``control``) ``control`` fills the
other process while ``beam_dense`` finishes, and ``beam_band`` runs beside ``coupling``
instead of leaving one process idle at the end."""

AFTER: dict[str, tuple[str, ...]] = {
    # the band kernel and the prange driver call the point kernels that the serial drivers
    # compile (elastic and inertial point terms; the moving-frame ones and the lumped-mass
    # kernel in beam_free): loaded from the cache, not compiled again
    "beam_free": ("beam_dense",),
    # (the band kernel also reuses beam_dense's specialisations of the element and nodal-load
    # kernels; with beam_free it compiles only itself, the prange driver only itself)
    "beam_band": ("beam_dense", "beam_free"),
    "beam_parallel": ("beam_dense", "beam_free"),
    "beam_band_gravity": ("beam_band", "beam_dense"),  # band assembly + the serial driver
    "coupling": ("beam_dense", "aero"),  # the plant steps the dense beam and the UVLM
    "aero_free": ("aero",),  # the free wake's step calls the prescribed wake's kernels
    # the public rotation kernels with a user's argument types: some are also compiled by the
    # free-flying beam (quaternion steps, the *_co operators) and the interface (dxtv, hess),
    # so this part waits for both (one process compiles each specialisation, one writes each
    # index file at a time)
    "rotations": ("beam_dense", "beam_free", "coupling"),
}
"""Parts that reuse other parts' kernels, or compile specialisations of the same function, are
started once those have finished (in a single process the order of :data:`PARTS` respects
this). Two parts without such an order compile no function in common (measured from an empty
cache: ``studies/benchmarks/coldstart_profile.py``): Numba keeps one cache index file per
function, and two processes adding to it at once can lose one entry (or pair an entry with the
other's code), besides compiling a shared callee twice."""


# --- running them ---------------------------------------------------------------------------
def warm_up(parts: Iterable[str] | None = None, processes: int = 1,
            report: Callable[[str, float], None] | None = None,
            cpu: dict[str, float] | None = None) -> dict[str, float]:
    """Compile (or load from Numba's on-disk cache) the kernels of the package.

    Parameters
    ----------
    parts
        Names of :data:`PARTS` to run (default all).
    processes
        Number of processes: 1 runs the parts here, in order; more runs each part in a child
        process (a fresh interpreter, the same environment), at most ``processes`` at a time,
        respecting :data:`AFTER`. Kernels compiled in a child are in the cache, not in this
        process.
    report
        Called as ``report(part, seconds)`` when a part finishes.
    cpu
        If given, filled with the CPU seconds of each part (its child process's, or this
        process's while it ran here).

    Returns
    -------
    dict
        Wall-clock seconds per part (compilation on a cold cache, loading on a warm one),
        ``"total"``: the wall-clock time of the whole warm-up (s), and ``"cpu"``: the CPU time
        it used, this process and its children (s). The parts that ran are added to the
        stamp of :func:`is_warm`.
    """
    names = list(PARTS) if parts is None else [p for p in PARTS if p in set(parts)]
    unknown = sorted(set(parts or ()) - set(PARTS))
    if unknown:
        raise ValueError(f"warm_up: unknown part(s) {unknown}; allowed: {', '.join(PARTS)}")
    if int(processes) < 1:
        raise ValueError(f"warm_up: processes = {processes}, must be at least 1")
    t0, c0 = time.perf_counter(), cpu_seconds()
    cpu = {} if cpu is None else cpu
    with _compile_lock():
        fingerprint = _fingerprint()  # the sources as they are when compiling starts
        out = (_run_here(names, report, cpu) if int(processes) == 1 or len(names) == 1
               else _run_children(names, int(processes), report, cpu))
        out["total"] = time.perf_counter() - t0
        out["cpu"] = cpu_seconds() - c0
        _write_stamp(names, fingerprint)  # before another process waiting for the lock reads it
    return out


CHILD_ENV = "AEROCTRL_WARM_UP_CHILD"
"""Set in the environment of a warm-up's child processes: they run under their parent's lock."""

COMPILE_LOCK_TIMEOUT_S = 7200.0
"""Longest wait for another process's warm-up (s)."""


@contextmanager
def _compile_lock() -> Iterator[None]:
    """Hold the warm-up lock (a ``flock`` next to :func:`stamp_path`) while compiling.

    Numba writes a function's cache index without a lock between processes: two processes
    compiling specialisations of the same function at once can each save an index that lacks
    the other's entry, or number their code files alike and pair an entry with the other's
    code, which a later process then loads. So a warm-up waits for any other process's (in
    another terminal or notebook) and then mostly loads what that one compiled. A warm-up's own
    children (:data:`CHILD_ENV`) run under their parent's lock; where no lock can be created
    (a read-only installation) the warm-up runs without one."""
    from ..io.cache import build_lock

    where = stamp_path().parent
    if os.environ.get(CHILD_ENV) or (where.exists() and not os.access(where, os.W_OK)):
        yield
        return
    with build_lock(stamp_path(), timeout=COMPILE_LOCK_TIMEOUT_S):
        yield


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (s)."""
    import resource

    own, kids = (resource.getrusage(who) for who in (resource.RUSAGE_SELF,
                                                       resource.RUSAGE_CHILDREN))
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _run_here(names: Sequence[str], report: Callable[[str, float], None] | None,
              cpu: dict[str, float]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name in names:
        t0, c0 = time.perf_counter(), cpu_seconds()
        PARTS[name]()
        out[name] = time.perf_counter() - t0
        cpu[name] = cpu_seconds() - c0
        if report is not None:
            report(name, out[name])
    return out


def _run_children(names: Sequence[str], processes: int,
                  report: Callable[[str, float], None] | None,
                  cpu: dict[str, float]) -> dict[str, float]:
    import resource

    def children_cpu() -> float:  # grows by a child's usage when it is reaped (poll)
        r = resource.getrusage(resource.RUSAGE_CHILDREN)
        return r.ru_utime + r.ru_stime

    pending = list(names)
    running: dict[str, tuple[subprocess.Popen, float]] = {}
    out: dict[str, float] = {}
    failed: list[str] = []
    while pending or running:
        for name in list(pending):
            if len(running) >= processes:
                break
            if all(d in out or d not in names for d in AFTER.get(name, ())):
                pending.remove(name)
                cmd = [sys.executable, "-m", "aeroctrl.workflows.warmup", "-j", "1", name]
                running[name] = (subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                                  stderr=subprocess.PIPE, text=True,
                                                  env={**os.environ, CHILD_ENV: "1"}),
                                 time.perf_counter())
        time.sleep(0.05)
        for name, (proc, start) in list(running.items()):
            before = children_cpu()
            if proc.poll() is None:
                continue
            cpu[name] = children_cpu() - before
            del running[name]
            err = proc.stderr.read() if proc.stderr is not None else ""
            if proc.returncode != 0:
                failed.append(f"{name}: exit {proc.returncode}\n{err[-2000:]}")
                pending.clear()
                continue
            out[name] = time.perf_counter() - start
            if report is not None:
                report(name, out[name])
    if failed:
        raise RuntimeError("warm_up: part(s) failed:\n" + "\n".join(failed))
    return out


# --- is the cache complete? -----------------------------------------------------------------
def _fingerprint() -> str:
    """Hash of everything the cached kernels depend on: the sources of the package's modules
    (kernels and their Python callers, whose argument types they are compiled for) and the
    versions of Python, NumPy, Numba and llvmlite."""
    import llvmlite
    import numba

    root = Path(__file__).resolve().parents[1]  # the package
    h = hashlib.sha256()
    h.update(f"{sys.version}|{np.__version__}|{numba.__version__}|{llvmlite.__version__}"
             .encode())
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def stamp_path() -> Path:
    """Where the stamp of a complete warm-up is kept: in the kernels' cache directory, which is
    keyed on the kernel sources (:mod:`aeroctrl._kernel_cache`); where Numba's default location
    applies instead (a read-only installation), in ``NUMBA_CACHE_DIR`` when it is set, else the
    package's ``__pycache__``."""
    from .. import _kernel_cache

    keyed = _kernel_cache.cache_dir()
    if keyed is not None:
        return keyed / "aeroctrl-warm-up.json"
    import numba

    base = Path(numba.config.CACHE_DIR) if numba.config.CACHE_DIR else \
        Path(__file__).resolve().parents[1] / "__pycache__"
    return base / "aeroctrl-warm-up.json"


def _write_stamp(parts: Iterable[str] | None = None, fingerprint: str | None = None) -> None:
    """Record that ``parts`` (default all) are in the cache: added to the parts of a stamp of
    the same sources and versions, else replacing it; ``fingerprint``: that of the sources to
    record (default: as they are now)."""
    fingerprint = _fingerprint() if fingerprint is None else fingerprint
    done = set(PARTS if parts is None else parts)
    try:
        path = stamp_path()
        try:
            old = json.loads(path.read_text())
        except (OSError, ValueError):
            old = {}
        if isinstance(old, dict) and old.get("fingerprint") == fingerprint:
            done |= set(old.get("parts", PARTS))
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"fingerprint": fingerprint,
                                   "parts": [p for p in PARTS if p in done]}))
        os.replace(tmp, path)
    except OSError:  # a read-only installation: the warm-up simply runs again next time
        pass


def is_warm(parts: Iterable[str] | None = None) -> bool:
    """Whether a warm-up of ``parts`` (default all) ran with the current sources and versions
    (so that their kernels load from the cache).

    Parameters
    ----------
    parts
        Names of :data:`PARTS`.

    Returns
    -------
    bool
        ``True`` if the stamp has the current fingerprint and lists every part asked for.
    """
    try:
        stamp = json.loads(stamp_path().read_text())
        if stamp.get("fingerprint") != _fingerprint():
            return False
    except (OSError, ValueError, AttributeError):
        return False
    return set(PARTS if parts is None else parts) <= set(stamp.get("parts", PARTS))


def kernel_signatures() -> dict[str, list[str]]:
    """Every specialisation of every kernel compiled or loaded in this process.

    Returns
    -------
    dict
        ``"module.kernel"`` -> the argument types of each specialisation (strings), for the
        kernels of :data:`KERNEL_MODULES` used at least once.
    """
    from numba.core.registry import CPUDispatcher

    out: dict[str, list[str]] = {}
    for mod_name in KERNEL_MODULES:
        mod = importlib.import_module(mod_name)
        for attr, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.py_func.__module__ == mod_name \
                    and obj.signatures:
                out[f"{mod_name}.{attr}"] = [str(s) for s in obj.signatures]
    return out


class CompileMeter:
    """Wall and CPU seconds Numba spends compiling kernels inside a ``with`` block.

    Counts the outermost ``"numba:compile"`` events (a kernel's compilation includes that of
    the kernels it calls, which are nested events and counted once), which Numba broadcasts
    only on a cache miss: loading a kernel from the on-disk cache is not compilation. CPU time
    is that of the compiling thread (:func:`time.thread_time`), so that other threads' work
    does not count. Compilation in child processes (:func:`warm_up` with ``processes > 1``)
    is not seen here; its CPU time is in the children's ``rusage``.

    Attributes
    ----------
    wall_s, cpu_s
        Seconds compiling (wall clock, CPU of the compiling thread).
    kernels
        Outermost compilations (one per kernel specialisation the block triggered).
    specialisations
        Every compilation, nested ones included.
    by_kernel
        ``"module.function"`` -> number of specialisations compiled (nested included).
    """

    def __init__(self) -> None:
        import threading

        self.wall_s = 0.0
        self.cpu_s = 0.0
        self.kernels = 0
        self.specialisations = 0
        self.by_kernel: dict[str, int] = {}
        self._local = threading.local()
        self._lock = threading.Lock()
        self._context: Any = None

    def __enter__(self) -> CompileMeter:
        from numba.core import event

        meter = self

        class _Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                loc = meter._local
                if getattr(loc, "depth", 0) == 0:
                    loc.t0, loc.c0 = time.perf_counter(), time.thread_time()
                loc.depth = getattr(loc, "depth", 0) + 1

            def on_end(self, ev: Any) -> None:
                loc = meter._local
                loc.depth -= 1
                func = ev.data["dispatcher"].py_func
                name = f"{func.__module__}.{func.__qualname__}"
                with meter._lock:
                    meter.specialisations += 1
                    meter.by_kernel[name] = meter.by_kernel.get(name, 0) + 1
                    if loc.depth == 0:
                        meter.kernels += 1
                        meter.wall_s += time.perf_counter() - loc.t0
                        meter.cpu_s += time.thread_time() - loc.c0

        self._context = event.install_listener("numba:compile", _Listener())
        self._context.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        self._context.__exit__(*exc)
        self._context = None

    def summary(self) -> dict[str, Any]:
        """The measurements as a JSON-ready dict.

        Returns
        -------
        dict
            ``wall_s``, ``cpu_s`` (s), ``kernels``, ``specialisations``, ``by_kernel``.
        """
        return {"wall_s": self.wall_s, "cpu_s": self.cpu_s, "kernels": self.kernels,
                "specialisations": self.specialisations, "by_kernel": dict(self.by_kernel)}


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m aeroctrl.workflows.warmup [-j N] [part ...]``: compile, print seconds per part.

    Parameters
    ----------
    argv
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status (0).
    """
    import argparse

    ap = argparse.ArgumentParser(prog="python -m aeroctrl.workflows.warmup",
                                 description="Compile the Numba kernels of aeroctrl.")
    ap.add_argument("parts", nargs="*", metavar="part",
                    help=f"parts to compile (default all: {', '.join(PARTS)})")
    ap.add_argument("-j", "--processes", type=int, default=os.cpu_count() or 1,
                    help="parallel processes (default: the number of CPUs)")
    args = ap.parse_args(argv)
    unknown = sorted(set(args.parts) - set(PARTS))
    if unknown:
        ap.error(f"unknown part(s) {', '.join(unknown)}; allowed: {', '.join(PARTS)}")
    times = warm_up(args.parts or None, args.processes,
                    report=lambda p, s: print(f"{p}: {s:.1f} s", flush=True))
    print(f"total: {times['total']:.1f} s wall, {times['cpu']:.1f} s CPU")
    from .. import _kernel_cache

    where = _kernel_cache.cache_dir()
    print(f"kernel cache: {where}" if where is not None else
          f"kernel cache: Numba's default location ({_kernel_cache.fallback_reason()})")
    return 0


if __name__ == "__main__":  # pragma: no cover - command line
    sys.exit(main())


__all__ = ["AFTER", "KERNEL_MODULES", "CompileMeter", "PARTS", "cpu_seconds", "is_warm",
           "kernel_signatures", "stamp_path", "warm_up"]
