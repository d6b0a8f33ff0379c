"""Interpolation of the gust delay line in the delay (aeroctrl.aero.linear_maps.delay_weights):
linear (thesis eq 5.6) and 4-point Lagrange cubic, against closed forms.

For a sinusoid ``w = e^(i theta n)`` (``theta = omega dt``) a vertex at delay ``tau`` should
see ``e^(i theta (n - tau))``.  At mid-sample the interpolants have exact closed forms: linear
``cos(theta / 2)`` (error ``1 - cos(theta / 2) ~ theta^2 / 8``), centred cubic (weights
``(-1, 9, 9, -1) / 16``) ``(9 cos(theta / 2) - cos(3 theta / 2)) / 8`` (error
``~ 3 theta^4 / 128``).  Elsewhere the error is bounded by the Lagrange remainder through the
Hermite-Genocchi formula (valid for complex functions): ``theta^2 f (1 - f) / 2`` (linear),
``theta^4 |prod (x - x_i)| / 24`` (cubic), tight as ``theta -> 0``.  Tolerances: the closed
forms and bounds are exact, so the measured errors are held to them within round-off
(``1e-12`` absolute on unit amplitudes); the lower bounds are the bounds' own limits (the
``cos(theta / 2)`` of sampling a sinusoid's peak, and the ``1 - O(theta)`` of a bound's
tightness at ``theta = 0.02``).
"""

import numpy as np
import pytest
import scipy.sparse as sp

from aeroctrl.aero import linear_maps as io
from aeroctrl.errors import CaseError

from .test_linear import aerofoil, wing  # noqa: F401  (fixtures)

ROUND = 1e-12  # absolute, on unit amplitudes: round-off of a few sparse products


def _vertex_history(lm, gust, w: np.ndarray) -> np.ndarray:
    """Vertical ``w/V`` at every vertex ``(n, Kz)`` of a gust-only linear UVLM fed ``w``."""
    model = lm.lti(io.InputMap(sp.csr_matrix((lm.n_inputs, 0)), ()),
                   np.zeros((0, lm.n_outputs)), gust)
    _, x = model.simulate(w[:, None])
    return (gust.to_inputs @ x[:, lm.n_states:].T).T[:, 6 * lm.n_vertices + 2::3]


@pytest.mark.parametrize("theta", [0.2, 0.5])
def test_mid_sample_error_of_a_sinusoid_is_the_closed_form(aerofoil, theta):  # noqa: F811
    """The aerofoil (6 chordwise panels) with its gust reference line a quarter panel upstream
    of the leading edge: the vortex rows sit at delays ``i + 1/2``.  Fed ``sin(theta n)``,
    each row's vertical velocity after the line has filled misses ``sin(theta (n - tau))`` by
    at most the closed form and by at least ``cos(theta / 2)`` of it (the samples' nearest
    approach to the error's peak): linear ``1 - cos(theta / 2)`` (0.50 % / 3.1 % of the
    amplitude at theta = 0.2 / 0.5); cubic, centred rows, ``1 - (9 cos(theta / 2)
    - cos(3 theta / 2)) / 8`` (3.7e-5 / 1.5e-3); cubic, the first row (``tau = 1/2 < 1``, the
    one-sided stencil ``g_0 .. g_3``, weights ``(5, 15, -5, 1) / 16``) the modulus of its
    complex error (the theta^4 bound ``theta^4 (15/16) / 24``)."""
    case, _, _, lm = aerofoil
    c = case.aero.reference_chord
    n_steps = 400
    w = np.sin(theta * np.arange(n_steps))
    w[0] = 0.0  # the line starts empty: sin(0) = 0 anyway
    exact_lin = 1.0 - np.cos(theta / 2)
    exact_cub = 1.0 - (9 * np.cos(theta / 2) - np.cos(3 * theta / 2)) / 8
    one_sided = abs(np.dot([5, 15, -5, 1], np.exp(-1j * theta * (np.arange(4) - 0.5))) / 16
                    - 1.0)
    assert exact_lin == pytest.approx(theta ** 2 / 8, rel=theta ** 2 / 12)
    assert exact_cub == pytest.approx(3 * theta ** 4 / 128, rel=theta ** 2)
    assert one_sided < theta ** 4 * (15 / 16) / 24 * (1 + theta)
    for kind in io.GUST_INTERPOLATIONS:
        g = io.gust_lag(lm, x_ref=-0.25 * c / 6, interpolation=kind)
        np.testing.assert_allclose(g.delays, np.repeat(np.arange(7), 2) + 0.5, atol=1e-12)
        nu = _vertex_history(lm, g, w)
        start = g.n_states + 1
        n = np.arange(n_steps)[start:, None]
        err = np.abs(nu[start:] - np.sin(theta * (n - g.delays[None, :]))).max(axis=0)
        if kind == "linear":
            expect = np.full(err.size, exact_lin)
        else:
            expect = np.where(g.delays < 1.0, one_sided, exact_cub)
        assert np.all(err <= expect + ROUND), (kind, err / expect)
        assert np.all(err >= np.cos(theta / 2) * expect - ROUND), (kind, err / expect)


