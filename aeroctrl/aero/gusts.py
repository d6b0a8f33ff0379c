"""Atmospheric velocity fields: the free stream plus vertical gusts convected with it, the
discrete design gusts of thesis eq 6.11, continuous turbulence (von Karman and Dryden), arbitrary
gust time series, and the gust histories that linear models take as input.

A field is any callable ``velocity(points, t) -> (P, 3)`` (m/s) taking ``points`` ``(P, 3)`` (m)
and time ``t`` (s). :class:`Atmosphere` is the free stream (along +x, the inertial x axis of the
case frame) plus any number of gusts. A gust profile is a function of the distance ``xi`` (m)
that the gust front has travelled past a point: with the front at ``x = front`` at ``t = 0``
moving downstream at the free-stream speed ``V``, ``xi = front + V t - x``, and the gust is felt
where ``xi >= 0``.

The '1 - cos' gust of eq 6.11, ``U_g = U_design/2 (1 - cos(2 pi d / L_g))`` for
``0 <= d <= L_g`` with ``d`` the distance into the gust (:func:`one_minus_cos`), is such a frozen
gust: the wing meets it as it travels downstream, so each section feels it with its own delay.
:meth:`VerticalGust.samples` is its history at one streamwise station, and :func:`gust_input`
the ``w/V`` history at a case's gust reference line that the linear models' gust-lag inputs
(eq 5.6) take.

:class:`SampledGust` is a frozen gust given by samples of its profile ``w(xi)``: an arbitrary
time series felt at one station (:func:`gust_series`), or a realisation of continuous
turbulence (:func:`von_karman`, :func:`dryden`). Turbulence is one-dimensional frozen turbulence
(Taylor's hypothesis): the vertical component along the flight path, *uniform along the span*
-- exact in the limit of scale lengths much longer than the span (762 m against the Goland
wing's 6.1 m semi-span; spanwise variation would matter for spans approaching the scale length)
-- drawn, seeded, from the spectra of MIL-F-8785C / MIL-HDBK-1797 (Omega in rad/m)::

    Dryden      Phi_w = sigma^2 L/pi (1 + 3 (L Omega)^2) / (1 + (L Omega)^2)^2
    von Karman  Phi_w = sigma^2 L/pi (1 + 8/3 (1.339 L Omega)^2) / (1 + (1.339 L Omega)^2)^(11/6)

both one-sided with variance ``sigma^2``, with the standard's scale lengths above 2000 ft
(:data:`DRYDEN_LENGTH` = 1750 ft, :data:`VON_KARMAN_LENGTH` = 2500 ft, the latter also that of
CS/FAR 25.341(b)) and its intensities (:func:`turbulence_intensity`: MIL-F-8785C fig. 7,
light / moderate / severe at exceedance probabilities 1e-2 / 1e-3 / 1e-5).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from ..case.load import Case
from ..case.schema import is_number
from ..lattice import Lattice
from .step_kernels import GUST_SHAPES, gust_field

VelocityField = Callable[[np.ndarray, float], np.ndarray]


def _finite(value: object, key: str, what: str, positive: bool = False) -> float:
    """``value`` as a float if it is a finite real number (``> 0`` with ``positive``), else a
    one-line ``ValueError`` naming ``key``."""
    if not is_number(value) or not math.isfinite(value) or (positive and not value > 0):
        allowed = "finite numbers > 0" if positive else "finite numbers"
        raise ValueError(f"{key} = {value!r}: allowed values are {allowed} ({what})")
    return float(value)


def _history(steps: object, dt: object, speed: object, x: object, where: str
             ) -> tuple[int, float, float, float]:
    """Checked arguments of a gust history (``samples``): ``steps`` an integer ``>= 1`` (a
    history has a first sample), ``dt`` and ``speed`` finite and ``> 0``, ``x`` finite."""
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 1:
        raise ValueError(f"{where}: steps = {steps!r}: allowed values are integers >= 1 "
                         "(samples)")
    return (int(steps), _finite(dt, f"{where}: dt", "sample time, s", positive=True),
            _finite(speed, f"{where}: speed", "free-stream speed, m/s", positive=True),
            _finite(x, f"{where}: x", "streamwise station, m"))


@dataclass(frozen=True)
class VerticalGust:
    """A frozen vertical gust convected with the free stream.

    Parameters
    ----------
    shape
        ``"uniform"`` (``w = amplitude`` everywhere, at all times), ``"one_minus_cos"``
        (``w = amplitude/2 (1 - cos(2 pi xi/length))`` for ``0 <= xi <= length``) or
        ``"sinusoidal"`` (``w = amplitude sin(2 pi xi/length)`` for ``xi >= 0``).
    amplitude
        Peak vertical velocity, positive up (m/s).
    length
        Gust length or wavelength (m); unused for ``"uniform"``.
    front
        x of the gust front at ``t = 0`` (m).
    """

    shape: str
    amplitude: float
    length: float = 1.0
    front: float = 0.0

    def __post_init__(self) -> None:
        if self.shape not in ("uniform", "one_minus_cos", "sinusoidal"):
            raise ValueError(f"gust shape {self.shape!r}: allowed values are uniform, "
                             "one_minus_cos, sinusoidal")
        _finite(self.amplitude, "gust amplitude", "peak vertical velocity, m/s")
        _finite(self.length, "gust length", "m", positive=True)
        _finite(self.front, "gust front", "x of the front at t = 0, m")

    def vertical(self, x: np.ndarray, t: float, speed: float) -> np.ndarray:
        """Vertical velocity of the gust, positive up (m/s).

        Parameters
        ----------
        x
            Streamwise positions (m), any shape.
        t
            Time (s).
        speed
            Free-stream speed ``V`` (m/s) at which the gust convects.

        Returns
        -------
        np.ndarray
            Vertical velocity (m/s), the shape of ``x``.
        """
        x = np.asarray(x, dtype=float)
        if self.shape == "uniform":
            return np.full_like(x, self.amplitude)
        xi = self.front + speed * t - x
        phase = 2.0 * np.pi * xi / self.length
        if self.shape == "one_minus_cos":
            inside = (xi >= 0.0) & (xi <= self.length)
            return np.where(inside, 0.5 * self.amplitude * (1.0 - np.cos(phase)), 0.0)
        return np.where(xi >= 0.0, self.amplitude * np.sin(phase), 0.0)

    def samples(self, steps: int, dt: float, speed: float, x: float = 0.0) -> np.ndarray:
        """The gust's history at a fixed streamwise station.

        Parameters
        ----------
        steps
            Number of samples.
        dt
            Sample time (s).
        speed
            Free-stream speed ``V`` (m/s) at which the gust convects.
        x
            Streamwise station (m).

        Returns
        -------
        np.ndarray
            ``(steps,)`` vertical velocity (m/s) at times ``k dt``, ``k = 0..steps-1``.

        Raises
        ------
        ValueError
            ``steps`` not an integer ``>= 1``, ``dt`` or ``speed`` not finite and ``> 0``,
            ``x`` not finite.
        """
        steps, dt, speed, x = _history(steps, dt, speed, x, "VerticalGust.samples")
        t = np.arange(steps) * dt
        return np.array([float(self.vertical(np.array([x]), tk, speed)[0]) for tk in t])


@dataclass(frozen=True)
class Atmosphere:
    """Free stream along +x plus vertical gusts and user fields.

    Parameters
    ----------
    speed
        Free-stream speed ``V`` (m/s), along +x.
    gusts
        Vertical gusts convected at ``speed``.
    fields
        Extra callables ``(points (P, 3), t) -> (P, 3)`` (m/s) added to the velocity.
    """

    speed: float
    gusts: tuple[VerticalGust, ...] = ()
    fields: tuple[VelocityField, ...] = field(default=(), compare=False)

    def __post_init__(self) -> None:
        # all gusts VerticalGust: the field is one compiled pass (step_kernels.gust_field,
        # this numpy code bit for bit); the codes and parameters are kept for it
        compiled = None
        if all(type(g) is VerticalGust for g in self.gusts):
            compiled = (np.array([GUST_SHAPES.index(g.shape) for g in self.gusts], np.int64),
                        *(np.array([getattr(g, k) for g in self.gusts], np.float64)
                          for k in ("front", "amplitude", "length")))
        object.__setattr__(self, "_compiled", compiled)

    def __call__(self, points: np.ndarray, t: float) -> np.ndarray:
        """Velocity ``(P, 3)`` (m/s) at ``points`` ``(P, 3)`` (m) and time ``t`` (s)."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if self._compiled is not None:
            v = gust_field(np.ascontiguousarray(p), float(self.speed), float(t),
                           *self._compiled)
            for f in self.fields:
                v += np.asarray(f(p, t), dtype=float).reshape(p.shape)
            return v
        return self._numpy(p, t)

    def _numpy(self, p: np.ndarray, t: float) -> np.ndarray:
        """The field by numpy (any gusts): ``p`` ``(P, 3)`` float (m), ``t`` (s)."""
        v = np.zeros_like(p)
        v[:, 0] = self.speed
        for g in self.gusts:
            v[:, 2] += g.vertical(p[:, 0], t, self.speed)
        for f in self.fields:
            v += np.asarray(f(p, t), dtype=float).reshape(p.shape)
        return v

    @property
    def steady(self) -> bool:
        """True if the field does not change with time (no gusts other than uniform, no
        user fields)."""
        return not self.fields and all(g.shape == "uniform" for g in self.gusts)

    def with_gusts(self, gusts: Sequence[VerticalGust]) -> Atmosphere:
        """A copy with ``gusts`` added.

        Parameters
        ----------
        gusts
            Gusts appended to the existing ones.
        """
        return Atmosphere(self.speed, self.gusts + tuple(gusts), self.fields)


