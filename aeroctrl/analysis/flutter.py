"""Flutter and divergence: speed sweeps of linear aeroelastic models.

At each free-stream speed ``V`` (at the case's density) the continuous-time eigenvalues
``lambda = ln(z)/dt`` of the coupled pencil (thesis eqs 4.20, 5.8;
:mod:`aeroctrl.analysis.pencils`) are followed mode by mode from the in-vacuo ``i omega_j``
(density continuation at the first speed, then continuation in speed with adaptive steps:
:mod:`aeroctrl.analysis.tracking`). On each tracked branch:

* **crossings** (:mod:`aeroctrl.analysis.crossings`): the damping is classified with a neutral
  band of damping ratio ``1e-6``; a branch neutral everywhere is *undamped* (reported, never
  flutter); a change from stable to unstable is *flutter* (or *divergence* at zero frequency),
  refined by Illinois regula falsi to ``1e-5`` of the speed;
* **humps**: where a branch's damping ratio has a local minimum between grid points whose
  parabola through the three points comes closer to zero than half the sampled value, the
  minimum is searched (up to three extra solves) so that a crossing between grid points is not
  missed;
* the branches' **root loci** keep every point solved (requested, inserted by the step control,
  refinement iterations).

On the modal route, a mirrored wing's problem is solved as its symmetric and antisymmetric
halves (:mod:`aeroctrl.analysis.symmetry`), and modes the aerodynamics do not couple (e.g. the
edgewise modes at zero incidence) are reported as undamped without being tracked.

**Divergence** (:mod:`aeroctrl.analysis.divergence`): the exact divergence dynamic pressure of
the model from its modal static equation, cross-checked by the real eigenvalue nearest zero of
the coupled pencil changing sign at ``V_D``; ``divergence_speed`` is reported when it lies in
the swept range.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import scipy.sparse as sp

from ..coupling.linear.coupled import couple_modal
from ..coupling.linear.modal_aero import ModalAerodynamics, ModalBasis
from ..lti import DiscreteLTI
from .crossings import (
    DAMPING_TOLERANCE,
    SPEED_TOLERANCE,
    ZERO_FREQUENCY,
    Crossing,
    brackets,
    damping_state,
    illinois,
    interpolate,
)
from .divergence import divergence_pressure, real_root_near_zero, steady_modal_forces
from .pencils import (
    METHODS,
    EigenSet,
    LTIPencil,
    ModalPencil,
    Pencil,
    blas_threads,
    continuous,
    eig_dense,
    eigs_near,
    mac,
)
from .symmetry import degenerate_order, inert_modes, select_modes, symmetric_split
from .tracking import (
    CONTINUATION,
    Counter,
    Track,
    TrackingOptions,
    march,
    start_modes,
    track_modes,
)

__all__ = [
    "CONTINUATION", "METHODS", "Branch", "Crossing", "EigenSet", "FlutterResult", "LTIPencil",
    "ModalPencil", "Pencil", "Track", "TrackingOptions", "blas_threads", "continuous",
    "eig_dense", "eigs_near", "first_crossing", "flutter_sweep", "mac", "modal_flutter",
    "parse_speeds", "start_modes", "track_modes",
]

HUMP_SOLVES = 3
"""Extra solves spent on each damping minimum between grid points."""
HUMP_BULGE = 0.5
"""A damping minimum is searched when its parabola comes closer to zero than this fraction of
the sampled minimum."""


@dataclass(frozen=True)
class Branch:
    """One tracked structural mode through the sweep.

    Attributes
    ----------
    mode
        Mode index (0-based) in the model's basis.
    frequency_hz
        In-vacuo frequency (Hz).
    speeds
        ``(np,)`` every speed solved on this branch (m/s), increasing.
    eigenvalues
        ``(np,)`` its eigenvalues there (rad/s).
    uncertain
        ``(np,)`` points accepted at the smallest step without passing the tracking tests.
    classification
        ``"stable"``, ``"flutter"``, ``"divergence"``, ``"unstable"`` (at the first speed) or
        ``"undamped"`` (neutral at every speed: never flutter).
    crossings
        Its damping crossings.
    parity
        ``+1`` symmetric, ``-1`` antisymmetric (mirrored wing), ``0`` aerodynamically
        uncoupled, ``None`` not classified.
    """

    mode: int
    frequency_hz: float
    speeds: np.ndarray
    eigenvalues: np.ndarray
    uncertain: np.ndarray
    classification: str
    crossings: tuple[Crossing, ...] = ()
    parity: int | None = None

    @property
    def damping_ratios(self) -> np.ndarray:
        """``-Re lambda / |lambda|`` at each point (positive: stable)."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)

    def as_dict(self) -> dict:
        sym = {1: "symmetric", -1: "antisymmetric", 0: "uncoupled"}.get(self.parity)
        return {"mode": self.mode + 1, "in_vacuo_frequency_hz": self.frequency_hz,
                "symmetry": sym, "classification": self.classification,
                "speeds": self.speeds.tolist(),
                "real_part_per_s": self.eigenvalues.real.tolist(),
                "frequency_hz": (self.eigenvalues.imag / (2 * np.pi)).tolist(),
                "damping_ratio": self.damping_ratios.tolist(),
                "uncertain": [float(v) for v in self.speeds[self.uncertain]],
                "crossings": [c.as_dict() for c in self.crossings]}


