"""Command-rate-penalised output-feedback designs for the free-flying wing
(:mod:`aeroctrl.workflows.free_flight`'s chain with a smooth command).

The ROM's previous command becomes a state (:func:`rate_augmented`), the laws act on the
command increment, so that an input weight on the increment penalises the command rate and a
bound on it is the actuator's rate limit; a Kalman filter of the ROM estimates its state from the
measured outputs (:class:`IncrementalLaw`).  :class:`RateDesign` builds an LQR and an MPC this
way; :func:`incremental_loop_matrix` is their unconstrained loop on a full-order model, with a
gain on the plant's inputs for the margins.

Conventions: command form (the command chosen at sample ``k`` acts at ``k + 1``), measured
``y[k] = C x[k] + D u[k-1]``, flap angles in rad, rates in rad/s.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..lti import DiscreteLTI


def rate_augmented(rom: DiscreteLTI) -> DiscreteLTI:
    """The model driven by command increments: the previous command becomes a state.

    With ``x[k+1] = A x[k] + B u[k]`` and the measured ``y[k] = C x[k] + D u[k-1]`` (command
    form), the augmented state ``x_a[k] = [x[k]; u[k-1]]`` and input ``du[k] = u[k] - u[k-1]``
    give::

        x_a[k+1] = [[A, B], [0, I]] x_a[k] + [[B], [I]] du[k]
        y_a[k]   = [[C, D], [0, I]] x_a[k]

    with no feedthrough: the outputs are the model's followed by the previous command, so an
    output weight on them and an input weight on ``du`` penalise the command and its rate.

    Parameters
    ----------
    rom
        Explicit command-form model, ``n`` states, ``m`` inputs, ``p`` outputs.

    Returns
    -------
    DiscreteLTI
        ``n + m`` states, ``m`` inputs (``"d <name>"``), ``p + m`` outputs (the model's, then
        ``"<name> previous"``), same ``dt`` and scaling.
    """
    from dataclasses import replace

    if rom.E is not None:
        raise ValueError("rate_augmented: the model is a descriptor model; pass its explicit "
                         "command form (DiscreteLTI.command_form().explicit())")
    a, b, c, d = (np.asarray(rom.A, float), np.asarray(rom.B, float), np.asarray(rom.C, float),
                  np.asarray(rom.D, float))
    n, m = b.shape
    p = c.shape[0]
    names = rom.input_names or tuple(f"u{i}" for i in range(m))
    return replace(
        rom, A=np.block([[a, b], [np.zeros((m, n)), np.eye(m)]]),
        B=np.vstack([b, np.eye(m)]),
        C=np.block([[c, d], [np.zeros((m, n)), np.eye(m)]]), D=np.zeros((p + m, m)),
        input_names=tuple(f"d {x}" for x in names),
        output_names=(tuple(rom.output_names) if rom.output_names else tuple(
            f"y{i}" for i in range(p))) + tuple(f"{x} previous" for x in names))


class IncrementalLaw:
    """A law on :func:`rate_augmented`'s model run on the measured outputs: a steady-state
    Kalman filter of the ROM estimates ``x[k]`` from ``y[k]`` and the applied ``u[k-1]``, the
    inner law (state feedback on ``[x_hat[k]; u[k-1]]``) returns ``du[k]``, and the command is
    ``u[k] = clip(u[k-1] + du[k], -u_max, u_max)``.

    Parameters
    ----------
    law
        :class:`~aeroctrl.control.lqr.LQR` or :class:`~aeroctrl.control.mpc.MPC` on the
        augmented model, without an estimator; its input bound is the rate bound per step.
    estimator
        :class:`~aeroctrl.control.estimation.KalmanFilter` of the ROM.
    u_max
        ``(m,)`` or scalar command bound (rad).

    Attributes
    ----------
    counters
        ``steps``, ``on_input_limit`` (commands clipped at ``u_max``), ``on_rate_limit``
        (increments on the inner law's bound).
    """

    def __init__(self, law: Any, estimator: Any, u_max: object) -> None:
        self.law, self.estimator = law, estimator
        m = estimator.model.m
        self.u_max = np.broadcast_to(np.asarray(u_max, float), (m,)).copy()
        if not np.all(self.u_max > 0):
            raise ValueError(f"u_max = {u_max!r}: allowed values are positive bounds (rad)")
        self._u_prev = np.zeros(m)
        self.counters = {"steps": 0, "on_input_limit": 0, "on_rate_limit": 0}

    def reset(self) -> None:
        """Zero previous command, filter and inner law reset, counters cleared."""
        self.law.reset()
        self.estimator.reset()
        self._u_prev[:] = 0.0
        self.counters = dict.fromkeys(self.counters, 0)

    def hold(self, u: np.ndarray) -> None:
        """Record a command applied outside the law: the next step's filter prediction and
        increment start from it.

        Parameters
        ----------
        u
            ``(m,)`` applied command (rad), finite.
        """
        v = np.asarray(u, float).reshape(-1)
        if v.shape != self._u_prev.shape or not np.all(np.isfinite(v)):
            raise ValueError(f"IncrementalLaw.hold: u = {u!r:.40}: allowed values are "
                             f"({self._u_prev.size},) finite commands")
        self._u_prev[:] = v

    @property
    def u_prev(self) -> np.ndarray:
        return self._u_prev.copy()

    def step(self, measurement: np.ndarray) -> np.ndarray:
        """The command for this sample.

        Parameters
        ----------
        measurement
            ``(p,)`` measured outputs ``y[k]`` (the ROM's outputs, SI).

        Returns
        -------
        np.ndarray
            ``(m,)`` command (rad) within ``u_max``.
        """
        est = self.estimator.update(np.asarray(measurement, float), self._u_prev, np.zeros(0))
        du = np.asarray(self.law.step(np.concatenate([est.x, self._u_prev])), float)
        c = self.counters
        c["steps"] += 1
        c["on_rate_limit"] += int(self.law.saturated)
        u = self._u_prev + du
        clipped = np.clip(u, -self.u_max, self.u_max)
        c["on_input_limit"] += int(np.any(clipped != u))
        self._u_prev[:] = clipped
        return clipped.copy()


@dataclass
class RateDesign:
    """LQR and MPC with a command-rate penalty (:func:`rate_augmented`) through a Kalman
    filter of the ROM (:meth:`on`).

    Attributes
    ----------
    rom
        The ROM (explicit, command form).
    augmented
        :func:`rate_augmented` of it.
    lqr, mpc
        :class:`IncrementalLaw` s (LQR; MPC ``fast`` backend).
    Kx, Ku
        ``(m, r)``, ``(m, m)``: the unconstrained increment ``du = -Kx x_hat - Ku u[k-1]``.
    L
        ``(r, p)`` Kalman gain.
    weights
        JSON-ready weights.
    """

    rom: DiscreteLTI
    augmented: DiscreteLTI
    lqr: IncrementalLaw
    mpc: IncrementalLaw
    Kx: np.ndarray
    Ku: np.ndarray
    L: np.ndarray
    weights: dict[str, Any]

    @classmethod
    def on(cls, rom: DiscreteLTI, output_scales: Sequence[float], u_scale: object,
           rate_scale: object, u_max: object, rate_max: object, horizon: int = 20,
           kalman_flap: object = None) -> RateDesign:
        """Design on a ROM.

        Cost ``sum (y/y_scale)^2 + (u/u_scale)^2 + (du/(rate_scale dt))^2`` (plus ``1e-6
        |x|^2``) on the augmented model; both laws bound the increment at ``rate_max dt``
        (the LQR saturates it, the MPC constrains it) and the command at ``u_max`` (the MPC
        also as a soft output bound).  Kalman filter: process noise ``diag(kalman_flap)^2 B
        B^T + 1e-6 I``, measurement noise ``output_scales^2``.

        Parameters
        ----------
        rom
            Explicit command-form ROM with ``m`` inputs and ``p`` measured outputs.
        output_scales
            ``(p,)`` output scales (their units).
        u_scale, rate_scale
            Command scale (rad) and rate scale (rad/s), scalar or ``(m,)``.
        u_max, rate_max
            Command (rad) and rate (rad/s) bounds, scalar or ``(m,)``.
        horizon
            MPC horizon (steps).
        kalman_flap
            Input scale of the filter's process noise (rad); default ``u_max``.
        """
        from ..control import LQR, MPC
        from ..control.estimation import KalmanFilter

        m, p = rom.n_inputs, rom.n_outputs
        ys = np.asarray(output_scales, float)
        if ys.shape != (p,) or not np.all(ys > 0):
            raise ValueError(f"output_scales = {list(np.ravel(ys))}: allowed values are {p} "
                             "positive scales, one per ROM output")
        vec = {k: np.broadcast_to(np.asarray(v, float), (m,)).copy() for k, v in
               (("u_scale", u_scale), ("rate_scale", rate_scale), ("u_max", u_max),
                ("rate_max", rate_max))}
        for k, v in vec.items():
            if not np.all(v > 0):
                raise ValueError(f"{k} = {v.tolist()}: allowed values are positive numbers")
        dt = float(rom.time_step_seconds)
        aug = rate_augmented(rom)
        qy = np.diag(np.concatenate([1.0 / ys ** 2, 1.0 / vec["u_scale"] ** 2]))
        r = np.diag(1.0 / (vec["rate_scale"] * dt) ** 2)
        du = vec["rate_max"] * dt
        flap = vec["u_max"] if kalman_flap is None else np.broadcast_to(
            np.asarray(kalman_flap, float), (m,))
        b = np.asarray(rom.B) * flap
        qn = b @ b.T + 1e-6 * np.eye(rom.n_states)
        rn = np.diag(ys ** 2)
        y_hi = np.concatenate([np.full(p, np.inf), vec["u_max"]])
        lqr = LQR(aug, Q=1e-6, Qy=qy, R=r, u_max=du)
        mpc = MPC(aug, Q=1e-6, Qy=qy, R=r, H=horizon, u_max=du, y_max=y_hi, y_min=-y_hi,
                  backend="fast")
        kf = KalmanFilter(rom, qn, rn)
        n = rom.n_states
        weights = {"output_scales": ys.tolist(), "u_scale_rad": vec["u_scale"].tolist(),
                   "rate_scale_rad_s": vec["rate_scale"].tolist(), "Q_states": 1e-6,
                   "u_max_rad": vec["u_max"].tolist(), "rate_max_rad_s": vec["rate_max"].tolist(),
                   "kalman_process": "diag(kalman_flap)^2 B B^T + 1e-6 I",
                   "kalman_flap_rad": np.asarray(flap).tolist(),
                   "kalman_measurement_diag": (ys ** 2).tolist(), "mpc_horizon": horizon}
        return cls(rom, aug, IncrementalLaw(lqr, kf, vec["u_max"]),
                   IncrementalLaw(mpc, KalmanFilter(rom, qn, rn), vec["u_max"]),
                   lqr.K[:, :n].copy(), lqr.K[:, n:].copy(), kf.gain.copy(), weights)


def incremental_loop_matrix(plant: DiscreteLTI, rom: DiscreteLTI, Kx: np.ndarray,
                            Ku: np.ndarray, L: np.ndarray, gain: object = 1.0) -> np.ndarray:
    """State matrix of the unsaturated loop of ``plant`` with an :class:`IncrementalLaw`'s
    unconstrained gains, the plant's input multiplied by ``diag(gain)``.

    Compensator state ``c[k] = [x_hat[k-1]; u[k-1]]``: ``x_hat[k] = M1 x_hat[k-1] + M2 u[k-1]
    + L y[k]`` with ``M1 = (I - L C_r) A_r``, ``M2 = (I - L C_r) B_r - L D_r``, and ``u[k] =
    (I - Ku) u[k-1] - Kx x_hat[k]``; the plant ``x[k+1] = A x[k] + B diag(gain) u[k]``,
    ``y[k] = C x[k]``.  With ``Ku = I`` this is
    :func:`~aeroctrl.workflows.free_flight.closed_loop_matrix` of ``Compensator(rom, Kx, L)``
    with ``m`` more states at ``z = 0``.

    Parameters
    ----------
    plant
        Explicit command-form model without feedthrough, the ROM's inputs and outputs.
    rom
        The ROM.
    Kx, Ku, L
        ``(m, r)``, ``(m, m)``, ``(r, p)`` gains (:class:`RateDesign`).
    gain
        Scalar or ``(m,)`` multiplier of the plant's inputs (1: nominal).

    Returns
    -------
    np.ndarray
        ``(n + r + m, n + r + m)``, states ``[x; x_hat[k-1]; u[k-1]]``.
    """
    a, b, c = (np.asarray(plant.A), np.asarray(plant.B), np.asarray(plant.C))
    if np.abs(np.asarray(plant.D)).max(initial=0.0) > 0.0:
        raise ValueError("incremental_loop_matrix: the plant model has feedthrough; pass its "
                         "command form")
    ar, br, cr, dr = (np.asarray(rom.A), np.asarray(rom.B), np.asarray(rom.C),
                      np.asarray(rom.D))
    m = br.shape[1]
    g = np.broadcast_to(np.asarray(gain, float), (m,))
    f = np.eye(ar.shape[0]) - L @ cr
    m1, m2 = f @ ar, f @ br - L @ dr
    hx, hu, j = -Kx @ m1, np.eye(m) - Ku - Kx @ m2, -Kx @ L
    bg = b * g
    return np.block([[a + bg @ j @ c, bg @ hx, bg @ hu],
                     [L @ c, m1, m2],
                     [j @ c, hx, hu]])


def input_loop(plant: DiscreteLTI, rom: DiscreteLTI, Kx: np.ndarray, Ku: np.ndarray,
               L: np.ndarray, channel: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The loop of :func:`incremental_loop_matrix` broken at the plant's input ``channel`` (the
    other inputs closed): ``(a, b, c)`` with the loop transfer ``L(z) = -c (zI - a)^-1 b`` from
    the plant's input ``channel`` round to the command on it (negative-feedback convention:
    the closed loop's characteristic equation is ``1 + L(z) = 0``).

    Parameters
    ----------
    plant, rom, Kx, Ku, L
        As :func:`incremental_loop_matrix`.
    channel
        Index of the broken input.

    Returns
    -------
    a
        ``(N, N)`` the loop's state matrix with the channel open.
    b
        ``(N,)`` the plant's input column of the channel.
    c
        ``(N,)`` the command on the channel.
    """
    m = np.asarray(rom.B).shape[1]
    if not 0 <= channel < m:
        raise ValueError(f"channel = {channel!r}: allowed values are 0 .. {m - 1}")
    g = np.ones(m)
    g[channel] = 0.0
    a = incremental_loop_matrix(plant, rom, Kx, Ku, L, g)
    n = plant.n_states
    b = np.zeros(a.shape[0])
    b[:n] = np.asarray(plant.B)[:, channel]
    # the command u[k] on the channel is its row of the last block (the next u[k-1]), which
    # the gain does not enter: closing v = u gives a + b c, the nominal loop
    return a, b, a[a.shape[0] - m + channel].copy()


def loop_margins(a: np.ndarray, b: np.ndarray, c: np.ndarray, dt: float,
                 n_freq: int = 4000) -> dict[str, Any]:
    """Disk, gain and phase margins of a stable closed loop from its loop transfer
    ``L(z) = -c (zI - a)^-1 b`` (:func:`input_loop`) on the unit circle.

    ``L`` is evaluated through the complex Schur form of ``a`` (triangular solves) on
    ``n_freq`` frequencies from 0 to Nyquist and at the frequency of every eigenvalue of
    ``a``.  Disk margin
    (balanced, Seiler, Packard & Gahinet 2020): ``alpha = 1 / max |S - 1/2|`` with ``S = 1 /
    (1 + L)``: the loop stays stable for every gain ``f`` in the disk of ``[(1 - alpha/2) /
    (1 + alpha/2), (1 + alpha/2) / (1 - alpha/2)]`` and every phase within ``+-2 atan(alpha
    / 2)``.  Gain margins: the nearest gains below and above 1 at which ``g L`` passes
    through -1 (``L`` real negative, from sign changes of ``Im L`` between frequencies,
    interpolated); phase margin: the least ``|angle(-L)|`` where ``|L| = 1``.  The closed loop
    at ``g = 1`` must be stable (not checked here).

    Parameters
    ----------
    a, b, c
        :func:`input_loop`.
    dt
        Sample time (s).
    n_freq
        Grid size.

    Returns
    -------
    dict
        ``disk_alpha``, ``disk_gain`` (the interval), ``disk_phase_deg``, ``disk_frequency_hz``
        (where ``|S - 1/2|`` peaks), ``gain_margin`` ``[low, high]`` (``0`` / ``inf`` when no
        crossing), their frequencies (Hz), ``phase_margin_deg`` and its frequency (Hz).
    """
    import scipy.linalg as sla

    t, q = sla.schur(np.asarray(a, float).astype(complex), output="complex")
    lam = np.diag(t)
    qb, cq = q.conj().T @ b, c @ q
    th = np.unique(np.concatenate([np.linspace(0.0, np.pi, n_freq),
                                   np.abs(np.angle(lam[np.abs(lam) > 1e-12]))]))
    z = np.exp(1j * th)
    eye = np.eye(t.shape[0])
    lz = np.array([-cq @ sla.solve_triangular(zk * eye - t, qb) for zk in z])
    s_half = np.abs(1.0 / (1.0 + lz) - 0.5)
    k = int(np.argmax(s_half))
    alpha = 1.0 / s_half[k]
    hz = th / (2 * np.pi * dt)
    disk = [(1 - alpha / 2) / (1 + alpha / 2),
            (1 + alpha / 2) / (1 - alpha / 2) if alpha < 2 else np.inf]
    lo, hi, f_lo, f_hi = 0.0, np.inf, None, None
    im = lz.imag
    crossings = [(lz[0].real, hz[0]), (lz[-1].real, hz[-1])]  # real at 0 and Nyquist
    for i in np.nonzero(np.sign(im[:-1]) != np.sign(im[1:]))[0]:
        w = im[i] / (im[i] - im[i + 1])
        crossings.append((lz[i].real + w * (lz[i + 1].real - lz[i].real),
                          hz[i] + w * (hz[i + 1] - hz[i])))
    for re, f in crossings:
        if re >= 0:
            continue
        g = -1.0 / re
        if 1.0 < g < hi:
            hi, f_hi = g, f
        elif lo < g < 1.0:
            lo, f_lo = g, f
    mag = np.abs(lz) - 1.0
    pm, f_pm = np.inf, None
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        w = mag[i] / (mag[i] - mag[i + 1])
        lc = lz[i] + w * (lz[i + 1] - lz[i])
        p = abs(np.degrees(np.angle(-lc)))
        if p < pm:
            pm, f_pm = p, hz[i] + w * (hz[i + 1] - hz[i])
    return {"disk_alpha": float(alpha), "disk_gain": [float(x) for x in disk],
            "disk_phase_deg": float(np.degrees(2 * np.arctan(alpha / 2))),
            "disk_frequency_hz": float(hz[k]), "gain_margin": [float(lo), float(hi)],
            "gain_margin_frequency_hz": [f_lo, f_hi], "phase_margin_deg": float(pm),
            "phase_margin_frequency_hz": f_pm}