def test_cubic_is_exact_for_cubic_histories(aerofoil):  # noqa: F811
    """A cubic polynomial history is interpolated exactly by the cubic line (every vertex, both
    stencils), to round-off relative to its size (1e-12), once every stencil node is a real
    sample; the linear line is exact only for straight lines (its miss of the cubic is the
    ``f (1 - f) / 2`` of the second difference, far above round-off)."""
    case, _, _, lm = aerofoil
    n_steps = 60

    def p(t):
        return 1e-3 * (t ** 3 - 40.0 * t ** 2 + 7.0 * t)

    w = p(np.arange(n_steps, dtype=float))
    w[0] = 0.0
    for kind in io.GUST_INTERPOLATIONS:
        g = io.gust_lag(lm, x_ref=-0.1 * case.aero.reference_chord / 6, interpolation=kind)
        nu = _vertex_history(lm, g, w)
        n = np.arange(n_steps)[g.n_states + 1:, None]
        err = np.abs(nu[g.n_states + 1:] - p(n - g.delays[None, :])).max()
        scale = np.abs(w).max()
        if kind == "cubic":
            assert err < 1e-12 * scale, err / scale
        else:
            assert err > 1e-4 * scale, err / scale


@pytest.mark.parametrize("stations", [None, [0.0, 1.5, 3.0]])
def test_cubic_frequency_response_against_the_exact_delay(wing, stations):  # noqa: F811
    """The swept wing (3 x 4 panels, 20 deg sweep: delays 0 ... 4.7 steps, most of them
    fractional): the lag line's response per unit gust at each vertex against the exact delay
    ``e^(-i theta tau)``, at theta = 0.02 ... 1.0 (the Nyquist is pi).  The error is within the
    closed-form bound of :func:`delay_error_bound` at every vertex (the cubic's
    ``theta^4 |prod (x - x_i)| / 24``, the linear's ``theta^2 f (1 - f) / 2``) and at
    theta = 0.02 it attains it within 2 % where the bound is not negligible (its tightness
    as theta -> 0); at theta = 0.2 the cubic's largest error is below the linear's by the
    bounds' ratio (``> 60`` overall, ``> 120`` where ``tau >= 1``: the one-sided stencil's
    bound is 1.8 times the centred one's).  The response is the transfer function of the
    line's own state-space matrices, to round-off; with stations the spanwise weights are
    unchanged."""
    case, _, _, lm = wing
    kz = lm.n_vertices
    worst = {}
    for kind in io.GUST_INTERPOLATIONS:
        g = io.gust_lag(lm, stations=stations, interpolation=kind)
        assert g.interpolation == kind
        spanwise = g.input_response(1.0)[6 * kz + 2::3]  # z = 1: the spanwise weights only
        if stations is None:
            np.testing.assert_allclose(spanwise[:, 0], 1.0, atol=ROUND)
        else:
            y = lm.zeta0[:, 1] * case.scaling.chord
            k = np.clip(np.searchsorted(stations, y) - 1, 0, len(stations) - 2)
            f = (y - np.asarray(stations)[k]) / (np.asarray(stations)[k + 1]
                                                 - np.asarray(stations)[k])
            np.testing.assert_allclose(spanwise[np.arange(kz), k], 1.0 - f, atol=ROUND)
        weight = spanwise.sum(axis=1)
        for theta in (0.02, 0.2, 1.0):
            z = np.exp(1j * theta)
            resp = g.input_response(z)
            direct = g.to_inputs @ np.linalg.solve(z * np.eye(g.n_states) - g.shift.toarray(),
                                                   z * g.input.toarray())
            assert np.abs(resp - direct).max() < ROUND
            got = resp[6 * kz + 2::3].sum(axis=1)
            err = np.abs(got - weight * np.exp(-1j * theta * g.delays))
            bound = io.delay_error_bound(theta, g.delays, kind)
            assert np.all(err <= bound * (1 + 1e-9) + ROUND), (kind, theta)
            if theta == 0.02:
                big = bound > 1e-2 * bound.max()
                assert big.sum() > kz // 2
                assert np.all(err[big] >= 0.98 * bound[big]), (kind, (err / bound)[big].min())
            worst[kind, theta] = err.max()
            worst[kind, theta, "centred"] = err[g.delays >= 1.0].max()
    # theta = 0.2: the bounds' ratio is 3 / theta^2 = 75 where tau < 1 (one-sided stencil) and
    # 16 / (3 theta^2) = 133 elsewhere; measured 82 and 134
    assert worst["cubic", 0.2] < worst["linear", 0.2] / 60, worst
    assert worst["cubic", 0.2, "centred"] < worst["linear", 0.2, "centred"] / 120, worst
    g_lin = io.gust_lag(lm, interpolation="linear")
    g_cub = io.gust_lag(lm, interpolation="cubic")
    assert g_cub.n_states == g_lin.n_states + 1 == int(np.floor(g_lin.delays.max())) + 3


