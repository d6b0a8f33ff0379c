"""Inputs and outputs of the linearised UVLM: kinematic maps, gust lag states, output gains.

Everything here is nondimensional like :class:`~aeroctrl.aero.linear.LinearUVLM` (lengths in
chords, time in ``c/(2V)``, velocities ``nu/V`` and ``zeta'`` per unit nondimensional time,
forces ``/(rho V^2 c^2)``), converting SI geometry (pivots, hinges, reference points) with the
model's :class:`~aeroctrl.scaling.Scaling`.

* :class:`InputMap` ``(9Kz, m)`` maps a few physical inputs to the model's inputs
  ``u = [dzeta'; dzeta; dnu]``: rigid rotation (:func:`rotation_input_map`), translation
  (:func:`translation_input_map`), control-surface rotation about its hinge line
  (:func:`flap_input_map`) and the aerofoil map ``T(1)`` of eqs 4.4-4.7
  (:func:`aerofoil_input_map`: ``[alpha, alpha', h'/c, beta, beta']``).
* :class:`GustLag` -- the lag-operator states of eq 5.6: a vertical gust convected with the
  free stream from a reference line, one delay line per spanwise station.
* :class:`OutputGain` ``(p, 3Kz)`` (+ ``(p, 9Kz)`` on the inputs) from the vertex forces to
  ``CL, CD, CY, CM`` (:func:`coefficient_gain`), total forces or generalised forces.

Sign conventions (DESIGN.md): x downstream, y starboard, z up; rotations right-handed about
their axis, so pitch about +y is nose-up and a flap about its hinge axis (pointing to starboard)
is trailing edge down; plunge ``h`` is positive down as in the thesis (eq 4.5).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..errors import CaseError
from ..lattice import cross3
from .kinematics import FlapHinge
from .linear import LinearUVLM

ZETA_RATE, ZETA, NU = 0, 1, 2  # input blocks of u = [dzeta', dzeta, dnu]


@dataclass(frozen=True)
class InputMap:
    """A map ``u = T v`` from named physical inputs ``v`` to ``[dzeta'; dzeta; dnu]``.

    Attributes
    ----------
    matrix
        ``(9Kz, m)`` sparse.
    names
        ``m`` input names.
    """

    matrix: sp.csr_matrix
    names: tuple[str, ...]

    def __post_init__(self) -> None:
        if len(self.names) != self.matrix.shape[1]:
            raise ValueError(f"InputMap: {len(self.names)} names for {self.matrix.shape[1]} "
                             "columns")

    @property
    def shape(self) -> tuple[int, int]:
        return self.matrix.shape


def stack_inputs(*maps: InputMap) -> InputMap:
    """Side-by-side inputs of several maps."""
    return InputMap(sp.hstack([m.matrix for m in maps], format="csr"),
                    tuple(n for m in maps for n in m.names))


def _column(lm: LinearUVLM, block: int, vertices: np.ndarray, vectors: np.ndarray
            ) -> sp.csr_matrix:
    """One input column: ``vectors`` ``(P, 3)`` at ``vertices`` of input ``block``."""
    rows = (3 * lm.n_vertices * block + 3 * np.asarray(vertices)[:, None]
            + np.arange(3)).ravel()
    return sp.csr_matrix((np.asarray(vectors, float).ravel(), (rows, np.zeros(rows.size, int))),
                         shape=(lm.n_inputs, 1))


def rotation_input_map(lm: LinearUVLM, points: np.ndarray, axes: np.ndarray,
                       vertices: np.ndarray | None = None,
                       names: tuple[str, str] = ("theta", "theta'")) -> InputMap:
    """Small rotation ``theta`` and its rate ``theta'`` about axis lines (eqs 4.5-4.6 in 3-D).

    ``dzeta_q = theta a_q x (zeta0_q - p_q)`` and ``dzeta'_q = theta' a_q x (zeta0_q - p_q)``.

    Parameters
    ----------
    lm
        The linear model (its reference vertices ``zeta0``).
    points
        ``(3,)`` or ``(P, 3)`` a point of the axis (m), per vertex if ``(P, 3)``.
    axes
        ``(3,)`` or ``(P, 3)`` unit axis direction(s).
    vertices
        ``(P,)`` vertices that rotate (default all).
    names
        Names of the angle (rad) and rate (rad per nondimensional time) inputs.
    """
    idx = np.arange(lm.n_vertices) if vertices is None else np.asarray(vertices)
    p = np.broadcast_to(np.asarray(points, float) / lm.scaling.chord, (idx.size, 3))
    a = np.broadcast_to(np.asarray(axes, float), (idx.size, 3))
    arm = cross3(a / np.linalg.norm(a, axis=1)[:, None], lm.zeta0[idx] - p)
    cols = [_column(lm, ZETA, idx, arm), _column(lm, ZETA_RATE, idx, arm)]
    return InputMap(sp.hstack(cols, format="csr"), tuple(names))


def translation_input_map(lm: LinearUVLM, direction: Sequence[float] = (0.0, 0.0, -1.0),
                          names: tuple[str, str] = ("h/c", "h'/c"),
                          vertices: np.ndarray | None = None) -> InputMap:
    """Translation ``h`` along ``direction`` and its rate, both per chord (default: plunge
    positive down, thesis eq 4.5): ``dzeta = (h/c) d``, ``dzeta' = (h'/c) d``.

    Parameters
    ----------
    lm
        The linear model.
    direction
        ``(3,)`` direction ``d`` of positive ``h``, any length (normalised here); default
        ``-z`` (down).
    names
        Names of the displacement (chords) and rate (chords per nondimensional time) inputs.
    vertices
        ``(P,)`` vertices that translate (default all).
    """
    idx = np.arange(lm.n_vertices) if vertices is None else np.asarray(vertices)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    vec = np.tile(d, (idx.size, 1))
    return InputMap(sp.hstack([_column(lm, ZETA, idx, vec), _column(lm, ZETA_RATE, idx, vec)],
                              format="csr"), tuple(names))


def flap_input_map(lm: LinearUVLM, hinge: FlapHinge, name: str = "beta") -> InputMap:
    """Control-surface deflection ``beta`` (rad, trailing edge down) and rate ``beta'`` about its
    hinge line.

    Parameters
    ----------
    lm
        The linear model.
    hinge
        Vertices, hinge points (m) and axes of the flap
        (:func:`~aeroctrl.aero.kinematics.flap_hinge`, SI geometry).
    name
        Name of the deflection input; the rate is ``name + "'"`` (rad per nondimensional
        time).
    """
    return rotation_input_map(lm, hinge.points, hinge.axes, hinge.vertices,
                              (name, name + "'"))


def aerofoil_input_map(lm: LinearUVLM, pivot: Sequence[float],
                       hinge: FlapHinge | None = None) -> InputMap:
    """The aerofoil map ``T(1)`` of eqs 4.4-4.7: inputs ``[alpha, alpha', h'/c, beta, beta']``.

    Pitch ``alpha`` (rad, nose-up) about the spanwise line through ``pivot`` (m, e.g. the
    elastic axis ``x_ea``), plunge rate ``h'/c`` (positive down) and, with a ``hinge``, the flap
    ``beta`` (rad, trailing edge down) about its hinge ``x_fh``. Rates are per nondimensional
    time ``c/(2V)``. Without a hinge the map has the first three columns.

    Parameters
    ----------
    lm
        The linear model.
    pivot
        ``(3,)`` a point of the pitch axis (m); the axis is parallel to +y.
    hinge
        The flap's hinge (:func:`~aeroctrl.aero.kinematics.flap_hinge`), or ``None``.
    """
    pitch = rotation_input_map(lm, pivot, (0.0, 1.0, 0.0), names=("alpha", "alpha'"))
    plunge = translation_input_map(lm, names=("h/c", "h'/c"))
    plunge = InputMap(plunge.matrix[:, 1:], ("h'/c",))
    maps = [pitch, plunge] + ([flap_input_map(lm, hinge)] if hinge is not None else [])
    return stack_inputs(*maps)


def atmosphere_input_map(lm: LinearUVLM, direction: Sequence[float] = (0.0, 0.0, 1.0),
                         name: str = "w/V") -> InputMap:
    """A uniform atmospheric velocity ``w/V`` along ``direction`` at every vertex.

    Parameters
    ----------
    lm
        The linear model.
    direction
        ``(3,)`` direction of positive ``w``, any length (normalised here); default +z (up).
    name
        Name of the input.
    """
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    idx = np.arange(lm.n_vertices)
    return InputMap(_column(lm, NU, idx, np.tile(d, (idx.size, 1))), (name,))


# --- gust lag states (eq 5.6) -------------------------------------------------------------------
@dataclass(frozen=True)
class GustLag:
    """Delay-line states of a gust convected with the free stream (thesis eq 5.6).

    A vertical gust ``w(t, y)`` is given at a reference line ``x = x_ref`` at each spanwise
    station; it reaches a vertex at ``x`` after ``tau = 2 (x - x_ref)/(c dt)`` steps (frozen,
    convected at ``V``). Each station carries the states ``g_j[n] = w[n - j]``, ``j = 0..L``,
    with ``g_0[n+1] = w[n+1]`` (the inputs of the linear UVLM act at ``n + 1``) and
    ``g_j[n+1] = g_(j-1)[n]``. The velocity at a vertex interpolates in the delay (``tau`` need
    not be a whole number of steps: the vortex lattice sits a quarter panel aft of the panels)
    as :func:`delay_weights` says (``interpolation``: linear, eq 5.6, or 4-point Lagrange
    cubic), and linearly in span between stations (constant beyond the end stations).

    Attributes
    ----------
    shift
        ``(J, J)`` sparse state propagation.
    input
        ``(J, ns)`` sparse input matrix (gust ``w/V`` at each station).
    to_inputs
        ``(9Kz, J)`` sparse map from the states to the model's inputs (the ``dnu`` block).
    lag
        ``(J,)`` delay of each state (steps).
    station
        ``(J,)`` station of each state.
    stations
        ``(ns,)`` spanwise station positions ``y`` (m).
    x_ref
        Reference line (m).
    delays
        ``(Kz,)`` delay of each vertex (steps).
    names
        One input name per station.
    interpolation
        Interpolation in the delay, one of :data:`GUST_INTERPOLATIONS`.
    """

    shift: sp.csr_matrix
    input: sp.csr_matrix
    to_inputs: sp.csr_matrix
    lag: np.ndarray
    station: np.ndarray
    stations: np.ndarray
    x_ref: float
    delays: np.ndarray
    names: tuple[str, ...]
    interpolation: str = "linear"

    @property
    def n_states(self) -> int:
        return self.shift.shape[0]

    @property
    def n_stations(self) -> int:
        return self.input.shape[1]

    def input_response(self, z: complex) -> np.ndarray:
        """Model inputs per unit gust at each station (``g_j = z^-j w``) -- the
        ``input_response`` of :meth:`LinearUVLM.frequency_response`.

        Parameters
        ----------
        z
            Complex shift ``z = exp(i k dt)``.

        Returns
        -------
        numpy.ndarray
            ``(9Kz, ns)`` complex.
        """
        g = sp.csr_matrix((z ** (-self.lag.astype(float)), (np.arange(self.lag.size),
                                                            self.station)),
                          shape=(self.n_states, self.n_stations))
        return (self.to_inputs @ g).toarray()


def leading_edge(lm: LinearUVLM) -> float:
    """Most upstream x (m) of the panels' leading edges, estimated from the first two vortex
    rows (exact for uniform chordwise spacing: the first vortex row is a quarter panel aft).

    Parameters
    ----------
    lm
        The linear model (its reference vertices).
    """
    xs = []
    for s in lm.uvlm.lattice.surfaces:
        g = lm.zeta0[s.vertex_offset:s.vertex_offset + s.vertices].reshape(s.m + 1, s.n + 1, 3)
        xs.append((g[0, :, 0] - 0.25 * (g[1, :, 0] - g[0, :, 0])).min())
    return float(min(xs) * lm.scaling.chord)


GUST_INTERPOLATIONS = ("linear", "cubic")


def _check_interpolation(interpolation: str) -> None:
    if interpolation not in GUST_INTERPOLATIONS:
        raise CaseError(f"gust_interpolation = {interpolation!r}: allowed values are "
                        f"{', '.join(GUST_INTERPOLATIONS)}")


def delay_line_length(tau_max: float, interpolation: str = "linear") -> int:
    """States per station of a delay line reaching a delay ``tau_max`` (steps).

    Linear interpolation takes ``g_p, g_(p+1)`` (``p = floor(tau)``): ``floor(tau_max) + 2``
    states; the cubic takes ``g_(p-1) .. g_(p+2)``: one more, and at least four.

    Parameters
    ----------
    tau_max
        Largest delay (steps, >= 0).
    interpolation
        One of :data:`GUST_INTERPOLATIONS`.
    """
    _check_interpolation(interpolation)
    p = int(np.floor(tau_max))
    return p + 2 if interpolation == "linear" else max(p + 3, 4)


def delay_weights(tau: np.ndarray, interpolation: str = "linear"
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Weights of the delay-line states that interpolate ``w(t_n - tau dt)`` from the samples
    ``g_j[n] = w[n - j]``.

    * ``"linear"`` (thesis eq 5.6): ``(1 - f) g_p + f g_(p+1)``, ``p = floor(tau)``,
      ``f = tau - p``.  For ``w = e^(i omega t)`` the error is at most ``theta^2 f (1 - f) / 2``
      of the amplitude, ``theta = omega dt`` (``theta^2 / 8`` at mid-sample).
    * ``"cubic"``: the 4-point Lagrange interpolant through ``g_(p-1) .. g_(p+2)`` (centred on
      the interval, exact for cubics in time, error O(theta^4)); where ``tau < 1`` the state
      ``g_(-1)`` would be the next step's input, which a causal line does not have, and the
      stencil is the one-sided ``g_0 .. g_3``.  With ``x`` the delay measured from the
      stencil's first state and ``x_i`` its four nodes, the error for ``e^(i omega t)`` is at
      most ``theta^4 |prod_i (x - x_i)| / 24`` of the amplitude (Hermite-Genocchi: the
      divided difference of ``e^(i theta x)`` is bounded by ``theta^4 / 4!``), so
      ``3 theta^4 / 128`` at mid-sample of a centred stencil (its largest) and at most
      ``theta^4 / 24`` in the one-sided interval ``tau < 1`` (``prod = u (u + 2)``,
      ``u = x^2 - 3x``: largest ``1`` at ``x = (3 - sqrt 5) / 2``).  Lagrange rather than a
      Hermite (Catmull-Rom) cubic, whose finite-difference slopes make it O(theta^3), or a
      B-spline, which needs a recursive prefilter (more states) to interpolate.

    Parameters
    ----------
    tau
        ``(Kz,)`` delays (steps, >= 0).
    interpolation
        One of :data:`GUST_INTERPOLATIONS`.

    Returns
    -------
    tuple of numpy.ndarray
        ``first (Kz,)`` int, the stencil's first lag, and ``weights (Kz, 2)`` (linear) or
        ``(Kz, 4)`` (cubic) of the lags ``first, first + 1, ...``.
    """
    _check_interpolation(interpolation)
    tau = np.asarray(tau, float)
    p = np.floor(tau).astype(int)
    if interpolation == "linear":
        fr = tau - p
        return p, np.stack([1.0 - fr, fr], axis=1)
    first = np.maximum(p - 1, 0)
    x = tau - first
    w = np.stack([-(x - 1.0) * (x - 2.0) * (x - 3.0) / 6.0, x * (x - 2.0) * (x - 3.0) / 2.0,
                  -x * (x - 1.0) * (x - 3.0) / 2.0, x * (x - 1.0) * (x - 2.0) / 6.0], axis=1)
    return first, w


def delay_error_bound(theta: float, tau: np.ndarray, interpolation: str = "linear"
                      ) -> np.ndarray:
    """Closed-form bound of :func:`delay_weights`' error for a sinusoid, per unit amplitude.

    Parameters
    ----------
    theta
        ``omega dt`` (rad per step).
    tau
        ``(Kz,)`` delays (steps).
    interpolation
        One of :data:`GUST_INTERPOLATIONS`.

    Returns
    -------
    numpy.ndarray
        ``(Kz,)`` bounds of ``|interpolated - e^(-i theta tau)|`` (-): ``theta^2 f (1 - f)/2``
        (linear) or ``theta^4 |prod (x - x_i)| / 24`` (cubic), tight as ``theta -> 0``.
    """
    first, _ = delay_weights(tau, interpolation)
    x = np.asarray(tau, float) - first
    if interpolation == "linear":
        return theta ** 2 * x * (1.0 - x) / 2.0
    return theta ** 4 * np.abs(x * (x - 1.0) * (x - 2.0) * (x - 3.0)) / 24.0


def gust_lag(lm: LinearUVLM, x_ref: float | None = None,
             stations: Sequence[float] | None = None,
             direction: Sequence[float] = (0.0, 0.0, 1.0),
             interpolation: str = "linear") -> GustLag:
    """The gust lag states of eq 5.6 for a linear model.

    Parameters
    ----------
    lm
        The linear model.
    x_ref
        Gust reference line (m); default the leading edge (:func:`leading_edge`), so that the
        input is the gust at the leading edge as in thesis fig 5.7(e).
    stations
        Spanwise stations ``y`` (m), each with its own gust input; default one station (the same
        gust across the span).
    direction
        Direction of the gust velocity (default vertical, up).
    interpolation
        Interpolation in the delay (:func:`delay_weights`): ``"linear"`` (default, eq 5.6) or
        ``"cubic"`` (4-point Lagrange, one more state per station).

    Raises
    ------
    CaseError
        ``interpolation`` not one of :data:`GUST_INTERPOLATIONS` (one line).
    ValueError
        ``x_ref`` downstream of vertices.
    """
    _check_interpolation(interpolation)
    x_ref = leading_edge(lm) if x_ref is None else float(x_ref)
    c, dt = lm.scaling.chord, lm.dt
    tau = 2.0 * (lm.zeta0[:, 0] - x_ref / c) / dt
    if tau.min() < -1e-9:
        raise ValueError(f"gust reference line x_ref = {x_ref} m lies downstream of vertices "
                         f"(up to {-tau.min() * dt * c / 2:.3g} m): the gust must start upstream")
    tau = np.maximum(tau, 0.0)
    y = lm.zeta0[:, 1] * c
    st = np.array([0.0] if stations is None else sorted(stations), dtype=float)
    ns, kz = st.size, lm.n_vertices
    lags = delay_line_length(tau.max(), interpolation)
    j = np.tile(np.arange(lags), ns)
    station = np.repeat(np.arange(ns), lags)
    nstate = lags * ns
    first = np.nonzero(j > 0)[0]
    shift = sp.csr_matrix((np.ones(first.size), (first, first - 1)), shape=(nstate, nstate))
    inp = sp.csr_matrix((np.ones(ns), (np.arange(ns) * lags, np.arange(ns))), shape=(nstate, ns))
    # spanwise weights (ns stations) and delay weights (a stencil of lags) of each vertex
    if ns == 1:
        sw = [(np.zeros(kz, int), np.ones(kz))]
    else:
        k = np.clip(np.searchsorted(st, y) - 1, 0, ns - 2)
        f = np.clip((y - st[k]) / (st[k + 1] - st[k]), 0.0, 1.0)
        sw = [(k, 1.0 - f), (k + 1, f)]
    p, lw = delay_weights(tau, interpolation)
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    rows, cols, vals = [], [], []
    for s_idx, s_w in sw:
        for lag_off in range(lw.shape[1]):
            w = s_w * lw[:, lag_off]
            for comp in range(3):
                if d[comp] == 0.0:
                    continue
                rows.append(6 * kz + 3 * np.arange(kz) + comp)
                cols.append(s_idx * lags + p + lag_off)
                vals.append(w * d[comp])
    to_inputs = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                      np.concatenate(cols))),
                              shape=(lm.n_inputs, nstate))
    names = tuple(f"gust w/V at y={s:.4g}" for s in st) if ns > 1 else ("gust w/V",)
    return GustLag(shift, inp, to_inputs, j, station, st, x_ref, tau, names, interpolation)


