"""Gust-load alleviation of a free-flying wing about its level-flight trim: the full-order
linear model about the trim (gravity, thrust, wake-vertex states) -> its symmetric flaps and
gust -> [pitch rate, root bending strain, load factor, pitch attitude] channel -> the hidden
unit-circle modes removed (:func:`~aeroctrl.workflows.free_flight.drop_hidden`) -> a balanced
residualised ROM that keeps the rigid-body poles near the unit circle (the phugoid) exactly ->
LQR and MPC through a Kalman filter that knows the measured gust (the MPC also previews it) ->
closed loops on the linear full-order model and on the nonlinear free-flying plant started at
the trim.

The case is the swept flying wing (``models/swept_flying_wing.toml``) with gravity, its inner
trailing-edge pair ganged symmetrically (:data:`GLA_OVERRIDES`: the case ganges it as an
aileron) so that both pairs are symmetric controls, and the trim's elevator the outer pair
alone (the trim of the case file: the inner pair stays at zero in the trim).

Objective (:meth:`GlaDesign.of`): small root bending while the load factor ``n_z`` and the
pitch attitude stay near the trim, the weighted outputs scaled by :data:`SCALES`, the flap
deviations from the trim bounded by ``flap_max`` on both laws.

Conventions: command form (the command chosen at sample ``k`` acts at ``k + 1``), so the design
model's gust input over the step from ``k`` is the gust ``w/V`` at the reference line at sample
``k + 1``; outputs are SI deviations from the trim; flap angles in rad.
"""

from __future__ import annotations

import time
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg as sla

from ..case.load import Case
from ..coupling.linear.build import LinearSettings
from ..lti import DiscreteLTI
from .free_flight import channel_model
from .models import FullOrder, full_order_model

CONTROLS = ("inner", "outer")
"""The control inputs: the inner and outer trailing-edge pairs, both deflected symmetrically
(flap deviations from the trim, rad)."""
GUST = "gust w/V"
"""The disturbance input of the linear model: ``w/V`` at the gust reference line."""
OUTPUTS = ("pitch_rate", "root_bending_strain", "load_factor_z", "attitude_y")
"""Measured and weighted outputs of the design model (rad/s, strain, -, rad)."""
PLANT_OUTPUTS = ("pitch_rate", "root_bending_strain", "load_factor", "attitude_y",
                 "body_velocity_x", "body_velocity_z", "tip_displacement_z")
"""Outputs of the nonlinear runs: the plant's names of :data:`OUTPUTS` (``load_factor`` is the
linear model's ``load_factor_z``) in their order, then the body velocities and the tip."""
SCALES = {"pitch_rate": 0.1, "root_bending_strain": 1e-3, "load_factor_z": 0.1,
          "attitude_y": 0.01}
"""Output scales (their units) of the balancing, the Kalman filter's measurement noise and the
cost: the order of the open-loop peaks of a ``w/V = 1e-2`` gust of 10 m at 30 m/s."""
COST = {"pitch_rate": 0.0, "root_bending_strain": 1.0, "load_factor_z": 1.0, "attitude_y": 1.0}
"""Output weights of the cost as multiples of ``1 / scale^2``: root bending, load factor and
pitch attitude; the pitch rate is measured, not weighted."""
GUST_SCALE = 1e-2
"""Gust ``w/V`` scale of the balancing and of the Kalman filter's process noise."""
RIGID_MARGIN = 1e-4
"""Poles with ``|z| >= 1 - RIGID_MARGIN`` are kept exactly by the ROM: at ``dt`` = 9.6 ms those
with ``Re s > -0.0104`` 1/s -- the phugoid (Re s = -0.0053 1/s at 30 m/s, ``|z| = 1 -
4.9e-5``) and what is left on the unit circle after :func:`design_reduction_input`."""
HIDDEN_MARGIN = 1e-3
"""Candidates of :func:`~aeroctrl.workflows.free_flight.drop_hidden` (``|z| >= 1 -
HIDDEN_MARGIN``, ``Re s > -0.10`` 1/s): the hidden ones (residue below 1e-8: the lateral
rigid-body modes -- the unstable spiral, the neutral heading -- that symmetric inputs do not
reach) are removed exactly."""
WEAK = (30.0, 1e-5)
"""``(above_hz, residue)``: the candidates at or above 30 Hz with a residue below 1e-5 (undamped
beam modes near the 52 Hz Nyquist frequency, weakly reached and seen) are removed too (not
exactly: the design model's transfer function loses their residues; the full-order loops keep
them).  On the unit circle to round-off, they would make the ROM keep some 50 poles exactly and
the Riccati equations ill-conditioned."""
GLA_OVERRIDES = {"flight.gravity": True, "surfaces.0.control_surfaces.0.ganging": "symmetric",
                 "trim.elevator": ["outer"]}