def test_weights_and_line_length():
    """Weights at chosen delays (exact values): whole steps take one state; the cubic's
    mid-sample weights are ``(-1, 9, 9, -1) / 16`` from ``p - 1``, below one step the
    one-sided ``(5, 15, -5, 1) / 16`` from 0; they sum to one.  The line's length: linear
    ``floor(tau_max) + 2``, cubic one more and at least four."""
    tau = np.array([0.0, 0.5, 1.0, 2.5, 3.0])
    first, w = io.delay_weights(tau, "linear")
    np.testing.assert_array_equal(first, [0, 0, 1, 2, 3])
    np.testing.assert_array_equal(w, [[1, 0], [0.5, 0.5], [1, 0], [0.5, 0.5], [1, 0]])
    first, w = io.delay_weights(tau, "cubic")
    np.testing.assert_array_equal(first, [0, 0, 0, 1, 2])
    np.testing.assert_allclose(w, np.array([[16, 0, 0, 0], [5, 15, -5, 1], [0, 16, 0, 0],
                                            [-1, 9, 9, -1], [0, 16, 0, 0]]) / 16, atol=1e-15)
    assert io.delay_line_length(4.7, "linear") == 6 and io.delay_line_length(4.7, "cubic") == 7
    assert io.delay_line_length(0.3, "cubic") == 4


def test_bad_interpolation_is_one_clear_error(wing):  # noqa: F811
    """An unknown interpolation names the key and the allowed values in one line."""
    lm = wing[3]
    msg = r"^gust_interpolation = 'spline': allowed values are linear, cubic$"
    with pytest.raises(CaseError, match=msg):
        io.gust_lag(lm, interpolation="spline")
    with pytest.raises(CaseError, match=msg):
        io.delay_weights(np.zeros(3), "spline")


def test_aerodynamic_gust_frequency_response_against_the_exact_delay(wing):  # noqa: F811
    """The swept wing's total force per unit gust (``total_force_gain``: its three
    components, the lift the z one) from the structured frequency response, with the delay
    line's input against the exact delays ``e^(-i theta tau)`` at every vertex: within
    ``|T| bound``, ``T (p, Kz)`` the forces per unit vertical velocity at each vertex (the
    same frequency response, one vertex at a time) and ``bound`` the line's closed-form bound
    per vertex; at theta = 0.1 / 0.3 the cubic's relative error of the lift is below the
    linear's by more than 150 / 20, half the smaller of the bounds' ratios (``16 / (3
    theta^2)`` where ``tau >= 1``, ``3 / theta^2`` below: 533 or 300 / 59 or 33; measured
    558 / 61)."""
    case, _, _, lm = wing
    kz = lm.n_vertices
    out = io.total_force_gain(lm)
    per_vertex = sp.csr_matrix((np.ones(kz), (6 * kz + 3 * np.arange(kz) + 2, np.arange(kz))),
                               shape=(lm.n_inputs, kz))
    ratio = {}
    for theta in (0.1, 0.3):
        k = theta / lm.dt
        t = lm.frequency_response(k, per_vertex, out)[:, :, 0]  # (3, Kz)
        z = np.exp(1j * theta)
        errs = {}
        for kind in io.GUST_INTERPOLATIONS:
            g = io.gust_lag(lm, interpolation=kind)
            h = lm.frequency_response(k, None, out, g.input_response)[:, 0, 0]
            u = g.input_response(z)[6 * kz + 2::3, 0]
            assert np.abs(h - t @ u).max() < 1e-10 * np.abs(h).max()  # linearity, round-off
            exact = t @ np.exp(-1j * theta * g.delays)
            err = np.abs(h - exact)
            assert np.all(err <= np.abs(t) @ io.delay_error_bound(theta, g.delays, kind)
                          * (1 + 1e-9) + 1e-12 * np.abs(exact).max()), (kind, theta)
            errs[kind] = err[2] / abs(exact[2])  # the lift (z force)
        ratio[theta] = errs["linear"] / errs["cubic"]
    assert ratio[0.1] > 150 and ratio[0.3] > 20, ratio