# --- outputs ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OutputGain:
    """Outputs ``y = F dfa + U u`` from the vertex forces ``dfa`` and the inputs ``u``.

    Attributes
    ----------
    forces
        ``(p, 3Kz)`` gain on the nondimensional vertex forces.
    inputs
        ``(p, 9Kz)`` gain on the inputs (moment arms of the reference forces), or ``None``.
    names
        ``p`` output names.
    """

    forces: np.ndarray | sp.csr_matrix
    inputs: sp.csr_matrix | None
    names: tuple[str, ...]


def coefficient_gain(lm: LinearUVLM, area: float, chord: float | None = None,
                     moment_reference: Sequence[float] = (0.0, 0.0, 0.0),
                     stream: Sequence[float] = (1.0, 0.0, 0.0),
                     names: Sequence[str] = ("CL", "CD", "CY", "CM")) -> OutputGain:
    """Perturbations of the force and moment coefficients (as
    :func:`~aeroctrl.aero.forces.coefficients`).

    ``CD`` along ``stream``, ``CL`` along z made normal to it, ``CY`` along y, all ``/(q S)``;
    ``CM`` the moment about +y (nose-up) about ``moment_reference`` ``/(q S c)``, including the
    arm of the reference forces, ``dM = sum (r0 x dfa + dzeta x fa0)``. ``q = rho V^2 / 2`` of
    the model's scaling.

    Parameters
    ----------
    lm
        The linear model.
    area
        Reference area ``S`` (m^2).
    chord
        Moment reference length (m); default the scaling's chord.
    moment_reference
        Moment reference point (m).
    stream
        Free-stream direction.
    names
        Which coefficients, in order, from ``CL, CD, CY, CM``.
    """
    sc = lm.scaling
    chord = sc.chord if chord is None else chord
    q = 0.5 * sc.density * sc.velocity**2
    k_f = sc.force / (q * area)
    e_d = np.asarray(stream, float) / np.linalg.norm(stream)
    e_l = np.array([0.0, 0.0, 1.0]) - e_d[2] * e_d
    e_l /= np.linalg.norm(e_l)
    e_y = np.array([0.0, 1.0, 0.0])
    kz = lm.n_vertices
    arm = lm.zeta0 - np.asarray(moment_reference, float) / sc.chord
    k_m = sc.force * sc.chord / (q * area * chord)
    rows_f, rows_u = [], []
    for name in names:
        u_row = np.zeros(lm.n_inputs)
        if name == "CL":
            f_row = k_f * np.tile(e_l, kz)
        elif name == "CD":
            f_row = k_f * np.tile(e_d, kz)
        elif name == "CY":
            f_row = k_f * np.tile(e_y, kz)
        elif name == "CM":
            f_row = k_m * cross3(e_y, arm).ravel()  # e_y . (r x f) = f . (e_y x r)
            u_row[3 * kz:6 * kz] = k_m * cross3(lm.forces0, e_y).ravel()
        else:
            raise ValueError(f"coefficient {name!r}: allowed values are CL, CD, CY, CM")
        rows_f.append(f_row)
        rows_u.append(u_row)
    return OutputGain(np.array(rows_f), sp.csr_matrix(np.array(rows_u)), tuple(names))