"""Case overrides of the GLA design: gravity (the trimmed reference), the inner pair ganged
symmetrically, the outer pair the trim's elevator."""


def gla_case(velocity: float = 30.0, panels: tuple[int, int] = (4, 8), wake: float = 6.0,
             source: str | Path | None = None) -> Case:
    """The swept flying wing with :data:`GLA_OVERRIDES` at a speed and lattice size.

    Parameters
    ----------
    velocity
        Flight speed (m/s).
    panels
        Chordwise and spanwise panels per side.
    wake
        Wake length (chords).
    source
        The case file (default ``models/swept_flying_wing.toml`` of the source tree).
    """
    from ..case import load_case
    from ..io import SOURCE_ROOT

    if len(tuple(panels)) != 2:
        raise ValueError(f"gla_case: panels = {panels!r}; allowed: (chordwise, spanwise) "
                         "panels per side")
    path = Path(source) if source is not None else (
        SOURCE_ROOT / "models" / "swept_flying_wing.toml")
    raw = tomllib.loads(path.read_text())
    over = {"flight.velocity": float(velocity), "aero.chordwise_panels": int(panels[0]),
            "aero.spanwise_panels": int(panels[1]), "aero.wake_chords": float(wake),
            **GLA_OVERRIDES}
    return load_case(raw, over)


def gla_settings() -> LinearSettings:
    """Linear settings of the design model: about the trim, 4 elastic modes, with the gust
    input, the flap rate differenced as the nonlinear plant's."""
    return LinearSettings(n_modes=4, reference="trim", gust=True, flap_rate="difference")


def full_model(case: Case, *, cache: bool = True) -> FullOrder:
    """The full-order free-flying model about the trim (:func:`gla_settings`; cached,
    :func:`aeroctrl.workflows.models.full_order_model`).

    Parameters
    ----------
    case
        :func:`gla_case`.
    cache
        Load from / save to the model cache.
    """
    return full_order_model(case, gla_settings(), cache=cache)


def design_model(full: FullOrder) -> DiscreteLTI:
    """The [:data:`CONTROLS`, gust] -> :data:`OUTPUTS` channel of the full model, explicit,
    dense, command form (:func:`~aeroctrl.workflows.free_flight.channel_model`).

    Parameters
    ----------
    full
        :func:`full_model`.
    """
    return channel_model(full, CONTROLS + (GUST,), OUTPUTS)


def design_reduction_input(model: DiscreteLTI) -> Any:
    """The design model without its hidden and weak unit-circle modes
    (:func:`~aeroctrl.workflows.free_flight.drop_hidden` with :data:`HIDDEN_MARGIN`, residue
    1e-8 and :data:`WEAK`).

    Parameters
    ----------
    model
        :func:`design_model`.

    Returns
    -------
    aeroctrl.workflows.free_flight.Hidden
    """
    from .free_flight import drop_hidden

    return drop_hidden(model, margin=HIDDEN_MARGIN, tol=1e-8, weak=WEAK)


