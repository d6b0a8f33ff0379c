"""Active body-freedom-flutter (BFF) suppression of a free-flying wing: full-order free-flying
linear model -> balanced ROM of its elevator channel -> LQR / MPC with a Kalman filter on the
measured outputs -> closed loop on the linear full-order model (eigenvalues) and on the
nonlinear free-flying plant.

The chain is the gust-load-alleviation one (:mod:`aeroctrl.workflows.gla`) with two changes a
free-flying aircraft needs: the plant's rigid-body states have no counterpart in
:class:`~aeroctrl.coupling.coordinates.LinearStateMap`, so the controllers see the plant through
a :class:`~aeroctrl.control.estimation.KalmanFilter` of the ROM from measured outputs (pitch
rate and root bending strain), not through full-state feedback;
and the design model keeps one input, the symmetric elevator, with the other surfaces held at
their reference.

Conventions: command form (the command chosen at sample ``k`` acts at ``k + 1``,
:meth:`aeroctrl.lti.DiscreteLTI.command_form`), SI outputs as deviations from the reference,
flap angles in rad.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
from scipy.linalg import lapack

from ..case.load import Case
from ..coupling.linear.build import LinearSettings
from ..lti import DiscreteLTI
from .models import FullOrder, full_order_model

MEASURED = ("pitch_rate", "root_bending_strain")
"""Measured outputs of the controllers (rad/s, strain).  Neither sees the aircraft's neutral
rigid-body modes (forward speed, flight-path angle, heading, sideslip, bank: eigenvalues at
``z = 1`` without gravity and trim), which the heave velocity and the pitch attitude would:
with these two outputs the neutral modes are unobservable, :func:`drop_hidden` removes them
exactly, and the controllers leave them marginal (not regulated)."""
ELEVATOR = "outer"
"""The control input: the symmetric outer trailing-edge surfaces of the swept flying wing."""


def bff_settings() -> LinearSettings:
    """Linear settings of the design model: 4 modes, no gust input, the flap rate differenced
    as the nonlinear plant's (so that the model and the plant share the flap's timing)."""
    return LinearSettings(n_modes=4, gust=False, flap_rate="difference")


def full_model(case: Case, *, cache: bool = True) -> FullOrder:
    """The full-order free-flying physical model of the case at its speed (cached,
    :func:`aeroctrl.workflows.models.full_order_model`).

    Parameters
    ----------
    case
        A free-flying case (``beam.boundary = "free_flying"``) with a symmetric surface named
        :data:`ELEVATOR`.
    cache
        Load from / save to the model cache.
    """
    return full_order_model(case, bff_settings(), cache=cache)


def channel_model(full: FullOrder, inputs: Sequence[str], outputs: Sequence[str]
                  ) -> DiscreteLTI:
    """A selection of the full model's inputs and outputs, explicit and dense, in command form
    (the full model's time unit; ``time_step_seconds`` is the sample time).

    Parameters
    ----------
    full
        A full-order model (:func:`full_model`).
    inputs
        Input names kept, in this order.
    outputs
        Output names kept, in this order.

    Returns
    -------
    DiscreteLTI
        ``(n, n)`` explicit model, ``len(inputs)`` inputs, ``len(outputs)`` outputs.
    """
    m = full.model
    for key, names, allowed in (("inputs", inputs, m.input_names),
                                ("outputs", outputs, m.output_names)):
        bad = [n for n in names if n not in allowed]
        if bad:
            raise ValueError(f"{key} = {bad[0]!r}: allowed values are "
                             + ", ".join(repr(n) for n in allowed))
    iu = [m.input_names.index(i) for i in inputs]
    io = [m.output_names.index(o) for o in outputs]
    b = m.B.toarray() if hasattr(m.B, "toarray") else np.asarray(m.B)
    c = m.C.toarray() if hasattr(m.C, "toarray") else np.asarray(m.C)
    d = m.D.toarray() if hasattr(m.D, "toarray") else np.asarray(m.D)
    sub = DiscreteLTI(A=m.A, B=b[:, iu], C=c[io], D=d[io][:, iu], dt=m.dt, E=m.E,
                      inputs_at_next_step=m.inputs_at_next_step, scaling=m.scaling,
                      input_names=tuple(inputs), output_names=tuple(outputs))
    return sub.command_form().explicit()


def design_model(full: FullOrder, outputs: Sequence[str] = MEASURED,
                 elevator: str = ELEVATOR) -> DiscreteLTI:
    """The elevator -> measured outputs channel of the full model (:func:`channel_model`).

    Parameters
    ----------
    full
        :func:`full_model`.
    outputs
        Output names kept (default :data:`MEASURED`).
    elevator
        Name of the input kept.

    Returns
    -------
    DiscreteLTI
        ``(n, n)`` explicit model, one input, ``len(outputs)`` outputs.
    """
    if elevator not in full.model.input_names:
        raise ValueError(f"elevator = {elevator!r}: allowed values are "
                         + ", ".join(repr(n) for n in full.model.input_names))
    return channel_model(full, (elevator,), outputs)


@dataclass
class Hidden:
    """The part of a model's unit-circle and unstable spectrum that :func:`drop_hidden`
    removed, and the kept model.

    Attributes
    ----------
    model
        The kept model: explicit, ``n - k`` states ``x_k = Q_2^T x``.
    Q2
        ``(n, n - k)`` orthonormal restriction of the full state to the kept one.
    removed
        ``(k,)`` the removed eigenvalues ``z`` (of the ordered Schur form).
    residue
        The residue measures of the removed eigenvalues (:func:`drop_hidden`; of the
        eigendecomposition, which near the unit circle may count a few more or fewer than the
        Schur form selects by ``|z| >= 1 - margin``).
    """

    model: DiscreteLTI
    Q2: np.ndarray
    removed: np.ndarray
    residue: np.ndarray


def drop_hidden(model: DiscreteLTI, margin: float = 1e-8, tol: float = 1e-8,
                weak: tuple[float, float] | None = None) -> Hidden:
    """Remove the unit-circle and unstable eigenvalues (``|z| >= 1 - margin``) that the inputs
    do not reach or the outputs do not see, keeping the transfer function.

    Each eigenvalue's residue measure is ``rho = c o`` with ``c = |w^H B| / ||B||`` (left
    eigenvector ``w`` scaled so that ``w^H v = 1`` for the unit right eigenvector ``v``) and ``o
    = max_j |C_j v| / ||C_j||``; those with ``rho < tol`` are removed: an ordered real Schur form
    puts them first, a Sylvester equation decouples them from the rest, and the kept model is
    the rest, ``(T_22, Q_2^T B, C (Q_1 X + Q_2), D)``.  Without this the balanced reduction
    (:func:`aeroctrl.rom.reduce`) keeps every such pole exactly -- for the free-flying wing
    about 100 undamped beam modes near Nyquist on the unit circle, the neutral rigid-body
    modes and an antisymmetric flutter root that a symmetric elevator does not reach -- and an
    LQR cannot be designed on uncontrollable unstable states.

    Parameters
    ----------
    model
        Explicit model (e.g. :func:`design_model`).
    margin
        Poles with ``|z| >= 1 - margin`` are candidates (the ROM's definition of unstable).
    tol
        Residue below which a candidate is removed.
    weak
        ``(above_hz, weak_tol)``: candidates at or above ``above_hz`` (continuous-time
        frequency, Hz, with the model's ``time_step_seconds``) are removed below the larger
        residue ``weak_tol`` -- weakly coupled modes, not hidden ones (e.g. the undamped beam
        modes near Nyquist): the kept model's transfer function then differs by their
        residues; ``None``: every candidate with ``tol``.

    Returns
    -------
    Hidden
    """
    from dataclasses import replace

    a, b, c = (np.asarray(model.A, float), np.asarray(model.B, float),
               np.asarray(model.C, float))
    z, wl, vr = sla.eig(a, left=True, right=True)
    cand = np.nonzero(np.abs(z) >= 1.0 - margin)[0]
    v = vr[:, cand] / np.linalg.norm(vr[:, cand], axis=0)
    w = wl[:, cand]
    w = w / np.einsum("ij,ij->j", w.conj(), v).conj()
    ctr = np.linalg.norm(w.conj().T @ b, axis=1) / max(float(np.linalg.norm(b)), 1e-300)
    rows = np.maximum(np.linalg.norm(c, axis=1), 1e-300)
    obs = np.abs(c @ v / rows[:, None]).max(axis=0)
    rho = ctr * obs
    tols = np.full(cand.size, float(tol))
    if weak is not None:
        above_hz, weak_tol = float(weak[0]), float(weak[1])
        dt = float(model.time_step_seconds)
        f = np.abs(np.angle(z[cand])) / (2 * np.pi * dt)
        tols[f >= above_hz] = max(weak_tol, float(tol))
    gone = rho < tols
    keep_z = z[cand[~gone]]
    if not np.any(gone):
        return Hidden(model, np.eye(a.shape[0]), z[:0], rho[:0])

    def first(re: float, im: float = 0.0) -> bool:
        lam = complex(re, im)
        near = keep_z.size and np.min(np.abs(keep_z - lam)) < 1e-6 * max(1.0, abs(lam))
        return bool(abs(lam) >= 1.0 - margin and not near)

    t, q, k = sla.schur(a, output="real", sort=first)
    t11, t12, t22 = t[:k, :k], t[:k, k:], t[k:, k:]
    # T11 X - X T22 = -T12 on the quasi-triangular blocks (LAPACK trsyl): no second Schur
    # decomposition of T22 (solve_sylvester's; 55 s of 210 at 2359 states)
    x, scale, info = lapack.dtrsyl(t11, t22, -t12, isgn=-1)
    if info < 0:
        raise ValueError(f"drop_hidden: decoupling Sylvester equation failed (trsyl info = "
                         f"{info})")
    x = x / scale
    q1, q2 = q[:, :k], q[:, k:]
    kept = replace(model, A=t22, B=q2.T @ b, C=c @ (q1 @ x + q2), D=np.asarray(model.D, float),
                   E=None)
    return Hidden(kept, q2, sla.eigvals(t11), rho[gone])


def continuous_roots(a: np.ndarray, dt: float) -> np.ndarray:
    """Continuous-time equivalents ``s = log(z) / dt`` (1/s) of the eigenvalues of ``a``
    (zero eigenvalues, the model's algebraic states, dropped).

    Parameters
    ----------
    a
        ``(n, n)`` discrete-time state matrix.
    dt
        Sample time (s).
    """
    z = sla.eigvals(a)
    z = z[np.abs(z) > 1e-12]
    return np.log(z.astype(complex)) / dt


def bff_root(s: np.ndarray, band_hz: tuple[float, float] = (3.0, 12.0)) -> complex:
    """The least damped root of the upper half plane in ``band_hz`` (the BFF root of the swept
    flying wing: first symmetric bending coupled with the short period, 5-7 Hz at 4 x 8
    panels).

    Parameters
    ----------
    s
        Continuous-time roots (1/s).
    band_hz
        Frequency band (Hz).
    """
    f = s.imag / (2 * np.pi)
    sel = np.nonzero((f > band_hz[0]) & (f < band_hz[1]))[0]
    if sel.size == 0:
        raise ValueError(f"band_hz = {band_hz}: no root in the band")
    return complex(s[sel[np.argmax(s[sel].real)]])


@dataclass
class Compensator:
    """An observer-based controller of the ROM: gain ``K`` (``u = -K x_hat``) and the
    current-estimate Kalman gain ``L`` (:class:`~aeroctrl.control.estimation.KalmanFilter`).

    Attributes
    ----------
    rom
        The ROM (explicit, command form).
    K
        ``(m, r)`` state-feedback gain (``m`` the controlled inputs: 1 for the elevator).
    L
        ``(r, p)`` Kalman gain.
    """

    rom: DiscreteLTI
    K: np.ndarray
    L: np.ndarray


def closed_loop_matrix(plant: DiscreteLTI, comp: Compensator) -> np.ndarray:
    """State matrix of the unsaturated loop of ``plant`` (explicit, command form, no
    feedthrough) with the compensator: states ``[x[k]; x_hat[k-1]]``, ``x_hat[k] = M x_hat[k-1]
    + L C x[k]`` with ``M = (I - L C_r)(A_r - B_r K) + L D_r K`` (the filter's prediction
    includes the ROM's feedthrough of the previous command) and ``u[k] = -K x_hat[k]``.

    Parameters
    ----------
    plant
        Explicit model with the ROM's inputs and outputs (e.g. :func:`design_model`).
    comp
        The compensator.

    Returns
    -------
    np.ndarray
        ``(n + r, n + r)``.
    """
    a, b, c = (np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C))
    if np.abs(np.asarray(plant.D)).max(initial=0.0) > 0.0:
        raise ValueError("closed_loop_matrix: the plant model has feedthrough; pass its "
                         "command form")
    ar, br, cr, dr = (np.asarray(comp.rom.A), np.asarray(comp.rom.B), np.asarray(comp.rom.C),
                      np.asarray(comp.rom.D))
    k, lg = comp.K, comp.L
    # the filter predicts y with the ROM's feedthrough of the previous command, -D_r K x_hat
    m = (np.eye(ar.shape[0]) - lg @ cr) @ (ar - br @ k) + lg @ dr @ k
    return np.block([[a - b @ k @ lg @ c, -b @ k @ m], [lg @ c, m]])


@dataclass
class FlightRun:
    """One run of the nonlinear free-flying plant.

    Attributes
    ----------
    label
        Name of the run.
    t
        ``(N + 1,)`` sample times (s).
    y
        ``(N + 1, p)`` plant outputs (deviations from the reference) in ``names`` order.
    names
        Output names.
    flap
        ``(N + 1,)`` the first input's deflection (the elevator) at each sample (rad).
    solve_s
        ``(N,)`` seconds per controller step (empty for an open loop).
    failure
        ``None``, or the plant's error message if a step failed (the histories then end at the
        last completed sample).
    flaps
        ``(N + 1, m)`` the deflections of all ``inputs`` (rad); ``None``: ``flap`` only.
    inputs
        Names of the columns of ``flaps``.
    """

    label: str
    t: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    flap: np.ndarray
    solve_s: np.ndarray
    failure: str | None = None
    flaps: np.ndarray | None = None
    inputs: tuple[str, ...] = (ELEVATOR,)

    def output(self, name: str) -> np.ndarray:
        """``(N + 1,)`` history of one output.

        Parameters
        ----------
        name
            One of :attr:`names` (:func:`plant_outputs`).
        """
        return self.y[:, self.names.index(name)]


def plant_outputs() -> tuple[str, ...]:
    """Outputs of the plant runs: :data:`MEASURED`, then the body velocities, the attitude,
    the tip deflection and the roll rate (for the neutral modes, the antisymmetric motion and
    the figures)."""
    return MEASURED + ("body_velocity_x", "body_velocity_z", "attitude_y", "attitude_x",
                       "attitude_z", "tip_displacement_z", "roll_rate")


def fly(case: Case, steps: int, controller: Any = None, pulse: tuple[float, int] = (0.0, 0),
        label: str = "open loop", newmark_damping: float = 0.0, *,
        inputs: Sequence[str] = (ELEVATOR,), measured: Sequence[str] = MEASURED,
        pulse_input: str | None = None) -> FlightRun:
    """Fly the nonlinear free-flying plant from its reference: a surface pulse of ``pulse =
    (amplitude rad, samples)`` and then, from the end of the pulse, the controller's commands
    (zero without one).

    Parameters
    ----------
    case
        The case (the same as the controller's design model).
    steps
        Number of samples.
    controller
        A law whose ``step`` takes the ``measured`` outputs and returns the ``inputs``'
        commands (a :class:`~aeroctrl.control.law.ControlLaw` with an estimator, or a
        :class:`~aeroctrl.workflows.free_flight_rate.IncrementalLaw`), or ``None``.
    pulse
        Pulse: amplitude (rad) and length (samples).
    label
        Name of the run.
    newmark_damping
        The beam's Newmark damping (0: the plant's default).
    inputs
        The case's control surfaces the controller commands, in its order (default the
        elevator alone).
    measured
        Plant outputs the controller measures, in its order (default :data:`MEASURED`).
    pulse_input
        Surface of the pulse (default the first of ``inputs``); the law is told the pulse
        (``hold``) on that input, zero on the others.

    Returns
    -------
    FlightRun
        Cut at the last completed sample if a plant step fails to converge (a diverging
        run), with the error in ``failure``.
    """
    from ..coupling import NonlinearPlant, PlantSettings
    from ..errors import ConvergenceError

    names = plant_outputs() + tuple(o for o in measured if o not in plant_outputs())
    plant = NonlinearPlant.from_case(case, PlantSettings(outputs=names,
                                                         newmark_damping=newmark_damping))
    surfaces = [cs.name for s in case.surfaces for cs in s.control_surfaces]
    inputs = tuple(inputs)
    pulse_on = inputs[0] if pulse_input is None else pulse_input
    for key, vals in (("inputs", inputs), ("pulse_input", (pulse_on,))):
        bad = [v for v in vals if v not in surfaces]
        if bad:
            raise ValueError(f"{key} = {bad[0]!r}: allowed values are "
                             + ", ".join(repr(n) for n in surfaces))
    ic = [surfaces.index(x) for x in inputs]
    ip = surfaces.index(pulse_on)
    nu = len(surfaces)
    y = np.zeros((steps + 1, len(names)))
    flaps = np.zeros((steps + 1, len(ic)))
    y[0] = plant.output()
    iy = [names.index(o) for o in measured]
    amp, n_pulse = float(pulse[0]), int(pulse[1])
    held = np.array([amp if i == ip else 0.0 for i in ic])
    solve = []
    if controller is not None:
        controller.reset()

    def run(n: int, failure: str | None = None) -> FlightRun:
        return FlightRun(label, np.arange(n) * plant.dt, y[:n], names, flaps[:n, 0].copy(),
                         np.array(solve), failure, flaps[:n].copy(), inputs)

    for k in range(steps):
        u = np.zeros(nu)
        if k < n_pulse:
            u[ip] = amp
        elif controller is not None:
            if k == n_pulse and n_pulse > 0:
                controller.hold(held)  # the pulse was applied outside the law
            t0 = time.perf_counter()
            u[ic] = np.asarray(controller.step(y[k, iy]), float)
            solve.append(time.perf_counter() - t0)
        try:
            y[k + 1] = plant.step(u)
        except ConvergenceError as exc:
            return run(k + 1, str(exc).split(" (history")[0])
        flaps[k + 1] = plant.state.flaps[ic] - plant.reference.flaps[ic]
    return run(steps + 1)


def growth_rate(t: np.ndarray, x: np.ndarray, t_start: float) -> float:
    """Exponential growth rate (1/s) of an oscillation: least-squares slope of ``log`` of its
    local peaks of ``|x|`` after ``t_start`` (at least three peaks).

    Parameters
    ----------
    t, x
        ``(N,)`` times (s) and signal.
    t_start
        Ignore peaks before this time (s): the transient of the disturbance.
    """
    a = np.abs(x)
    pk = np.nonzero((a[1:-1] > a[:-2]) & (a[1:-1] >= a[2:]) & (t[1:-1] >= t_start))[0] + 1
    if pk.size < 3:
        raise ValueError(f"growth_rate: {pk.size} peaks after t = {t_start} s; need 3")
    return float(np.polyfit(t[pk], np.log(a[pk]), 1)[0])


def window_amplitudes(t: np.ndarray, x: np.ndarray, freqs_hz: Sequence[float],
                      window: float, start: float = 0.1) -> np.ndarray:
    """Amplitude of the first of ``freqs_hz`` in ``x`` in consecutive windows: a least-squares
    fit of ``cos`` and ``sin`` at every one of ``freqs_hz`` plus a quadratic trend (a rigid-body
    drift) in each window.

    Fitting the nearby roots too matters: a window of length ``T`` resolves frequencies about
    ``1 / T`` apart, and a root that it does not separate from the one measured leaks into its
    amplitude, biasing the growth of :func:`window_growth` (the swept flying wing's 35.26 Hz
    antisymmetric root measured alone in 0.4 s windows grows at +1.000 1/s in the linear
    model's own response, eigenvalue +0.684: the 38.14 Hz root, 2.9 Hz away, -1.88 1/s, has
    5.6 times its residue; ``studies/sfw_small_signal_anti.py``).

    Parameters
    ----------
    t, x
        ``(N,)`` times (s) and signal.
    freqs_hz
        Frequencies (Hz) fitted together; the amplitude returned is the first one's.
    window
        Window length (s).
    start
        Start of the first window (s).

    Returns
    -------
    numpy.ndarray
        ``(n_windows, 2)`` rows ``[window centre (s), amplitude (units of x)]``; ``(0, 2)`` when
        no full window fits between ``start`` and ``t[-1]``.

    Raises
    ------
    ValueError
        ``window`` not a finite number > 0, no frequency, ``t`` and ``x`` not of one length,
        or a window with fewer samples than the ``2 len(freqs_hz) + 3`` fitted columns or
        whose columns are not independent (a frequency at 0 or the Nyquist frequency, two
        equal): its fit would not be a least-squares one.
    """
    window = float(window)
    if not (np.isfinite(window) and window > 0.0):
        raise ValueError(f"window_amplitudes: window = {window!r}: allowed values are finite "
                         "numbers > 0 (s)")
    freqs = [float(f) for f in freqs_hz]
    if not freqs:
        raise ValueError("window_amplitudes: freqs_hz is empty: allowed values are one or more "
                         "frequencies (Hz)")
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    if t.ndim != 1 or x.shape != t.shape or t.size == 0:
        raise ValueError(f"window_amplitudes: t {t.shape} and x {x.shape}: allowed are two "
                         "(N,) arrays, N >= 1")
    n_cols = 2 * len(freqs) + 3
    out, t0 = [], float(start)
    while t0 + window <= t[-1] + 1e-9:
        m = (t >= t0) & (t < t0 + window)
        tt = t[m] - t0
        cols = [f(2 * np.pi * fz * tt) for fz in freqs for f in (np.cos, np.sin)]
        a = np.column_stack(cols + [np.ones_like(tt), tt, tt ** 2])
        if tt.size < n_cols:
            raise ValueError(f"window_amplitudes: the window at t = {t0:.6g} s holds {tt.size} "
                             f"samples: allowed are windows of at least {n_cols} "
                             f"(2 x {len(freqs)} frequencies + 3 trend columns)")
        c, _, rank, _ = np.linalg.lstsq(a, x[m], rcond=None)
        if rank < n_cols:
            raise ValueError(f"window_amplitudes: the {n_cols} columns fitted in the window at "
                             f"t = {t0:.6g} s have rank {rank}: allowed are distinct "
                             "frequencies strictly between 0 and the Nyquist frequency")
        out.append([t0 + window / 2, float(np.hypot(c[0], c[1]))])
        t0 += window
    return np.array(out, dtype=float).reshape(-1, 2)


def window_growth(amplitudes: np.ndarray, t_start: float = 0.5) -> float | None:
    """Least-squares slope (1/s) of the log of the window amplitudes centred after
    ``t_start``; ``None`` with fewer than three.

    Parameters
    ----------
    amplitudes
        ``(n, 2)`` rows ``[window centre (s), amplitude]`` (:func:`window_amplitudes`).
    t_start
        Windows centred at or before this time (s) are left out: the disturbance's transient.

    Raises
    ------
    ValueError
        ``amplitudes`` not of shape ``(n, 2)``, or an amplitude used that is not a finite
        number > 0 (its log is not).
    """
    amplitudes = np.asarray(amplitudes, dtype=float)
    if amplitudes.ndim != 2 or amplitudes.shape[1] != 2:
        raise ValueError(f"window_growth: amplitudes of shape {amplitudes.shape}: allowed shape "
                         "is (n, 2), rows [window centre (s), amplitude]")
    k = amplitudes[:, 0] > t_start
    if k.sum() < 3:
        return None
    amp = amplitudes[k, 1]
    bad = ~(np.isfinite(amp) & (amp > 0.0))
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"window_growth: amplitude {float(amp[i])!r} in the window centred at "
                         f"t = {amplitudes[k, 0][i]:.6g} s: allowed values are finite numbers > 0")
    return float(np.polyfit(amplitudes[k, 0], np.log(amp), 1)[0])


Q_SCALE = 0.1
"""Pitch-rate scale of the weights and the balancing (rad/s)."""
STRAIN_SCALE = 1e-4
"""Root-bending-strain scale of the weights and the balancing."""


@dataclass
class Design:
    """The ROM and the two controllers of :meth:`of`.

    Attributes
    ----------
    rom
        Balanced residualised ROM (explicit, command form).
    hsv
        Hankel singular values of the output-scaled stable part.
    rom_unstable
        Number of unstable poles the ROM keeps exactly.
    lqr, mpc
        :class:`~aeroctrl.control.lqr.LQR` and :class:`~aeroctrl.control.mpc.MPC` (``fast``
        backend), each with its own :class:`~aeroctrl.control.estimation.KalmanFilter`;
        ``step`` takes the measured outputs.
    compensator
        The LQR's gain with the Kalman gain (:func:`closed_loop_matrix`; the unconstrained MPC
        with the DARE terminal weight has the same gain).
    weights
        JSON-ready weights and noise covariances.
    """

    rom: DiscreteLTI
    hsv: np.ndarray
    rom_unstable: int
    lqr: Any
    mpc: Any
    compensator: Compensator
    weights: dict[str, Any]

    @classmethod
    def of(cls, model: DiscreteLTI, order: int, flap_max: float, horizon: int = 20,
           r_weight: float = 1.0, limit: float | None = None) -> Design:
        """Reduce ``model`` (:func:`drop_hidden`'s) and design on the ROM.

        Weights: ``Qy = diag(1/Q_SCALE^2, 1/STRAIN_SCALE^2)`` on the two outputs, ``Q = 1e-6
        I`` on the ROM states, ``R = r_weight / flap_max^2``.  Kalman filter: process noise
        ``flap_max^2 B B^T + 1e-6 I`` (the elevator's authority), measurement noise the output
        scales squared.

        Parameters
        ----------
        model
            Explicit command-form model with the elevator input and :data:`MEASURED` outputs.
        order
            ROM order (unstable poles included).
        flap_max
            Elevator limit (rad), both laws.
        horizon
            MPC horizon (steps).
        r_weight
            Input-weight factor.
        limit
            Elevator bound of both laws (rad); default ``flap_max`` (the weights keep
            ``flap_max``).
        """
        from ..rom import reduce

        rom, _, hsv = reduce(model, order, "residualise", algorithm="dense",
                             output_scale=[Q_SCALE, STRAIN_SCALE])
        return cls.on(rom, np.asarray(hsv), flap_max, horizon, r_weight, limit)

    @classmethod
    def on(cls, rom: DiscreteLTI, hsv: np.ndarray, flap_max: float, horizon: int = 20,
           r_weight: float = 1.0, limit: float | None = None) -> Design:
        """The two laws on a given ROM (the weights and filter of :meth:`of`).

        Parameters
        ----------
        rom
            The ROM (explicit, command form, elevator input, :data:`MEASURED` outputs).
        hsv
            Its Hankel singular values (kept for the record).
        flap_max, horizon, r_weight, limit
            As :meth:`of`.
        """
        from ..control import LQR, MPC
        from ..control.estimation import KalmanFilter

        z = sla.eigvals(np.asarray(rom.A))
        b = np.asarray(rom.B)
        qn = flap_max ** 2 * (b @ b.T) + 1e-6 * np.eye(rom.n_states)
        rn = np.diag([Q_SCALE ** 2, STRAIN_SCALE ** 2])
        qy = np.diag([1.0 / Q_SCALE ** 2, 1.0 / STRAIN_SCALE ** 2])
        r = r_weight / flap_max ** 2
        lim = flap_max if limit is None else float(limit)
        lqr = LQR(rom, Q=1e-6, Qy=qy, R=r, u_max=lim,
                  estimator=KalmanFilter(rom, qn, rn))
        mpc = MPC(rom, Q=1e-6, Qy=qy, R=r, H=horizon, u_max=lim, backend="fast",
                  estimator=KalmanFilter(rom, qn, rn))
        comp = Compensator(rom, lqr.K, lqr.estimator.gain)
        weights = {"Qy_diag": np.diag(qy).tolist(), "Q": 1e-6, "R": r,
                   "flap_max_rad": flap_max, "limit_rad": lim,
                   "kalman_process": "flap_max^2 B B^T + 1e-6 I",
                   "kalman_measurement_diag": np.diag(rn).tolist(), "mpc_horizon": horizon,
                   "r_weight": r_weight}
        return cls(rom, np.asarray(hsv), int(np.sum(np.abs(z) >= 1.0 - 1e-8)), lqr, mpc, comp,
                   weights)

    def with_limit(self, limit: float) -> Design:
        """The same ROM, weights and filter with the elevator bounded at ``limit`` (rad).

        Parameters
        ----------
        limit
            Elevator bound of both laws (rad, > 0).
        """
        if not limit > 0:
            raise ValueError(f"limit = {limit!r}: must be a positive angle (rad)")
        w = self.weights
        return Design.on(self.rom, self.hsv, w["flap_max_rad"], w["mpc_horizon"],
                         w["r_weight"], limit)