@dataclass(frozen=True, eq=False)
class SampledGust:
    """A frozen vertical gust given by samples of its profile, convected with the free stream.

    ``w(xi)`` with ``xi = front + V t - x`` the distance the gust front has travelled past ``x``
    (as :class:`VerticalGust`): the profile is sampled at ``xi = k spacing``, ``k = 0..K-1``,
    interpolated linearly, zero outside.

    Parameters
    ----------
    profile
        ``(K,)`` vertical velocity, positive up (m/s).
    spacing
        Distance between samples (m).
    front
        x of the gust front at ``t = 0`` (m).
    shape
        What it is: ``"series"`` (a time series, :func:`gust_series`), ``"von_karman"``,
        ``"dryden"``.
    info
        JSON-ready description (intensity, scale length, seed, ...).
    """

    profile: np.ndarray
    spacing: float
    front: float = 0.0
    shape: str = "series"
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        p = np.asarray(self.profile, dtype=float)
        if p.ndim != 1 or not p.size:
            raise ValueError(f"SampledGust: profile has shape {p.shape}, expected (K,) with K "
                             ">= 1 (m/s)")
        if not np.all(np.isfinite(p)):
            raise ValueError("SampledGust: the profile has NaN or infinite values")
        _finite(self.spacing, "SampledGust: spacing", "m", positive=True)
        _finite(self.front, "SampledGust: front", "x of the front at t = 0, m")
        object.__setattr__(self, "profile", p)

    @property
    def amplitude(self) -> float:
        """Largest magnitude of the profile (m/s)."""
        return float(np.abs(self.profile).max())

    @property
    def length(self) -> float:
        """Length of the profile (m)."""
        return float(self.spacing * (self.profile.size - 1))

    def vertical(self, x: np.ndarray, t: float, speed: float) -> np.ndarray:
        """Vertical velocity of the gust, positive up (m/s).

        Parameters
        ----------
        x
            Streamwise positions (m), any shape.
        t
            Time (s).
        speed
            Free-stream speed ``V`` (m/s) at which the gust convects.

        Returns
        -------
        np.ndarray
            Vertical velocity (m/s), the shape of ``x``.
        """
        x = np.asarray(x, dtype=float)
        s = (self.front + speed * t - x) / self.spacing
        k = np.arange(self.profile.size, dtype=float)
        return np.interp(s, k, self.profile, left=0.0, right=0.0)

    def samples(self, steps: int, dt: float, speed: float, x: float = 0.0) -> np.ndarray:
        """The gust's history at a fixed streamwise station.

        Parameters
        ----------
        steps
            Number of samples.
        dt
            Sample time (s).
        speed
            Free-stream speed ``V`` (m/s).
        x
            Streamwise station (m).

        Returns
        -------
        np.ndarray
            ``(steps,)`` vertical velocity (m/s) at times ``k dt``.

        Raises
        ------
        ValueError
            As :meth:`VerticalGust.samples`.
        """
        steps, dt, speed, x = _history(steps, dt, speed, x, "SampledGust.samples")
        t = np.arange(steps) * dt
        return self.vertical(x - speed * t, 0.0, speed)

    def __repr__(self) -> str:
        return (f"SampledGust({self.shape}, {self.profile.size} samples every "
                f"{self.spacing:.4g} m ({self.length:.4g} m), front x = {self.front:.4g} m, "
                f"rms {np.sqrt(np.mean(self.profile ** 2)):.4g} m/s, peak {self.amplitude:.4g}"
                f" m/s{', ' + str(self.info) if self.info else ''})")