def closed_loop_roots(model: DiscreteLTI, hidden: Any, design: GlaDesign
                      ) -> dict[str, np.ndarray]:
    """Continuous-time roots (1/s) of the unsaturated LQR loop on a full model
    (:func:`~aeroctrl.workflows.free_flight.closed_loop_matrix`), split into those of the
    removed poles (equal to a removed open-loop pole to 1e-6 relative: the flaps do not move
    them) and the rest.

    Parameters
    ----------
    model
        :func:`design_model`.
    hidden
        :func:`design_reduction_input` of it.
    design
        The design.

    Returns
    -------
    dict
        ``"removed"`` and ``"rest"``: ``(k,)`` complex roots (zero eigenvalues dropped).
    """
    from .free_flight import closed_loop_matrix, continuous_roots

    dt = model.time_step_seconds
    s = continuous_roots(closed_loop_matrix(controls_only(model), design.compensator()), dt)
    z = np.asarray(hidden.removed)
    r = np.log(z[np.abs(z) > 1e-12].astype(complex)) / dt
    same = np.array([r.size > 0 and np.min(np.abs(r - x)) < 1e-6 * max(abs(x), 1.0)
                     for x in s], bool)
    return {"removed": s[same], "rest": s[~same]}


def design_poles(hidden: Any) -> np.ndarray:
    """The eigenvalues ``z`` of the design model read off the Schur forms that
    :func:`design_reduction_input` computed: its removed poles and the diagonal blocks of the
    kept model's quasi-triangular ``A`` -- no further ``O(n^3)`` eigenvalue computation of the
    full model (two of them, some 45 s each at 2359 states on the loaded 2-core machine).

    Parameters
    ----------
    hidden
        :func:`design_reduction_input` of :func:`design_model`.

    Returns
    -------
    np.ndarray
        ``(n,)`` complex: the removed poles, then the kept ones in their Schur order.  The
        well-conditioned ones equal ``scipy.linalg.eigvals`` of the design model's ``A`` to
        round-off (``|z| >= 0.5``: 1.1e-9 at 2 chords, the rigid-body poles 1.3e-13); the
        wake's ill-conditioned cluster near ``z = 0`` (a nearly nilpotent convection chain)
        differs between the two by up to 0.02 at 2 chords -- any two eigen-solvers' images of
        it do (``studies/benchmarks/sfw_gla_design_stages.py``).
    """
    from ..rom.dense import _schur_eigenvalues

    a = np.asarray(hidden.model.A, float)
    if hidden.removed.size == 0 or np.any(np.tril(a, -2)) or np.any(
            (np.diagonal(a, -1)[:-1] != 0) & (np.diagonal(a, -1)[1:] != 0)):
        # nothing removed: drop_hidden returns the model itself, not its Schur form
        kept = sla.eigvals(a)
    else:
        kept = _schur_eigenvalues(a)
    return np.concatenate([np.asarray(hidden.removed, complex), kept])


def rigid_poles(a: np.ndarray | None, dt: float, margin: float = RIGID_MARGIN,
                below_hz: float = 1.0, *, poles: np.ndarray | None = None) -> np.ndarray:
    """The eigenvalues ``z`` of ``a`` with ``|z| >= 1 - margin`` and a continuous-time
    frequency below ``below_hz``: the rigid-body poles the ROM keeps exactly.

    Parameters
    ----------
    a
        ``(n, n)`` state matrix; ``None`` with ``poles``.
    dt
        Sample time (s).
    margin
        As :data:`RIGID_MARGIN`.
    below_hz
        Frequency bound (Hz): the beam modes near the unit circle are above it.
    poles
        ``(n,)`` the eigenvalues of ``a`` if already known (e.g. :func:`design_poles`), in
        place of computing them.

    Returns
    -------
    np.ndarray
        ``(k,)`` complex, sorted by imaginary part.
    """
    if poles is None and a is None:
        raise ValueError("rigid_poles: give the state matrix a or its eigenvalues poles")
    z = np.asarray(poles, complex) if poles is not None else sla.eigvals(np.asarray(a, float))
    z = z[(np.abs(z) >= 1.0 - margin)]
    s = np.log(z.astype(complex)) / dt
    z = z[np.abs(s.imag) < 2 * np.pi * below_hz]
    return z[np.argsort(z.imag)]