@dataclass(frozen=True)
class FlutterResult:
    """A speed sweep, its branches, flutter and divergence points.

    Attributes
    ----------
    speeds
        ``(ns,)`` the requested free-stream speeds (m/s).
    eigenvalues
        ``(ns, nm)`` tracked continuous-time eigenvalues (rad/s) at ``speeds``, one column per
        structural mode (upper half-plane member of each pair).
    flutter_speed, flutter_frequency_hz
        Lowest flutter crossing (m/s, Hz), or ``None``.
    flutter_mode
        Index of the mode that crosses (0-based), or ``None``.
    interpolated_speed, interpolated_frequency_hz
        That crossing by linear interpolation between its bracketing points.
    refined
        Whether the crossings were refined.
    unstable_at_start
        Whether a (damped) branch is unstable at the first speed.
    density
        Density of the sweep (kg/m^3).
    method
        ``"sparse"`` or ``"dense"``.
    spectra
        Every eigenvalue at each requested speed (dense sweeps only), for root-locus plots.
    branches
        Every mode's :class:`Branch` (its root locus and crossings).
    divergence
        The divergence analysis (``dynamic_pressure`` (Pa, any speed), ``speed`` (m/s),
        ``in_range``, the sweep's cross-check), or ``None`` if not computed.
    solves
        Eigen-solves made (shift-and-invert solves or dense decompositions).
    options
        Tracking options and tolerances (JSON-ready).
    symmetry
        ``"split"`` when solved as symmetric and antisymmetric halves, else ``"none"``.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    flutter_speed: float | None
    flutter_frequency_hz: float | None
    flutter_mode: int | None
    interpolated_speed: float | None
    interpolated_frequency_hz: float | None
    refined: bool
    unstable_at_start: bool
    density: float
    method: str
    spectra: tuple[np.ndarray, ...] = field(default=(), repr=False)
    branches: tuple[Branch, ...] = field(default=(), repr=False)
    divergence: dict | None = None
    solves: int = 0
    options: dict = field(default_factory=dict)
    symmetry: str = "none"

    @property
    def frequencies_hz(self) -> np.ndarray:
        """``(ns, nm)`` ``Im lambda / 2 pi`` (Hz)."""
        return self.eigenvalues.imag / (2.0 * np.pi)

    @property
    def damping_ratios(self) -> np.ndarray:
        """``(ns, nm)`` ``-Re lambda / |lambda|`` (positive: stable)."""
        return -self.eigenvalues.real / np.maximum(np.abs(self.eigenvalues), 1e-300)

    @property
    def damped(self) -> np.ndarray:
        """``(nm,)`` modes that are not undamped (the ones that count for the critical
        damping)."""
        if not self.branches:
            return np.ones(self.eigenvalues.shape[1], bool)
        return np.array([b.classification != "undamped" for b in self.branches])

    @property
    def critical_damping(self) -> np.ndarray:
        """``(ns,)`` damping ratio of the least-damped tracked mode at each speed (undamped
        modes excluded)."""
        z = self.damping_ratios[:, self.damped]
        return z.min(axis=1) if z.size else np.zeros(self.speeds.size)

    @property
    def critical_mode(self) -> np.ndarray:
        """``(ns,)`` index of the least-damped tracked mode at each speed (undamped modes
        excluded)."""
        idx = np.flatnonzero(self.damped)
        if idx.size == 0:
            return np.zeros(self.speeds.size, int)
        return idx[self.damping_ratios[:, idx].argmin(axis=1)]

    @property
    def crossings(self) -> list[Crossing]:
        """Every crossing of every branch, by speed."""
        return sorted((c for b in self.branches for c in b.crossings), key=lambda c: c.speed)

    @property
    def divergence_speed(self) -> float | None:
        """Divergence speed in the swept range (m/s), else ``None``."""
        d = self.divergence
        return d["speed"] if d and d.get("in_range") else None

    @property
    def divergence_dynamic_pressure(self) -> float | None:
        """Divergence dynamic pressure in the swept range (Pa), else ``None``."""
        d = self.divergence
        return d["dynamic_pressure"] if d and d.get("in_range") else None

    def summary(self) -> dict:
        """JSON-ready results (SI): the keys of ``aeroctrl flutter --json``."""
        undamped = [b.mode + 1 for b in self.branches if b.classification == "undamped"]
        return {
            "flutter_speed": self.flutter_speed,
            "flutter_frequency_hz": self.flutter_frequency_hz,
            "flutter_mode": None if self.flutter_mode is None else self.flutter_mode + 1,
            "interpolated_flutter_speed": self.interpolated_speed,
            "interpolated_flutter_frequency_hz": self.interpolated_frequency_hz,
            "refined": self.refined,
            "unstable_at_start": self.unstable_at_start,
            "divergence_speed": self.divergence_speed,
            "divergence_dynamic_pressure": self.divergence_dynamic_pressure,
            "divergence": self.divergence,
            "speeds": self.speeds.tolist(),
            "critical_damping": self.critical_damping.tolist(),
            "critical_mode": (self.critical_mode + 1).tolist(),
            "undamped_modes": undamped,
            "crossings": [c.as_dict() for c in self.crossings],
            "density": self.density,
            "method": self.method,
            "symmetry": self.symmetry,
            "solves": self.solves,
            "inserted_speeds": int(sum(b.speeds.size for b in self.branches)
                                   - self.speeds.size * len(self.branches)),
            "tolerances": self.options,
            "modes": [{"mode": j + 1, "frequency_hz": self.frequencies_hz[:, j].tolist(),
                       "real_part_per_s": self.eigenvalues[:, j].real.tolist(),
                       "damping_ratio": self.damping_ratios[:, j].tolist()}
                      for j in range(self.eigenvalues.shape[1])],
            "branches": [b.as_dict() for b in self.branches],
        }


# --- one branch: refinement of crossings and damping minima ------------------------------------
class _Branch:
    """The points of one mode while it is refined: sorted ``(x, single-mode track, uncertain)``."""

    def __init__(self, j: int, scale: float, entries: list[tuple[float, Track, bool]]) -> None:
        self.j = j
        self.scale = scale
        self.entries = entries

    @property
    def xs(self) -> np.ndarray:
        return np.array([e[0] for e in self.entries])

    @property
    def values(self) -> np.ndarray:
        return np.array([e[1].values[0] for e in self.entries])

    def insert(self, x: float, track: Track, uncertain: bool) -> None:
        xs = self.xs
        i = int(np.searchsorted(xs, x))
        if i < xs.size and xs[i] == x:
            return
        self.entries.insert(i, (x, track, uncertain))


def _evaluate(br: _Branch, x: float, pencil_at: Callable[[float], Pencil], method: str,
              opts: TrackingOptions, counter: Counter,
              obstacles: Callable[[float], np.ndarray] | None) -> complex:
    """The branch at ``x`` (between two of its points), continued from the point below with
    the chord of the neighbours as the prediction; the points are kept."""
    xs = br.xs
    i = int(np.searchsorted(xs, x)) - 1
    lo, hi = br.entries[i], br.entries[min(i + 1, len(xs) - 1)]
    hist = [(hi[0], hi[1].values), (lo[0], lo[1].values)] if hi[0] > lo[0] else None
    pts, _ = march(pencil_at, [x], lo[1], lo[0], np.array([br.scale]), method, opts, counter,
                   history=hist, obstacles=obstacles)
    for p in pts:
        br.insert(p.x, p.track, bool(p.uncertain[0]))
    return complex(pts[-1].track.values[0])


def _humps(br: _Branch, evaluate: Callable[[float], complex], tol: float) -> None:
    """Search the damping minima between grid points that could hide a crossing: at a local
    minimum of the damping ratio over three stable points whose parabola's vertex lies between
    them and comes closer to zero than ``HUMP_BULGE`` times the sampled minimum, solve at the
    vertex, refit, and repeat (at most ``HUMP_SOLVES`` solves); a crossing found is bracketed by
    the new points."""
    checked: set[float] = set()
    while True:
        xs, vals = br.xs, br.values
        s = damping_state(vals, br.scale, tol)
        zeta = -vals.real / np.maximum(np.abs(vals), 1e-300)
        found = None
        for i in range(1, xs.size - 1):
            if xs[i] in checked or not (s[i - 1] == s[i] == s[i + 1] == -1):
                continue
            if not (zeta[i] <= zeta[i - 1] and zeta[i] <= zeta[i + 1]):
                continue
            xv, zv = _vertex(xs[i - 1:i + 2], zeta[i - 1:i + 2])
            if xv is not None and zv < HUMP_BULGE * zeta[i]:
                found = (float(xs[i]), xv)
                break
        if found is None:
            return
        checked.add(found[0])
        xv = found[1]
        for _ in range(HUMP_SOLVES):
            before = set(br.xs.tolist())
            lam = evaluate(xv)
            checked |= set(br.xs.tolist()) - before
            if damping_state(np.array([lam]), br.scale, tol)[0] != -1:
                break
            xs, vals = br.xs, br.values
            kk = int(np.argmin(np.abs(xs - xv)))
            if kk == 0 or kk == xs.size - 1:
                break
            zeta = -vals.real / np.maximum(np.abs(vals), 1e-300)
            xn, _ = _vertex(xs[kk - 1:kk + 2], zeta[kk - 1:kk + 2])
            if xn is None or abs(xn - xs[kk]) <= 1e-6 * abs(xn):
                break
            xv = xn


def _vertex(x3: np.ndarray, z3: np.ndarray) -> tuple[float | None, float]:
    """Vertex of the parabola through three points, if it is a minimum between them."""
    c2, c1, c0 = np.polyfit(x3, z3, 2)
    if c2 <= 0:
        return None, 0.0
    xv = -c1 / (2 * c2)
    if not x3[0] < xv < x3[2]:
        return None, 0.0
    return float(xv), float(c0 - c1 * c1 / (4 * c2))


def _crossings(br: _Branch, evaluate: Callable[[float], complex], refine: bool, tol: float
               ) -> list[Crossing]:
    out = []
    snapshot = list(br.entries)
    vals = np.array([e[1].values[0] for e in snapshot])
    for lo, hi, direction in brackets(vals, br.scale, tol):
        xa, la = snapshot[lo][0], complex(vals[lo])
        xb, lb = snapshot[hi][0], complex(vals[hi])
        xi, li = interpolate(xa, la, xb, lb)
        x, lam, bracket, it, residual = xi, li, (xa, xb), 0, None
        if refine:
            x, lam, bracket, it = illinois(lambda x_, *_: evaluate(x_), xa, la, xb, lb,
                                           SPEED_TOLERANCE * max(abs(xi), 1e-12))
            residual = lam.real
        static = abs(lam.imag) <= ZERO_FREQUENCY * br.scale
        kind = ("divergence" if static else "flutter") if direction > 0 else "restabilisation"
        out.append(Crossing(br.j, kind, float(x), float(lam.imag / (2 * np.pi)), bracket,
                            float(xi), float(li.imag / (2 * np.pi)), refine, it, residual))
    return out


def _classify(values: np.ndarray, scale: float, crossings: list[Crossing], tol: float) -> str:
    s = damping_state(values, scale, tol)
    if np.all(s == 0):
        return "undamped"
    kinds = {c.kind for c in crossings}
    if "flutter" in kinds:
        return "flutter"
    if "divergence" in kinds:
        return "divergence"
    return "unstable" if s[0] == 1 else "stable"


# --- sweeps ---------------------------------------------------------------------------------------
def flutter_sweep(pencil_at: Callable[[float, float], Pencil], speeds: Sequence[float],
                  density: float, initial: np.ndarray, method: str = "sparse",
                  refine: bool = True, k: int = 1, progress: bool = False,
                  options: TrackingOptions | None = None, humps: bool = True,
                  damping_tolerance: float = DAMPING_TOLERANCE,
                  modes: Sequence[int] | None = None) -> FlutterResult:
    """Sweep, track, and find every damping crossing (see the module docstring).

    Parameters
    ----------
    pencil_at
        The coupled model at ``(speed (m/s), density (kg/m^3))``.
    speeds
        At least two increasing positive speeds (m/s).
    density
        kg/m^3.
    initial
        ``(nm,)`` in-vacuo eigenvalues ``i omega_j`` (rad/s) of the modes to track.
    method
        ``"sparse"`` (shift-and-invert; large models) or ``"dense"`` (small models, checks).
    refine
        Refine every crossing by Illinois regula falsi to ``1e-5`` of the speed (else linear
        interpolation between its bracketing points).
    k
        Eigenvalues per mode in a shift-and-invert solve (default 1, the one nearest the
        prediction, with an Arnoldi space of ``2 k + 6`` vectors; on the Goland wing
        20 x 40 x 200 it converges in 9 matrix-vector products).
    progress
        Show a tqdm bar.
    options
        Step acceptance of the tracking (:class:`~aeroctrl.analysis.tracking.TrackingOptions`;
        its ``k`` is replaced by ``k``).
    humps
        Search damping minima between grid points (module docstring).
    damping_tolerance
        Neutral band in damping ratio (:data:`~aeroctrl.analysis.crossings.DAMPING_TOLERANCE`).
    modes
        Mode indices (0-based) of the branches in the caller's numbering (default
        ``0..nm-1``).
    """
    sp_ = np.asarray(speeds, float)
    if sp_.size < 2 or np.any(np.diff(sp_) <= 0) or sp_[0] <= 0:
        raise ValueError(f"speeds {sp_.tolist()}: need at least two increasing positive speeds")
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: allowed values are {', '.join(METHODS)}")
    base = options or TrackingOptions()
    opts = TrackingOptions(**{**base.as_dict(), "k": int(k)})
    initial = np.asarray(initial, complex)
    nm = initial.size
    ids = list(range(nm)) if modes is None else [int(m) for m in modes]
    scales = np.abs(initial)
    counter = Counter()
    with blas_threads(1):
        points, spectra = track_modes(pencil_at, sp_, density, initial, method, opts,
                                      progress, counter)
        target = [p for p in points if p.target]
        lam = np.array([p.track.values for p in target])
        pts_x = np.array([p.x for p in points])
        pts_v = np.array([p.track.values for p in points])

        def pencil_v(v: float) -> Pencil:
            return pencil_at(v, density)

        branches = []
        first: Crossing | None = None
        for j in range(nm):
            br = _Branch(j, float(scales[j]), [(p.x, p.track.mode(j), bool(p.uncertain[j]))
                                               for p in points])
            others = [i for i in range(nm) if i != j]

            def obstacles(x: float, others=others) -> np.ndarray:
                return np.array([np.interp(x, pts_x, pts_v[:, i].real)
                                 + 1j * np.interp(x, pts_x, pts_v[:, i].imag) for i in others])

            def evaluate(x: float, br=br, obstacles=obstacles if others else None) -> complex:
                return _evaluate(br, x, pencil_v, method, opts, counter, obstacles)

            if humps:
                _humps(br, evaluate, damping_tolerance)
            cr = _crossings(br, evaluate, refine, damping_tolerance)
            cr = [Crossing(ids[j], c.kind, c.speed, c.frequency_hz, c.bracket,
                           c.interpolated_speed, c.interpolated_frequency_hz, c.refined,
                           c.iterations, c.residual) for c in cr]
            vals = br.values
            cls = _classify(vals, br.scale, cr, damping_tolerance)
            branches.append(Branch(ids[j], float(scales[j] / (2 * np.pi)), br.xs, vals,
                                   np.array([e[2] for e in br.entries]), cls, tuple(cr)))
            for c in cr:
                if c.kind == "flutter" and (first is None or c.speed < first.speed):
                    first = c
    unstable = any(damping_state(b.eigenvalues[:1], scales[j], damping_tolerance)[0] == 1
                   for j, b in enumerate(branches) if b.classification != "undamped")
    info = {"damping_ratio": damping_tolerance, "speed_relative": SPEED_TOLERANCE,
            "zero_frequency": ZERO_FREQUENCY, **opts.as_dict()}
    return FlutterResult(
        sp_, lam, None if first is None else first.speed,
        None if first is None else first.frequency_hz, None if first is None else first.mode,
        None if first is None else first.interpolated_speed,
        None if first is None else first.interpolated_frequency_hz,
        bool(refine and first is not None), bool(unstable), float(density), method,
        tuple(spectra), tuple(branches), None, counter.solves, info)


def first_crossing(speeds: np.ndarray, eigenvalues: np.ndarray,
                   tol: float = DAMPING_TOLERANCE
                   ) -> tuple[int | None, int | None, float | None, float | None]:
    """First flutter crossing over all tracked modes, by linear interpolation between the
    bracketing speeds (the neutral band and zero-frequency rule of
    :mod:`aeroctrl.analysis.crossings`; each mode's scale is ``|lambda|`` at the first speed).

    Parameters
    ----------
    speeds
        ``(ns,)`` increasing speeds (m/s).
    eigenvalues
        ``(ns, nm)`` tracked continuous-time eigenvalues (rad/s).
    tol
        Neutral band in damping ratio.

    Returns
    -------
    bracket, mode, speed, frequency_hz
        Index of the last stable speed below the crossing, the mode, and the interpolated
        speed (m/s) and frequency (Hz); ``None`` if no mode crosses.
    """
    best: tuple = (None, None, None, None)
    for j in range(eigenvalues.shape[1]):
        scale = float(abs(eigenvalues[0, j]))
        for lo, hi, direction in brackets(eigenvalues[:, j], scale, tol):
            v, lam = interpolate(speeds[lo], eigenvalues[lo, j], speeds[hi], eigenvalues[hi, j])
            if direction > 0 and abs(lam.imag) > ZERO_FREQUENCY * scale:
                if best[2] is None or v < best[2]:
                    best = (lo, j, float(v), float(lam.imag / (2 * np.pi)))
                break
    return best


# --- the modal route ------------------------------------------------------------------------------
def _lti_subset(core: DiscreteLTI, basis: ModalBasis, idx: np.ndarray
                ) -> tuple[DiscreteLTI, ModalBasis]:
    nm = basis.n_modes
    cols = np.concatenate([idx, nm + idx])
    b, c, d = (sp.csr_matrix(m) for m in (core.B, core.C, core.D))
    sub = DiscreteLTI(A=core.A, B=b[:, cols], C=c[idx], D=d[idx][:, cols], dt=core.dt,
                      E=core.E, inputs_at_next_step=core.inputs_at_next_step,
                      scaling=core.scaling,
                      input_names=tuple(core.input_names[i] for i in cols)
                      if core.input_names else (),
                      output_names=tuple(core.output_names[i] for i in idx)
                      if core.output_names else ())
    return sub, ModalBasis(basis.frequencies_hz[idx], basis.shapes[:, idx],
                           basis.outputs[:, idx], basis.output_names)


def _pencils(aero: ModalAerodynamics | DiscreteLTI, basis: ModalBasis | None, scheme: str
             ) -> tuple[Callable[[float, float], Pencil], int, ModalBasis]:
    if isinstance(aero, ModalAerodynamics):
        def at(v: float, r: float) -> Pencil:
            return ModalPencil(aero, v, r, scheme)
        return at, aero.n_aero_states + 2 * aero.n_modes, aero.basis
    nm = basis.n_modes
    obs = sp.hstack([sp.csr_matrix((2 * nm, aero.n_states)), sp.identity(2 * nm)],
                    format="csr")

    def at_lti(v: float, r: float) -> Pencil:
        return LTIPencil(couple_modal(aero, basis, v, r, scheme), obs)
    return at_lti, aero.n_states + 2 * nm, basis


def _lti_core(aero: DiscreteLTI, nm: int) -> DiscreteLTI:
    """Only the modal inputs: flaps and gusts are held at zero in a stability analysis."""
    return DiscreteLTI(A=aero.A, B=sp.csr_matrix(aero.B)[:, :2 * nm], C=aero.C,
                       D=sp.csr_matrix(aero.D)[:, :2 * nm], dt=aero.dt, E=aero.E,
                       inputs_at_next_step=aero.inputs_at_next_step, scaling=aero.scaling,
                       input_names=tuple(aero.input_names[:2 * nm]) if aero.input_names
                       else (), output_names=aero.output_names)


def _divergence(aero: ModalAerodynamics | DiscreteLTI, basis: ModalBasis, inert: np.ndarray,
                speeds: np.ndarray, rho: float, method: str, scheme: str,
                counter: Counter) -> dict:
    """The static divergence point and its check in the coupled pencil."""
    nm = basis.n_modes
    h0 = steady_modal_forces(aero, nm)
    sd = divergence_pressure(h0, basis, aero.scaling.chord, np.flatnonzero(~inert))
    vd = sd.speed(rho)
    out = {"dynamic_pressure": sd.dynamic_pressure, "speed": vd,
           "in_range": bool(vd is not None and speeds[0] <= vd <= speeds[-1]),
           "method": "modal static equation Omega^2 q = 2 q_dyn c^2 H0 q",
           "mode_shape": None if sd.mode_shape is None else sd.mode_shape.tolist(),
           "sweep_check": None}
    if not out["in_range"]:
        return out
    pencil_at, _, _ = _pencils(aero, basis, scheme)
    roots = {}

    def root(v: float) -> complex:
        counter.solves += 1
        r = real_root_near_zero(pencil_at(v, rho), method)
        roots[v] = r
        return complex(np.nan) if r is None else r

    for width in (1e-3, 1e-2, 5e-2):
        va, vb = vd * (1 - width), vd * (1 + width)
        la, lb = root(va), root(vb)
        if np.isfinite(la.real) and np.isfinite(lb.real) and la.real < 0 < lb.real:
            x, lam, bracket, it = illinois(lambda x_, *_: root(x_), va, la, vb, lb,
                                           SPEED_TOLERANCE * vd)
            out["sweep_check"] = {
                "speed": x, "relative_difference": x / vd - 1.0, "bracket": list(bracket),
                "iterations": it, "real_root_below_per_s": la.real,
                "real_root_above_per_s": lb.real,
                "rule": "real eigenvalue nearest lambda = 0 changes sign"}
            break
    else:
        out["sweep_check"] = {"speed": None, "roots": {f"{v:.6g}": None if r is None
                                                        else r.real for v, r in roots.items()},
                              "rule": "no sign change of a real root near lambda = 0 found"}
    return out


def modal_flutter(aero: ModalAerodynamics | DiscreteLTI, speeds: Sequence[float],
                  density: float | None = None, basis: ModalBasis | None = None,
                  method: str = "auto", refine: bool = True, k: int = 1,
                  scheme: str = "zoh", progress: bool = False, symmetry: bool = True,
                  divergence: bool = True, options: TrackingOptions | None = None,
                  humps: bool = True) -> FlutterResult:
    """Flutter and divergence sweep of route (a): modal aerodynamics + modal beam at ``density``.

    Parameters
    ----------
    aero
        The full-order :class:`~aeroctrl.coupling.linear.modal_aero.ModalAerodynamics` (unloaded
        reference; one model for every speed; structured shift-and-invert solves), or any
        nondimensional aerodynamic :class:`~aeroctrl.lti.DiscreteLTI` with inputs
        ``[q'; q]`` (+ flaps, gusts, ignored here) and outputs ``Q`` -- e.g. a balanced ROM of
        ``ma.lti()`` (thesis table 6.1) -- coupled by
        :func:`~aeroctrl.coupling.linear.coupled.couple_modal`.
    speeds
        Increasing speeds (m/s).
    density
        kg/m^3 (default that of ``aero``).
    basis
        The modes (required with a :class:`~aeroctrl.lti.DiscreteLTI`; default ``aero.basis``).
    method
        ``"sparse"``, ``"dense"`` or ``"auto"`` (dense below 600 states).
    refine, k, progress, options, humps
        As :func:`flutter_sweep`.
    scheme
        Structural integration (:func:`~aeroctrl.coupling.linear.coupled.modal_structure`).
    symmetry
        Solve a mirrored wing as its symmetric and antisymmetric halves
        (:func:`~aeroctrl.analysis.symmetry.symmetric_split`; modal aerodynamics only). Either
        way, modes of equal frequency are numbered machine-independently
        (:func:`~aeroctrl.analysis.symmetry.degenerate_order`).
    divergence
        Compute the divergence point and its check (:mod:`aeroctrl.analysis.divergence`).
    """
    rho = aero.scaling.density if density is None else float(density)
    sp_ = np.asarray(speeds, float)
    if isinstance(aero, ModalAerodynamics):
        basis = aero.basis
        model: ModalAerodynamics | DiscreteLTI = aero
        n = aero.n_aero_states + 2 * aero.n_modes
    else:
        if basis is None:
            raise ValueError("modal_flutter: an aerodynamic DiscreteLTI needs its ModalBasis")
        model = _lti_core(aero, basis.n_modes)
        n = aero.n_states + 2 * basis.n_modes
    if method == "auto":
        method = "dense" if n < 600 else "sparse"
    nm = basis.n_modes
    parity: np.ndarray | None = None
    split = symmetric_split(model) if symmetry and isinstance(model, ModalAerodynamics) else None
    if split is not None:
        model, basis, parity = split.model, split.model.basis, split.parity
        inert = parity == 0
        groups = [np.flatnonzero(parity == 1), np.flatnonzero(parity == -1)]
    else:
        inert = inert_modes(model, nm)
        groups = [np.flatnonzero(~inert)]
    groups = [g for g in groups if g.size]
    omega = 2.0 * np.pi * basis.frequencies_hz
    results = []
    for idx in groups:
        if isinstance(model, ModalAerodynamics):
            sub, sub_basis = select_modes(model, idx), None
        else:
            sub, sub_basis = _lti_subset(model, basis, idx)
        pencil_at, _, _ = _pencils(sub, sub_basis, scheme)
        results.append((idx, flutter_sweep(pencil_at, sp_, rho, 1j * omega[idx], method,
                                           refine, k, progress, options, humps,
                                           modes=idx)))
    counter = Counter(sum(r.solves for _, r in results))
    div = (_divergence(model, basis, inert, sp_, rho, method, scheme, counter)
           if divergence else None)
    return _merge(results, sp_, nm, omega, inert, parity, rho, method, refine, div,
                  counter.solves, "split" if split is not None else "none")


def _merge(results: list[tuple[np.ndarray, FlutterResult]], speeds: np.ndarray, nm: int,
           omega: np.ndarray, inert: np.ndarray, parity: np.ndarray | None, rho: float,
           method: str, refine: bool, divergence: dict | None, solves: int,
           symmetry: str) -> FlutterResult:
    """One result over every mode from the sweeps of groups of modes (halves, without the
    inert modes)."""
    lam = np.empty((speeds.size, nm), complex)
    branches: list[Branch | None] = [None] * nm
    spectra: list[np.ndarray] = []
    options: dict = {}
    for idx, r in results:
        lam[:, idx] = r.eigenvalues
        for b in r.branches:
            branches[b.mode] = Branch(b.mode, b.frequency_hz, b.speeds, b.eigenvalues,
                                      b.uncertain, b.classification, b.crossings,
                                      None if parity is None else int(parity[b.mode]))
        if r.spectra and not spectra:
            spectra = list(r.spectra)
        elif r.spectra:  # the halves' spectra together (their aerodynamic roots repeat)
            spectra = [np.concatenate([a, b]) for a, b in zip(spectra, r.spectra, strict=True)]
        options = r.options
    for j in np.flatnonzero(inert):
        lam[:, j] = 1j * omega[j]
        branches[j] = Branch(int(j), float(omega[j] / (2 * np.pi)), speeds.copy(),
                             np.full(speeds.size, 1j * omega[j]),
                             np.zeros(speeds.size, bool), "undamped", (), 0)
    perm = degenerate_order(omega, lam[0], inert | np.array([b is None for b in branches]),
                            parity)
    lam, branches = lam[:, perm], [None if branches[p] is None else replace(
        branches[p], mode=j, frequency_hz=float(omega[j] / (2 * np.pi)),
        crossings=tuple(replace(c, mode=j) for c in branches[p].crossings))
        for j, p in enumerate(perm)]
    crossings = [c for b in branches if b is not None for c in b.crossings]
    flutter = [c for c in crossings if c.kind == "flutter"]
    first = min(flutter, key=lambda c: c.speed) if flutter else None
    unstable = any(r.unstable_at_start for _, r in results)
    return FlutterResult(
        speeds, lam, None if first is None else first.speed,
        None if first is None else first.frequency_hz, None if first is None else first.mode,
        None if first is None else first.interpolated_speed,
        None if first is None else first.interpolated_frequency_hz,
        bool(refine and first is not None), unstable, rho, method, tuple(spectra),
        tuple(b for b in branches if b is not None), divergence, solves,
        {**options, "inert_coupling": 1e-12}, symmetry)


def parse_speeds(text: str) -> np.ndarray:
    """``"A:B:S"`` (m/s) -> ``A, A+S, ..., B`` (``B`` included when it is on the grid), or a
    comma-separated list ``"80,90,100"``.

    Parameters
    ----------
    text
        The ``--speeds`` argument.

    Returns
    -------
    numpy.ndarray
        At least two increasing positive speeds (m/s).

    Raises
    ------
    ValueError
        With a one-line message naming the bad value.
    """
    t = text.strip()
    try:
        if ":" in t:
            parts = [float(p) for p in t.split(":")]
            if len(parts) != 3 or not all(np.isfinite(parts)):
                raise ValueError
            a, b, s = parts
            if not (a > 0 and b > a and s > 0):
                raise ValueError
            count = np.floor((b - a) / s + 1e-9) + 1
            if count > MAX_SPEEDS:
                raise ValueError(f"--speeds {text!r}: {count:.3g} speeds; at most {MAX_SPEEDS} "
                                 "(raise the step S)")
            return a + s * np.arange(int(count))
        vals = np.array([float(p) for p in t.split(",")])
    except ValueError as exc:
        if str(exc).startswith("--speeds"):
            raise
        raise ValueError(f"--speeds {text!r}: expected A:B:S with 0 < A < B and S > 0 (m/s), "
                         "e.g. 80:180:5, or a comma-separated list of increasing speeds") from None
    if not np.all(np.isfinite(vals)):
        raise ValueError(f"--speeds {text!r}: speeds must be finite numbers (m/s)")
    if vals.size > MAX_SPEEDS:
        raise ValueError(f"--speeds {text!r}: {vals.size} speeds; at most {MAX_SPEEDS}")
    if vals.size < 2 or np.any(np.diff(vals) <= 0) or vals[0] <= 0:
        raise ValueError(f"--speeds {text!r}: need at least two increasing positive speeds")
    return vals


MAX_SPEEDS = 10_000
"""Most speeds of a sweep :func:`parse_speeds` accepts."""