def gust_series(w: np.ndarray, dt: float, speed: float, front: float = 0.0) -> SampledGust:
    """An arbitrary gust time series as a frozen gust: ``w[k]`` is the vertical velocity felt at
    ``x = front`` at ``t = k dt``; points downstream feel it later, as the wing does.

    Parameters
    ----------
    w
        ``(N,)`` vertical velocity, positive up (m/s).
    dt
        Sample time of ``w`` (s).
    speed
        Free-stream speed ``V`` (m/s).
    front
        The station where the series is felt (m), e.g. the wing's leading edge.
    """
    w = np.asarray(w, dtype=float)
    if w.ndim != 1:
        raise ValueError(f"gust_series: w has shape {w.shape}, expected (N,) (m/s)")
    _finite(dt, "gust_series: dt", "sample time, s", positive=True)
    _finite(speed, "gust_series: speed", "free-stream speed, m/s", positive=True)
    return SampledGust(w, float(speed) * float(dt), float(front), "series",
                       {"dt_s": float(dt), "speed_m_s": float(speed)})


DRYDEN_LENGTH = 533.4
"""Dryden scale length ``L_w`` above 2000 ft, MIL-F-8785C (1750 ft, m)."""
VON_KARMAN_LENGTH = 762.0
"""von Karman scale length ``L_w`` above 2000 ft, MIL-F-8785C and CS/FAR 25.341(b) (2500 ft,
m)."""
TURBULENCE_KINDS = ("von_karman", "dryden")
SEVERITIES = {"light": 2, "moderate": 3, "severe": 5}
"""Turbulence severities and their rows of :data:`_POE` (exceedance probabilities 1e-2, 1e-3,
1e-5)."""
_FT = 0.3048
# MIL-F-8785C fig. 7: sigma_w (ft/s) against altitude (ft) for the probabilities of exceedance
# 2e-1, 1e-1, 1e-2 (light), 1e-3 (moderate), 1e-4, 1e-5 (severe), 1e-6 (values as tabulated by
# the standard's figure; the same table is used by JSBSim and Simulink's turbulence blocks)
_POE_ALT_FT = np.array([500, 1750, 3750, 7500, 15000, 25000, 35000, 45000, 55000, 65000, 75000,
                        80000], float)