@dataclass
class GlaDesign:
    """The ROM and the two laws of :meth:`of`.

    Attributes
    ----------
    rom
        Balanced residualised ROM (explicit, command form; inputs :data:`CONTROLS` and the
        gust, outputs :data:`OUTPUTS`).
    hsv
        Hankel singular values of the scaled stable part.
    rom_kept
        Number of poles the ROM keeps exactly (``|z| >= 1 - RIGID_MARGIN``).
    lqr, mpc
        :class:`~aeroctrl.control.lqr.LQR` and :class:`~aeroctrl.control.mpc.MPC` (``fast``,
        gust preview), each with its own Kalman filter on :data:`OUTPUTS` that is given the
        measured gust; ``step`` takes the measured outputs and ``preview`` the gust ahead.
    weights
        JSON-ready weights, scales and noise covariances.
    """

    rom: DiscreteLTI
    hsv: np.ndarray
    rom_kept: int
    lqr: Any
    mpc: Any
    weights: dict[str, Any]

    @classmethod
    def of(cls, model: DiscreteLTI, order: int, flap_max: float, horizon: int = 20,
           r_weight: float = 1.0, limit: float | None = None,
           rate_max: float | None = None) -> GlaDesign:
        """Reduce ``model`` (explicit, command form, :func:`design_model`'s inputs and outputs,
        e.g. :func:`design_reduction_input`'s) and design on the ROM (:meth:`on`).

        Balancing: inputs scaled by ``flap_max`` (flaps) and :data:`GUST_SCALE`, outputs by
        :data:`SCALES`; poles with ``|z| >= 1 - RIGID_MARGIN`` kept exactly.

        Parameters
        ----------
        model
            The design model.
        order
            ROM order (the exactly kept poles included).
        flap_max
            Flap scale (rad) of both surfaces: their balancing scale, input weight and (by
            default) limit.
        horizon
            MPC horizon (steps).
        r_weight
            Input-weight factor.
        limit
            Flap bound (rad) of both laws; default ``flap_max``.
        rate_max
            Flap-rate bound (rad/s) of both laws, ``|u_k - u_(k-1)| <= rate_max dt`` for each
            surface; ``None`` (default) for none.  The weights do not change with it.
        """
        from ..rom import reduce

        if tuple(model.output_names) != OUTPUTS or tuple(model.input_names) != CONTROLS + (
                GUST,):
            raise ValueError(f"GlaDesign.of: the model's inputs {model.input_names} and outputs "
                             f"{model.output_names}; allowed: inputs {CONTROLS + (GUST,)}, "
                             f"outputs {OUTPUTS} (design_model)")
        if not flap_max > 0:
            raise ValueError(f"flap_max = {flap_max!r}: must be a positive angle (rad)")
        ys = [SCALES[o] for o in OUTPUTS]
        us = [flap_max] * len(CONTROLS) + [GUST_SCALE]
        rom, _, hsv = reduce(model, order, "residualise", algorithm="dense",
                             margin=RIGID_MARGIN, input_scale=us, output_scale=ys)
        return cls.on(rom, np.asarray(hsv), flap_max, horizon, r_weight, limit, rate_max)

    @classmethod
    def on(cls, rom: DiscreteLTI, hsv: np.ndarray, flap_max: float, horizon: int = 20,
           r_weight: float = 1.0, limit: float | None = None,
           rate_max: float | None = None) -> GlaDesign:
        """The two laws on a given ROM.

        Cost: ``Qy = diag(COST / SCALES^2)``, ``Q = 1e-6 I`` on the ROM states, ``R = r_weight
        / flap_max^2 I``.  Kalman filter: process noise ``flap_max^2 B_u B_u^T + GUST_SCALE^2
        B_w B_w^T + 1e-6 I``, measurement noise ``SCALES^2``; the gust is a known input of its
        prediction (the measured disturbance).  The MPC previews the gust over its horizon;
        the LQR does not look ahead.

        Parameters
        ----------
        rom
            The ROM (explicit, command form, :func:`design_model`'s inputs and outputs).
        hsv
            Its Hankel singular values (kept for the record).
        flap_max, horizon, r_weight, limit, rate_max
            As :meth:`of`.
        """
        from ..control import LQR, MPC
        from ..control.estimation import KalmanFilter

        lim = flap_max if limit is None else float(limit)
        if not lim > 0:
            raise ValueError(f"limit = {limit!r}: must be a positive angle (rad)")
        if rate_max is not None:
            try:
                rates = np.asarray(rate_max, dtype=float)
            except (TypeError, ValueError):
                rates = np.full(1, np.nan)
            if rates.shape not in ((), (len(CONTROLS),)) or not np.all(
                    np.isfinite(rates) & (rates > 0)):
                raise ValueError(f"rate_max = {rate_max!r}: allowed values are None or a "
                                 f"positive flap rate (rad/s), one or one per surface "
                                 f"{list(CONTROLS)}")
            if np.any(rates > 2 * np.pi):
                raise ValueError(f"rate_max = {rate_max!r} rad/s: above 2 pi rad/s (360 deg/s); "
                                 f"degrees per second passed as radians? Give rad/s, e.g. "
                                 f"np.radians({np.max(rates):g})")
        ys = np.array([SCALES[o] for o in OUTPUTS])
        z = sla.eigvals(np.asarray(rom.A))
        b = np.asarray(rom.B)
        nu = len(CONTROLS)
        bu, bw = b[:, :nu], b[:, nu:]
        qn = (flap_max ** 2 * (bu @ bu.T) + GUST_SCALE ** 2 * (bw @ bw.T)
              + 1e-6 * np.eye(rom.n_states))
        rn = np.diag(ys ** 2)
        qy = np.diag([COST[o] / SCALES[o] ** 2 for o in OUTPUTS])
        r = r_weight / flap_max ** 2

        def kalman() -> KalmanFilter:
            return KalmanFilter(rom, qn, rn, disturbance_inputs=[GUST])

        lqr = LQR(rom, Q=1e-6, Qy=qy, R=r, u_max=lim, rate_max=rate_max,
                  disturbance_inputs=[GUST], estimator=kalman())
        mpc = MPC(rom, Q=1e-6, Qy=qy, R=r, H=horizon, u_max=lim, rate_max=rate_max,
                  backend="fast", disturbance_inputs=[GUST], preview=True, estimator=kalman())
        weights = {"output_scales": dict(SCALES), "cost_factors": dict(COST),
                   "Qy_diag": np.diag(qy).tolist(), "Q": 1e-6, "R": r, "r_weight": r_weight,
                   "flap_max_rad": flap_max, "limit_rad": lim,
                   "rate_max_rad_s": None if rate_max is None else (
                       float(rate_max) if np.ndim(rate_max) == 0
                       else [float(v) for v in rate_max]),
                   "gust_scale_w_over_V": GUST_SCALE,
                   "kalman_process": "flap_max^2 B_u B_u^T + gust_scale^2 B_w B_w^T + 1e-6 I",
                   "kalman_measurement_diag": (ys ** 2).tolist(), "mpc_horizon": horizon,
                   "rigid_margin": RIGID_MARGIN}
        return cls(rom, np.asarray(hsv), int(np.sum(np.abs(z) >= 1.0 - RIGID_MARGIN)), lqr,
                   mpc, weights)

    def with_limit(self, limit: float, rate_max: float | None = None) -> GlaDesign:
        """The same ROM, weights and filter with the flaps bounded at ``limit`` (rad) and, if
        given, their rate at ``rate_max`` (rad/s).

        Parameters
        ----------
        limit
            Flap bound of both laws (rad, > 0).
        rate_max
            Flap-rate bound of both laws (rad/s, > 0), or ``None`` for none.
        """
        w = self.weights
        return GlaDesign.on(self.rom, self.hsv, w["flap_max_rad"], w["mpc_horizon"],
                            w["r_weight"], limit, rate_max)

    def compensator(self) -> Any:
        """The LQR's gain with its Kalman gain on the ROM's control inputs
        (:class:`~aeroctrl.workflows.free_flight.Compensator`, for
        :func:`~aeroctrl.workflows.free_flight.closed_loop_matrix` with
        :func:`controls_only` of a plant; the unconstrained MPC with the DARE terminal weight
        has the same gain)."""
        from .free_flight import Compensator

        return Compensator(controls_only(self.rom), self.lqr.K, self.lqr.estimator.gain)