def total_force_gain(lm: LinearUVLM) -> OutputGain:
    """The nondimensional resultant force ``sum_q dfa_q`` ``(3,)`` (x, y, z).

    Parameters
    ----------
    lm
        The linear model.
    """
    return OutputGain(np.tile(np.eye(3), lm.n_vertices), None, ("Fx", "Fy", "Fz"))


def generalised_force_gain(lm: LinearUVLM, modes: np.ndarray,
                           names: Sequence[str] | None = None) -> OutputGain:
    """Generalised forces ``Q = Phi^T dfa`` of mode shapes (eq 5.7), nondimensional.

    Parameters
    ----------
    lm
        The linear model.
    modes
        ``(3Kz, r)`` mode shapes ``Phi``: vertex displacements (chords) per unit generalised
        coordinate, vertex-major x y z.
    names
        ``r`` output names; default ``Q1..Qr``.
    """
    phi = np.asarray(modes, float)
    if phi.shape[0] != 3 * lm.n_vertices:
        raise ValueError(f"modes have {phi.shape[0]} rows, expected 3Kz = {3 * lm.n_vertices}")
    names = tuple(names) if names is not None else tuple(f"Q{i + 1}" for i in range(phi.shape[1]))
    return OutputGain(phi.T.copy(), None, names)