_POE = np.array([
    [3.2, 2.2, 1.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [4.2, 3.6, 3.3, 1.6, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
    [8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0],
    [11.8, 13.0, 16.0, 15.1, 11.6, 9.7, 8.1, 8.2, 7.9, 4.9, 3.2, 2.1],
    [15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1],
    [18.7, 21.5, 28.4, 30.2, 30.7, 31.0, 25.2, 23.1, 17.5, 10.7, 8.4, 7.2]])


def turbulence_intensity(altitude: float, severity: str = "moderate") -> float:
    """Vertical turbulence intensity ``sigma_w`` (m/s) at medium and high altitude
    (MIL-F-8785C fig. 7, interpolated linearly in altitude).

    Parameters
    ----------
    altitude
        Altitude (m), 2000 ft (609.6 m) to 80000 ft; the standard's low-altitude model (scale
        length = altitude, ``sigma_w = 0.1 W_20``) is not implemented: give ``sigma`` there.
    severity
        ``"light"``, ``"moderate"`` or ``"severe"`` (exceedance probabilities 1e-2, 1e-3,
        1e-5).
    """
    if severity not in SEVERITIES:
        raise ValueError(f"severity = {severity!r}: allowed values are "
                         + ", ".join(repr(k) for k in SEVERITIES))
    h = float(altitude) / _FT
    if not 2000.0 <= h <= 80000.0:
        raise ValueError(f"altitude = {altitude} m: the medium/high-altitude intensities hold "
                         "from 609.6 m (2000 ft) to 24384 m (80000 ft); give sigma (m/s) "
                         "instead")
    return float(np.interp(h, _POE_ALT_FT, _POE[SEVERITIES[severity]]) * _FT)


def isa_altitude(density: float) -> float:
    """The ISA altitude (m) of an air density, troposphere and lower stratosphere (to 20 km).

    Parameters
    ----------
    density
        Air density (kg/m^3), 0.0889 to 1.225.
    """
    rho0, t0, lapse, g, r = 1.225, 288.15, 0.0065, 9.80665, 287.05287
    rho11 = rho0 * (1.0 - lapse * 11000.0 / t0) ** (g / (r * lapse) - 1.0)
    if not 0.0889 <= density <= rho0 + 1e-9:
        raise ValueError(f"density = {density} kg/m^3: outside the ISA range 0.0889-1.225 "
                         "(0-20 km)")
    if density >= rho11:
        return float(t0 / lapse * (1.0 - (density / rho0) ** (1.0 / (g / (r * lapse) - 1.0))))
    t11 = t0 - lapse * 11000.0
    return float(11000.0 - r * t11 / g * np.log(density / rho11))


def turbulence_spectrum(omega: np.ndarray, sigma: float, length_scale: float,
                        kind: str = "von_karman") -> np.ndarray:
    """One-sided spatial power spectral density ``Phi_w(Omega)`` of the vertical component,
    ``(m/s)^2 / (rad/m)``; ``int_0^inf Phi_w dOmega = sigma^2``.

    Parameters
    ----------
    omega
        Spatial frequencies ``Omega = omega / V`` (rad/m).
    sigma
        Intensity (m/s).
    length_scale
        Scale length ``L_w`` (m).
    kind
        ``"von_karman"`` or ``"dryden"``.
    """
    if kind not in TURBULENCE_KINDS:
        raise ValueError(f"turbulence kind = {kind!r}: allowed values are "
                         + ", ".join(repr(k) for k in TURBULENCE_KINDS))
    x = np.asarray(omega, dtype=float) * length_scale
    if kind == "dryden":
        return sigma ** 2 * length_scale / np.pi * (1 + 3 * x ** 2) / (1 + x ** 2) ** 2
    a = (1.339 * x) ** 2
    return sigma ** 2 * length_scale / np.pi * (1 + 8.0 / 3.0 * a) / (1 + a) ** (11.0 / 6.0)


def turbulence(kind: str, sigma: float, distance: float, spacing: float, *,
               length_scale: float | None = None, seed: int = 0, front: float = 0.0,
               ramp: float = 0.0) -> SampledGust:
    """A seeded realisation of continuous turbulence along the flight path (spanwise uniform).

    Spectral synthesis: complex Gaussian Fourier coefficients of variance ``2 Phi_w dOmega``
    on a record at least 200 scale lengths long (so that the realisation is a stretch of the
    stationary process, with its full low-frequency content: the record's ensemble variance is
    within 0.5 % of ``sigma^2``), of which the first ``distance`` is kept. A short stretch has
    a sample RMS that scatters about ``sigma`` (a turbulence scale of 762 m is 5.4 s of flight
    at 140 m/s); average several seeds for statistics.

    Parameters
    ----------
    kind
        ``"von_karman"`` or ``"dryden"`` (:func:`turbulence_spectrum`).
    sigma
        Intensity ``sigma_w`` (m/s), e.g. :func:`turbulence_intensity`.
    distance
        Length of the field to keep (m): ``V`` times the simulated time plus the wing's chord.
    spacing
        Sample spacing (m), at most the distance flown in a time step.
    length_scale
        ``L_w`` (m); default :data:`VON_KARMAN_LENGTH` or :data:`DRYDEN_LENGTH`.
    seed
        Seed of the random generator (``numpy.random.default_rng``).
    front
        x of the field's start at ``t = 0`` (m), e.g. the wing's leading edge.
    ramp
        Length (m) over which the field is faded in by a half cosine (0: it starts at full
        strength at the front).

    Returns
    -------
    SampledGust
        ``shape = kind``, ``info`` with the intensity, scale length, seed and spacing.
    """
    if kind not in TURBULENCE_KINDS:
        raise ValueError(f"turbulence kind = {kind!r}: allowed values are "
                         + ", ".join(repr(k) for k in TURBULENCE_KINDS))
    if not sigma >= 0:
        raise ValueError(f"turbulence: sigma = {sigma}: must be >= 0 (m/s)")
    if not (distance > 0 and spacing > 0):
        raise ValueError(f"turbulence: distance = {distance}, spacing = {spacing}: both must "
                         "be positive (m)")
    if length_scale is None:
        length_scale = VON_KARMAN_LENGTH if kind == "von_karman" else DRYDEN_LENGTH
    if not length_scale > 0:
        raise ValueError(f"turbulence: length_scale = {length_scale}: must be positive (m)")
    keep = int(np.ceil(distance / spacing)) + 1
    n = 1 << int(np.ceil(np.log2(max(2 * keep, 200.0 * length_scale / spacing, 16))))
    n = min(n, 1 << 23)
    n = max(n, 1 << int(np.ceil(np.log2(2 * keep))))
    d_omega = 2.0 * np.pi / (n * spacing)
    k = np.arange(n // 2 + 1)
    phi = turbulence_spectrum(k * d_omega, sigma, length_scale, kind)
    rng = np.random.default_rng(seed)
    coef = np.sqrt(phi * d_omega) * (rng.standard_normal(k.size)
                                     + 1j * rng.standard_normal(k.size))
    coef[0] = 0.0
    coef[-1] = 0.0
    w = np.fft.irfft(coef * (n / 2.0), n)[:keep]
    if ramp > 0:
        xi = np.arange(keep) * spacing
        w = w * np.where(xi < ramp, 0.5 * (1.0 - np.cos(np.pi * xi / ramp)), 1.0)
    return SampledGust(w, float(spacing), float(front), kind,
                       {"sigma_m_s": float(sigma), "length_scale_m": float(length_scale),
                        "seed": int(seed), "spacing_m": float(spacing), "ramp_m": float(ramp),
                        "spanwise": "uniform"})


def von_karman(sigma: float, distance: float, spacing: float, **kwargs: object
               ) -> SampledGust:
    """von Karman turbulence (:func:`turbulence` with ``kind="von_karman"``).

    Parameters
    ----------
    sigma, distance, spacing
        As :func:`turbulence` (m/s, m, m).
    **kwargs
        ``length_scale`` (default 762 m), ``seed``, ``front``, ``ramp``.
    """
    return turbulence("von_karman", sigma, distance, spacing, **kwargs)


def dryden(sigma: float, distance: float, spacing: float, **kwargs: object) -> SampledGust:
    """Dryden turbulence (:func:`turbulence` with ``kind="dryden"``).

    Parameters
    ----------
    sigma, distance, spacing
        As :func:`turbulence` (m/s, m, m).
    **kwargs
        ``length_scale`` (default 533.4 m), ``seed``, ``front``, ``ramp``.
    """
    return turbulence("dryden", sigma, distance, spacing, **kwargs)


def atmosphere_from_case(case: Case) -> Atmosphere:
    """The free stream and the ``[gust]`` of a case.

    Parameters
    ----------
    case
        A case with a ``[flight]`` section (its velocity is the free-stream speed); a missing
        gust length defaults to 1 m (irrelevant for a uniform gust).

    Raises
    ------
    ValueError
        For a structural-only case (no ``[flight]``).
    """
    if case.flight is None:
        raise ValueError(f"{case.source}: a structural-only case has no atmosphere")
    gusts = ()
    if case.gust is not None:
        g = case.gust
        gusts = (VerticalGust(g.shape, g.amplitude, g.length or 1.0, g.front),)
    return Atmosphere(case.flight.velocity, gusts)



def one_minus_cos(u_design: float, length: float, *, lattice: Lattice | None = None,
                  front: float | None = None, delay: float = 0.0,
                  speed: float | None = None) -> VerticalGust:
    """The '1 - cos' design gust of eq 6.11.

    Parameters
    ----------
    u_design
        Design gust velocity ``U_design`` (m/s), the peak vertical velocity, positive up
        (17.07 m/s in thesis section 6.3).
    length
        Gust length ``L_g`` (m).
    lattice
        The undeformed lattice: by default the gust front starts at its most upstream point,
        so the gust enters the wing at ``t = 0``.
    front
        x of the gust front at ``t = 0`` (m); overrides ``lattice``.
    delay
        Time (s) before the front reaches the leading edge (moves the front upstream by
        ``speed * delay``; needs ``speed``).
    speed
        Free-stream speed (m/s), for ``delay``.

    Returns
    -------
    VerticalGust

    Raises
    ------
    ValueError
        ``u_design``, ``front`` or ``delay`` not finite, ``length`` (or the ``speed`` of a
        delay) not finite and ``> 0``.
    """
    _finite(u_design, "one_minus_cos: u_design", "design gust velocity, m/s")
    _finite(length, "one_minus_cos: length", "gust length L_g, m", positive=True)
    if front is not None:
        _finite(front, "one_minus_cos: front", "x of the front at t = 0, m")
    _finite(delay, "one_minus_cos: delay", "s")
    x0 = front if front is not None else (float(lattice.vertices[:, 0].min())
                                          if lattice is not None else 0.0)
    if delay:
        if speed is None:
            raise ValueError("one_minus_cos: a delay needs the free-stream speed")
        _finite(speed, "one_minus_cos: speed", "free-stream speed, m/s", positive=True)
        x0 -= speed * delay
    return VerticalGust("one_minus_cos", float(u_design), float(length), float(x0))


def design_gusts(u_design: float, lengths: Sequence[float], **kwargs: object
                 ) -> tuple[VerticalGust, ...]:
    """A family of '1 - cos' gusts of the same design velocity (e.g. lengths 10-80 m of
    thesis fig 6.6).

    Parameters
    ----------
    u_design
        Design gust velocity ``U_design`` (m/s), positive up.
    lengths
        Gust lengths ``L_g`` (m), one gust each.
    **kwargs
        As :func:`one_minus_cos` (``lattice``, ``front``, ``delay``, ``speed``).
    """
    return tuple(one_minus_cos(u_design, float(length), **kwargs) for length in lengths)


def gust_duration(length: float, speed: float) -> float:
    """Time (s) the gust takes to pass a point: ``L_g / V``.

    Parameters
    ----------
    length
        Gust length ``L_g`` (m).
    speed
        Free-stream speed ``V`` (m/s).
    """
    return float(length) / float(speed)


def gust_input(case: Case, steps: int, x_ref: float,
               gust: VerticalGust | SampledGust | None = None) -> np.ndarray:
    """The gust input of a linear model: ``w/V`` of the case's ``[gust]`` (or of ``gust``) at
    the reference line.

    Parameters
    ----------
    case
        The case (its flight speed and time step, and its ``[gust]``, frozen and convected at
        ``V``).
    steps
        Number of steps; samples ``0..steps`` are returned.
    x_ref
        Streamwise position of the gust reference line (m).
    gust
        A gust field to use instead of the case's ``[gust]``.

    Returns
    -------
    np.ndarray
        ``(steps + 1,)`` nondimensional gust velocity ``w/V`` at ``t = k dt``.
    """
    atm = atmosphere_from_case(case)
    if gust is not None:
        atm = Atmosphere(atm.speed, (gust,))
    v, dt = case.flight.velocity, case.aero.time_step
    pts = np.array([[x_ref, 0.0, 0.0]])
    return np.array([atm(pts, k * dt)[0, 2] for k in range(steps + 1)]) / v