def controls_only(model: DiscreteLTI) -> DiscreteLTI:
    """The model without its gust input (inputs :data:`CONTROLS`).

    Parameters
    ----------
    model
        Inputs [:data:`CONTROLS`, gust].
    """
    from dataclasses import replace

    nu = len(CONTROLS)
    return replace(model, B=np.asarray(model.B)[:, :nu], D=np.asarray(model.D)[:, :nu],
                   input_names=CONTROLS)


@dataclass
class GustFlight:
    """One gust run of a plant (nonlinear or linear) about the trim: the attributes ``label``,
    ``t``, ``y`` (deviations from the trim), ``solve_s`` and ``failure`` of
    :class:`~aeroctrl.workflows.free_flight.FlightRun`, and

    Attributes
    ----------
    names
        Output names (:data:`PLANT_OUTPUTS`, or :data:`OUTPUTS` for a linear run).
    flaps
        ``(N + 1, 2)`` the :data:`CONTROLS` deflections reached at each sample (rad, from the
        trim).
    saturated
        Fraction of the controller's steps with a flap on its limit.
    """

    label: str
    t: np.ndarray
    y: np.ndarray
    names: tuple[str, ...]
    flaps: np.ndarray
    solve_s: np.ndarray
    saturated: float
    failure: str | None = None

    def output(self, name: str) -> np.ndarray:
        """``(N + 1,)`` history of one output (``load_factor`` and ``load_factor_z`` are
        the same output).

        Parameters
        ----------
        name
            One of :attr:`names`.
        """
        alias = {"load_factor": "load_factor_z", "load_factor_z": "load_factor"}
        if name not in self.names and alias.get(name) in self.names:
            name = alias[name]
        if name not in self.names:
            raise ValueError(f"GustFlight.output: name = {name!r}; allowed: "
                             f"{', '.join(self.names)}")
        return self.y[:, self.names.index(name)]


def gust_history(case: Case, gust: Any, steps: int, x_ref: float, pad: int = 200
                 ) -> np.ndarray:
    """``(steps + 1 + pad,)`` gust ``w/V`` at the reference line at samples ``0, 1, ...``,
    padded with ``pad`` samples beyond the run for the preview (at least the MPC's horizon).

    Parameters
    ----------
    case
        The case (speed and time step).
    gust
        The gust field (e.g. :func:`aeroctrl.aero.gusts.one_minus_cos`).
    steps
        Samples of the run.
    x_ref
        The linear model's gust reference line (m).
    pad
        Samples beyond the run (>= 0).
    """
    from ..aero.gusts import gust_input

    if int(pad) != pad or pad < 0:
        raise ValueError(f"gust_history: pad = {pad!r}: a whole number of samples >= 0")
    return gust_input(case, steps + int(pad), x_ref, gust)


def _control(controller: Any, k: int, meas: np.ndarray, g: np.ndarray,
             horizon: int) -> tuple[np.ndarray, float]:
    # the design model's gust input over the step from k is the gust at sample k + 1
    preview = g[k + 1:k + 1 + horizon, None]
    if preview.shape[0] < horizon:
        raise ValueError(f"the gust history ({len(g)} samples) ends before the controller's "
                         f"horizon = {horizon} at sample {k}: build it with "
                         f"gust_history(..., pad=horizon) or more")
    t0 = time.perf_counter()
    u = controller.step(meas, preview=preview)
    return np.asarray(u, float), time.perf_counter() - t0


def _saturation(flaps: np.ndarray, limit: float | None) -> float:
    if limit is None or flaps.shape[0] < 2:
        return 0.0
    return float(np.mean(np.any(np.abs(flaps[1:]) >= limit * (1 - 1e-9), axis=1)))


def fly_gust(case: Case, trim: Any, gust: Any, steps: int, x_ref: float,
             controller: Any = None, label: str = "open loop",
             flap_limit: float | None = None) -> GustFlight:
    """Fly the nonlinear free-flying plant from the trim through ``gust`` with the
    controller's flap commands (zero without one).

    Parameters
    ----------
    case
        :func:`gla_case`.
    trim
        The trim (:func:`~aeroctrl.coupling.trim.solve_trim` of the case with gravity).
    gust
        The gust field.
    steps
        Samples.
    x_ref
        The linear model's gust reference line (m), for the controller's gust input.
    controller
        A law of :class:`GlaDesign`, or ``None``.
    label
        Name of the run.
    flap_limit
        The controller's flap limit (rad), for the saturated fraction.

    Returns
    -------
    GustFlight
        Cut at the last completed sample if a plant step fails to converge.
    """
    from ..coupling import NonlinearPlant, PlantSettings
    from ..errors import ConvergenceError

    plant = NonlinearPlant.from_case(case, PlantSettings(outputs=PLANT_OUTPUTS), gust=gust,
                                     reference=trim)
    surfaces = [cs.name for s in case.surfaces for cs in s.control_surfaces]
    idx = [surfaces.index(c) for c in CONTROLS]
    horizon = int(getattr(controller, "horizon", 1) or 1)
    g = gust_history(case, gust, steps, x_ref, pad=max(200, horizon))
    y = np.zeros((steps + 1, len(PLANT_OUTPUTS)))
    flaps = np.zeros((steps + 1, len(CONTROLS)))
    y[0] = plant.output()
    nm = len(OUTPUTS)
    solve: list[float] = []
    if controller is not None:
        controller.reset()
    failure = None
    n = steps + 1
    for k in range(steps):
        u = np.zeros(len(surfaces))
        if controller is not None:
            uc, sec = _control(controller, k, y[k, :nm], g, horizon)
            u[idx] = uc
            solve.append(sec)
        try:
            y[k + 1] = plant.step(u)
        except ConvergenceError as exc:
            failure, n = str(exc).split(" (history")[0], k + 1
            break
        flaps[k + 1] = plant.state.flaps[idx] - plant.reference.flaps[idx]
    return GustFlight(label, np.arange(n) * plant.dt, y[:n], PLANT_OUTPUTS, flaps[:n],
                      np.array(solve), _saturation(flaps[:n], flap_limit), failure)


def fly_linear(model: DiscreteLTI, g: np.ndarray, steps: int, controller: Any = None,
               label: str = "open loop", flap_limit: float | None = None) -> GustFlight:
    """The same run on a linear model in command form: ``x[k+1] = A x[k] + B [u[k]; g[k+1]]``,
    ``y[k] = C x[k] + D [u[k-1]; g[k]]`` (the feedthrough of a residualised ROM acts on the
    previous command, as in the Kalman filter's prediction; :func:`design_model` has none).

    Parameters
    ----------
    model
        Explicit command-form model with inputs [:data:`CONTROLS`, gust] and outputs
        :data:`OUTPUTS` (:func:`design_model`, or the ROM).
    g
        Gust ``w/V`` at the reference line per sample (:func:`gust_history`).
    steps
        Samples.
    controller, label, flap_limit
        As :func:`fly_gust`.
    """
    if model.inputs_at_next_step or model.E is not None:
        raise ValueError("fly_linear: the model is a descriptor or has inputs at the next "
                         "step; pass its explicit command form (design_model)")
    a, b, c, d = (np.asarray(model.A), np.asarray(model.B), np.asarray(model.C),
                  np.asarray(model.D))
    nu = len(CONTROLS)
    horizon = int(getattr(controller, "horizon", 1) or 1)
    x = np.zeros(a.shape[0])
    y = np.zeros((steps + 1, c.shape[0]))
    flaps = np.zeros((steps + 1, nu))
    solve: list[float] = []
    if controller is not None:
        controller.reset()
    for k in range(steps + 1):
        y[k] = c @ x + d @ np.concatenate([flaps[k], [g[k]]])
        if k == steps:
            break
        u = np.zeros(nu)
        if controller is not None:
            u, sec = _control(controller, k, y[k], g, horizon)
            solve.append(sec)
        x = a @ x + b @ np.concatenate([u, [g[k + 1]]])
        flaps[k + 1] = u
    return GustFlight(label, np.arange(steps + 1) * model.time_step_seconds, y,
                      tuple(model.output_names), flaps, np.array(solve),
                      _saturation(flaps, flap_limit))


def peaks(run: GustFlight, names: Sequence[str] = ("root_bending_strain", "load_factor",
                                                   "attitude_y", "pitch_rate")
          ) -> dict[str, float]:
    """Peak absolute values of outputs of a run and of its flaps (rad).

    Parameters
    ----------
    run
        A run.
    names
        Output names.
    """
    out = {n: float(np.abs(run.output(n)).max()) for n in names}
    for i, c in enumerate(CONTROLS):
        out[f"flap_{c}"] = float(np.abs(run.flaps[:, i]).max())
    return out
