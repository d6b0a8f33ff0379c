"""Finite rotations: Cartesian rotation vectors (CRV) and quaternions (thesis eqs 3.2-3.12).

Conventions
-----------
A CRV ``psi = phi n`` (rad) is the rotation vector of the material frame B of a cross-section
relative to the body frame A: B is A actively rotated by ``psi``, so that

    C_AB = exp(skew(psi)) = I + sin(phi)/phi skew(psi) + (1 - cos(phi))/phi^2 skew(psi)^2,
    C_BA = C_AB^T,

where ``C_AB`` maps B components to A components.  The thesis text writes eq 3.4 as
``C = C^BA = exp(skew(psi))``; with that sign eqs 3.5-3.8 (``delta Phi_B = C delta C^T =
T delta psi`` with the ``T`` of eq 3.6) do not hold -- we checked numerically that they hold
exactly for ``C_BA = exp(-skew(psi))`` -- so we keep eqs 3.5-3.12 and read eq 3.4 as ``C_AB``.
Consequence for comparisons: a beam along +x_A whose tip turns nose-down (tangent towards -z_A)
has ``psi_2 > 0`` here; the thesis tables 5.1/5.2 print the same rotation with the opposite sign.

Every matrix function of ``psi`` used by the beam is of the form

    X(psi) = I + alpha(phi) skew(psi) + beta(phi) skew(psi)^2,

with, for the rotation ``C_AB`` (eq 3.4), ``alpha = sin(phi)/phi`` and
``beta = (1 - cos(phi))/phi^2``, and for the tangential operator ``T`` (eq 3.6, defined by
``delta Phi_B = C_BA delta C_BA^T = T delta psi``), ``alpha = (cos(phi) - 1)/phi^2`` and
``beta = (phi - sin(phi))/phi^3``.  Writing ``g(u) = m . X(u) v`` for constant 3-vectors ``m``,
``v`` we derived (by differentiating the scalar coefficient functions through
``d phi / d u = u^T / phi``) closed forms for

* ``dXv(u, v) = d(X v)/du`` -- for ``T`` this is the operator ``A1(psi, h)`` of eq 3.12;
* ``dXtv(u, m) = d(X^T m)/du``;
* ``hess(u, m, v) = d^2 (m . X v) / du^2`` (symmetric), which the consistent tangents of the
  elastic and inertial forces need (second variations of ``C`` and ``T``);
* ``dX(u, k)``, the directional derivative ``sum_j dX/du_j k_j``;
* ``hess_rows(u, h, k) = d(dXv(u, h) k)/du``, whose rows are ``hess(u, e_i, h) k`` (the
  derivative of the gyroscopic term ``A1(psi, psi_dot) psi_dot``).

The ``*_co`` variants take the six coefficients precomputed by :func:`coefficients`, so that a
kernel evaluates the trigonometric functions once per point.

With ``a1 = alpha'/phi``, ``a2 = (alpha'' - alpha'/phi)/phi^2`` (and ``b1``, ``b2`` for beta),
``grad alpha = a1 u`` and ``hess alpha = a2 u u^T + a1 I``.  The small-angle limits are handled
by Taylor series in ``phi^2`` below ``phi = 0.5`` (eq 3.4 and 3.6 tend to the identity; the
series coefficients of ``g1 = g'/phi`` and ``g2`` follow term by term from those of ``g``).

Quaternions (eqs 3.2-3.3) and the rotation-matrix logarithm are in
:mod:`aeroctrl.beam.quaternions`, the 3-vector and 3x3 helpers (``skew``, ``cross``, ``matvec``,
the ``*_into`` products, ...) in :mod:`aeroctrl.beam.linalg3`; their names are re-exported here,
so ``from aeroctrl.beam.rotations import quat_step, skew`` keeps working.

All functions are ``numba.njit(cache=True)`` and operate on float64 arrays of shape (3,), (3, 3)
or (4,).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from .linalg3 import (
    cross,
    cross_into,
    matmul,
    matTmul,
    matTvec,
    matvec,
    mm3_into,
    mmt3_into,
    mtm3_into,
    mtv3_into,
    mv3_into,
    put,
    skew,
    skew_into,
    transpose3,
)
from .quaternions import (
    crv_nearest,
    quat2crv,
    quat2rot,
    quat_multiply,
    quat_rate,
    quat_step,
    rot2crv,
    rot2quat,
)

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)

__all__ = [
    "cross",
    "cross_into",
    "matmul",
    "matTmul",
    "matTvec",
    "matvec",
    "mm3_into",
    "mmt3_into",
    "mtm3_into",
    "mtv3_into",
    "mv3_into",
    "put",
    "skew",
    "skew_into",
    "transpose3",
    "crv_nearest",
    "quat2crv",
    "quat2rot",
    "quat_multiply",
    "quat_rate",
    "quat_step",
    "rot2crv",
    "rot2quat",
    "coefficients",
    "coefficients_pair",
    "xmat_into",
    "xmat_co",
    "xmat",
    "crv2rot",
    "crv2tan",
    "dxv_into",
    "dxv_co",
    "dxv",
    "dxtv_into",
    "dxtv_co",
    "dxtv",
    "hess_into",
    "hess_co",
    "hess_rows_into",
    "hess",
    "dx_into",
    "dx_co",
    "dx",
    "a1_operator",
    "rotation_about",
]

_SERIES_LIMIT = 0.5
_NTERMS = 11

# Taylor coefficients in x = phi^2 of the scalar functions (k = 0 .. _NTERMS-1).
_fact = np.array([float(np.prod(np.arange(1, k + 1))) for k in range(2 * _NTERMS + 4)])
_C_ALPHA = np.array([(-1.0) ** k / _fact[2 * k + 1] for k in range(_NTERMS)])  # sin(p)/p
_C_BETA = np.array([(-1.0) ** k / _fact[2 * k + 2] for k in range(_NTERMS)])  # (1-cos p)/p^2
_T_ALPHA = -_C_BETA  # (cos p - 1)/p^2
_T_BETA = np.array([(-1.0) ** k / _fact[2 * k + 3] for k in range(_NTERMS)])  # (p-sin p)/p^3


@njit(cache=True)
def _series(coef: np.ndarray, x: float) -> tuple[float, float, float]:
    """Value, g'/phi and (g'' - g'/phi)/phi^2 of g = sum coef_k x^k, x = phi^2."""
    g = 0.0
    g1 = 0.0
    g2 = 0.0
    xk = 1.0
    for k in range(coef.shape[0]):
        g += coef[k] * xk
        xk *= x
    xk = 1.0
    for k in range(1, coef.shape[0]):
        g1 += 2.0 * k * coef[k] * xk
        xk *= x
    xk = 1.0
    for k in range(2, coef.shape[0]):
        g2 += 4.0 * k * (k - 1.0) * coef[k] * xk
        xk *= x
    return g, g1, g2


@njit(cache=True)
def coefficients(u: np.ndarray, which: int) -> tuple[float, float, float, float, float, float]:
    """Scalar coefficients of ``X = I + alpha skew(u) + beta skew(u)^2``.

    Parameters
    ----------
    u
        CRV (3,), rad.
    which
        0 for the rotation ``C`` (eq 3.4), 1 for the tangential operator ``T`` (eq 3.6).

    Returns
    -------
    alpha, a1, a2, beta, b1, b2
        ``alpha``, ``alpha'/phi``, ``(alpha'' - alpha'/phi)/phi^2`` and the same for ``beta``.
    """
    x = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    p = np.sqrt(x)
    if p < _SERIES_LIMIT:
        if which == 0:
            a, a1, a2 = _series(_C_ALPHA, x)
            b, b1, b2 = _series(_C_BETA, x)
        else:
            a, a1, a2 = _series(_T_ALPHA, x)
            b, b1, b2 = _series(_T_BETA, x)
        return a, a1, a2, b, b1, b2
    sa, sa_d, sa_dd, cb, cb_d, cb_dd, tb, tb_d, tb_dd = _trig_terms(p, x)
    if which == 0:
        return _scaled(sa, sa_d, sa_dd, cb, cb_d, cb_dd, p, x)
    return _scaled(-cb, -cb_d, -cb_dd, tb, tb_d, tb_dd, p, x)


@njit(cache=True)
def coefficients_pair(u: np.ndarray) -> tuple[float, float, float, float, float, float,
                                               float, float, float, float, float, float]:
    """:func:`coefficients` of ``C`` then of ``T`` (12 floats) from one evaluation of the
    trigonometric functions: the same values as the two calls, bit for bit.

    Parameters
    ----------
    u
        CRV (3,), rad.
    """
    x = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    p = np.sqrt(x)
    if p < _SERIES_LIMIT:
        return coefficients(u, 0) + coefficients(u, 1)
    sa, sa_d, sa_dd, cb, cb_d, cb_dd, tb, tb_d, tb_dd = _trig_terms(p, x)
    return (_scaled(sa, sa_d, sa_dd, cb, cb_d, cb_dd, p, x)
            + _scaled(-cb, -cb_d, -cb_dd, tb, tb_d, tb_dd, p, x))


@njit(cache=True)
def _trig_terms(p: float, x: float) -> tuple[float, float, float, float, float, float, float,
                                             float, float]:
    """Values and first two derivatives in ``phi = p`` (``x = p^2``) of ``sin(p)/p``,
    ``(1 - cos(p))/p^2`` and ``1/p^2 - sin(p)/p^3`` (C's alpha and beta, T's beta; T's alpha
    is minus C's beta)."""
    s = np.sin(p)
    c = np.cos(p)
    p2 = x
    p3 = p2 * p
    p4 = p2 * p2
    p5 = p4 * p
    # C: alpha = s/p, beta = (1 - c)/p^2
    sa = s / p
    sa_d = c / p - s / p2
    sa_dd = -s / p - 2.0 * c / p2 + 2.0 * s / p3
    cb = (1.0 - c) / p2
    cb_d = s / p2 - 2.0 * (1.0 - c) / p3
    cb_dd = c / p2 - 4.0 * s / p3 + 6.0 * (1.0 - c) / p4
    # T: alpha = -(1 - c)/p^2, beta = 1/p^2 - s/p^3
    tb = 1.0 / p2 - s / p3
    tb_d = -2.0 / p3 - c / p3 + 3.0 * s / p4
    tb_dd = 6.0 / p4 + s / p3 + 6.0 * c / p4 - 12.0 * s / p5
    return sa, sa_d, sa_dd, cb, cb_d, cb_dd, tb, tb_d, tb_dd


@njit(cache=True)
def _scaled(a: float, ad: float, add: float, b: float, bd: float, bdd: float, p: float,
            p2: float) -> tuple[float, float, float, float, float, float]:
    """``alpha, alpha'/phi, (alpha'' - alpha'/phi)/phi^2`` and the same for ``beta`` from the
    values and derivatives (``p = phi``, ``p2 = phi^2``)."""
    a1 = ad / p
    b1 = bd / p
    a2 = (add - a1) / p2
    b2 = (bdd - b1) / p2
    return a, a1, a2, b, b1, b2


@njit(cache=True)
def xmat_into(out: np.ndarray, u: np.ndarray, a: float, b: float) -> None:
    """``out[:] = I + a skew(u) + b skew(u)^2`` (in place).

    Parameters
    ----------
    out : (3, 3) float64
        Overwritten.
    u : (3,) float64, rad
        CRV.
    a, b : float
        ``alpha`` and ``beta`` of :func:`coefficients`.
    """
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    out[0, 0] = 0.0
    out[1, 1] = 0.0
    out[2, 2] = 0.0
    out[0, 1] = -a * u[2]
    out[0, 2] = a * u[1]
    out[1, 0] = a * u[2]
    out[1, 2] = -a * u[0]
    out[2, 0] = -a * u[1]
    out[2, 1] = a * u[0]
    for i in range(3):
        for j in range(3):
            out[i, j] += b * u[i] * u[j]
        out[i, i] += 1.0 - b * uu


@njit(cache=True)
def xmat_co(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """:func:`xmat_into` returning a new (3, 3) array.

    Parameters
    ----------
    u, a, b
        As :func:`xmat_into`.
    """
    out = np.empty((3, 3))
    xmat_into(out, u, a, b)
    return out


@njit(cache=True)
def xmat(u: np.ndarray, which: int) -> np.ndarray:
    """``X(u)`` (3, 3): ``C_AB(u)`` (which = 0, eq 3.4) or ``T(u)`` (which = 1, eq 3.6).

    Parameters
    ----------
    u : (3,) float64, rad
        CRV.
    which : int
        0 for the rotation ``C_AB``, 1 for the tangential operator ``T``.
    """
    a, _, _, b, _, _ = coefficients(u, which)
    return xmat_co(u, a, b)


@njit(cache=True)
def crv2rot(psi: np.ndarray) -> np.ndarray:
    """``C_AB = exp(skew(psi))`` (3, 3), the series of eq 3.4; maps B components to A components.

    ``C_BA`` is its transpose.

    Parameters
    ----------
    psi : (3,) float64, rad
        CRV of frame B relative to frame A.
    """
    return xmat(psi, 0)


@njit(cache=True)
def crv2tan(psi: np.ndarray) -> np.ndarray:
    """Tangential operator ``T(psi)`` (3, 3) of eq 3.6, ``delta Phi_B = T delta psi``.

    Parameters
    ----------
    psi : (3,) float64, rad
        CRV.
    """
    return xmat(psi, 1)


@njit(cache=True)
def dxv_into(out: np.ndarray, u: np.ndarray, v: np.ndarray, a: float, a1: float, b: float, b1: float
           ) -> None:
    """:func:`dxv` with precomputed coefficients, in place.

    Parameters
    ----------
    out : (3, 3) float64
        Overwritten.
    u : (3,) float64, rad
        CRV.
    v : (3,) float64
        Constant vector.
    a, a1, b, b1 : float
        ``alpha``, ``alpha'/phi``, ``beta``, ``beta'/phi`` of :func:`coefficients`.
    """
    uv = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    w0 = u[1] * v[2] - u[2] * v[1]
    w1 = u[2] * v[0] - u[0] * v[2]
    w2 = u[0] * v[1] - u[1] * v[0]
    for i in range(3):
        wi = w0 if i == 0 else (w1 if i == 1 else w2)
        ci = a1 * wi + b1 * (u[i] * uv - uu * v[i])
        for j in range(3):
            out[i, j] = ci * u[j] + b * (u[i] * v[j] - 2.0 * v[i] * u[j])
        out[i, i] += b * uv
    out[0, 1] += a * v[2]
    out[0, 2] -= a * v[1]
    out[1, 0] -= a * v[2]
    out[1, 2] += a * v[0]
    out[2, 0] += a * v[1]
    out[2, 1] -= a * v[0]


@njit(cache=True)
def dxv_co(u: np.ndarray, v: np.ndarray, a: float, a1: float, b: float, b1: float
           ) -> np.ndarray:
    """:func:`dxv_into` returning a new (3, 3) array.

    Parameters
    ----------
    u, v, a, a1, b, b1
        As :func:`dxv_into`.
    """
    out = np.empty((3, 3))
    dxv_into(out, u, v, a, a1, b, b1)
    return out


@njit(cache=True)
def dxv(u: np.ndarray, v: np.ndarray, which: int) -> np.ndarray:
    """Jacobian ``d(X(u) v)/du`` (3, 3) for constant v; for T this is A1(u, v), eq 3.12.

    Parameters
    ----------
    u : (3,) float64, rad
        CRV.
    v : (3,) float64
        Constant vector.
    which : int
        0 for ``C_AB``, 1 for ``T``.
    """
    a, a1, _, b, b1, _ = coefficients(u, which)
    return dxv_co(u, v, a, a1, b, b1)


@njit(cache=True)
def dxtv_into(out: np.ndarray, u: np.ndarray, m: np.ndarray, a: float, a1: float, b: float,
              b1: float) -> None:
    """:func:`dxtv` with precomputed coefficients, in place.

    Parameters
    ----------
    out, u, a, a1, b, b1
        As :func:`dxv_into`.
    m : (3,) float64
        Constant vector.
    """
    um = u[0] * m[0] + u[1] * m[1] + u[2] * m[2]
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    w0 = u[1] * m[2] - u[2] * m[1]
    w1 = u[2] * m[0] - u[0] * m[2]
    w2 = u[0] * m[1] - u[1] * m[0]
    for i in range(3):
        wi = w0 if i == 0 else (w1 if i == 1 else w2)
        ci = -a1 * wi + b1 * (u[i] * um - uu * m[i])
        for j in range(3):
            out[i, j] = ci * u[j] + b * (u[i] * m[j] - 2.0 * m[i] * u[j])
        out[i, i] += b * um
    out[0, 1] -= a * m[2]
    out[0, 2] += a * m[1]
    out[1, 0] += a * m[2]
    out[1, 2] -= a * m[0]
    out[2, 0] -= a * m[1]
    out[2, 1] += a * m[0]


@njit(cache=True)
def dxtv_co(u: np.ndarray, m: np.ndarray, a: float, a1: float, b: float, b1: float
            ) -> np.ndarray:
    """:func:`dxtv_into` returning a new (3, 3) array.

    Parameters
    ----------
    u, m, a, a1, b, b1
        As :func:`dxtv_into`.
    """
    out = np.empty((3, 3))
    dxtv_into(out, u, m, a, a1, b, b1)
    return out


@njit(cache=True)
def dxtv(u: np.ndarray, m: np.ndarray, which: int) -> np.ndarray:
    """Jacobian ``d(X(u)^T m)/du`` (3, 3) for constant m.

    Parameters
    ----------
    u : (3,) float64, rad
        CRV.
    m : (3,) float64
        Constant vector.
    which : int
        0 for ``C_AB``, 1 for ``T``.
    """
    a, a1, _, b, b1, _ = coefficients(u, which)
    return dxtv_co(u, m, a, a1, b, b1)


@njit(cache=True)
def hess_into(out: np.ndarray, u: np.ndarray, m: np.ndarray, v: np.ndarray, a: float,
              a1: float, a2: float, b: float, b1: float, b2: float) -> None:
    """:func:`hess` with precomputed coefficients, in place.

    Parameters
    ----------
    out : (3, 3) float64
        Overwritten.
    u : (3,) float64, rad
        CRV.
    m, v : (3,) float64
        Constant vectors.
    a, a1, a2, b, b1, b2 : float
        The six coefficients of :func:`coefficients`.
    """
    c0 = v[1] * m[2] - v[2] * m[1]
    c1 = v[2] * m[0] - v[0] * m[2]
    c2 = v[0] * m[1] - v[1] * m[0]
    uc = u[0] * c0 + u[1] * c1 + u[2] * c2
    mu = m[0] * u[0] + m[1] * u[1] + m[2] * u[2]
    uv = u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    mv = m[0] * v[0] + m[1] * v[1] + m[2] * v[2]
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    q = mu * uv - uu * mv
    for i in range(3):
        ci = c0 if i == 0 else (c1 if i == 1 else c2)
        gi = m[i] * uv + v[i] * mu - 2.0 * u[i] * mv
        for j in range(3):
            cj = c0 if j == 0 else (c1 if j == 1 else c2)
            gj = m[j] * uv + v[j] * mu - 2.0 * u[j] * mv
            out[i, j] = ((uc * a2 + q * b2) * u[i] * u[j] + a1 * (u[i] * cj + ci * u[j])
                         + b1 * (u[i] * gj + gi * u[j]) + b * (m[i] * v[j] + v[i] * m[j]))
        out[i, i] += uc * a1 + q * b1 - 2.0 * b * mv


@njit(cache=True)
def hess_co(u: np.ndarray, m: np.ndarray, v: np.ndarray, a: float, a1: float, a2: float,
            b: float, b1: float, b2: float) -> np.ndarray:
    """:func:`hess_into` returning a new (3, 3) array.

    Parameters
    ----------
    u, m, v, a, a1, a2, b, b1, b2
        As :func:`hess_into`.
    """
    out = np.empty((3, 3))
    hess_into(out, u, m, v, a, a1, a2, b, b1, b2)
    return out


@njit(cache=True)
def hess_rows_into(out: np.ndarray, u: np.ndarray, h: np.ndarray, k: np.ndarray, a: float,
                   a1: float, a2: float, b: float, b1: float, b2: float) -> None:
    """``d/du [dxv(u, h) k]`` (rows ``hess(u, e_i, h) k``), in place; for T the
    derivative of ``A1(psi, h) k`` with respect to psi.

    Parameters
    ----------
    out, u, a, a1, a2, b, b1, b2
        As :func:`hess_into`.
    h, k : (3,) float64
        Constant vectors (``psi_dot`` twice for the gyroscopic term).
    """
    uh = u[0] * h[0] + u[1] * h[1] + u[2] * h[2]
    uk = u[0] * k[0] + u[1] * k[1] + u[2] * k[2]
    hk = h[0] * k[0] + h[1] * k[1] + h[2] * k[2]
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    for i in range(3):
        i1 = (i + 1) % 3
        i2 = (i + 2) % 3
        uc = u[i1] * h[i2] - u[i2] * h[i1]  # u . (h x e_i) = (u x h)_i
        ck = k[i1] * h[i2] - k[i2] * h[i1]  # (h x e_i) . k = (k x h)_i
        q = u[i] * uh - uu * h[i]
        gk = k[i] * uh + hk * u[i] - 2.0 * uk * h[i]  # grad q . k
        s0 = (uc * a2 + q * b2) * uk + a1 * ck + b1 * gk
        s1 = uc * a1 + q * b1 - 2.0 * b * h[i]
        for j in range(3):
            # c = h x e_i, gq = e_i (u.h) + h u_i - 2 u h_i
            cj = 0.0
            if j == 0:
                cj = h[1] * (1.0 if i == 2 else 0.0) - h[2] * (1.0 if i == 1 else 0.0)
            elif j == 1:
                cj = h[2] * (1.0 if i == 0 else 0.0) - h[0] * (1.0 if i == 2 else 0.0)
            else:
                cj = h[0] * (1.0 if i == 1 else 0.0) - h[1] * (1.0 if i == 0 else 0.0)
            gj = (uh if i == j else 0.0) + h[j] * u[i] - 2.0 * u[j] * h[i]
            out[i, j] = (s0 * u[j] + a1 * cj * uk + b1 * gj * uk
                         + b * ((hk if i == j else 0.0) + h[j] * k[i]) + s1 * k[j])


@njit(cache=True)
def hess(u: np.ndarray, m: np.ndarray, v: np.ndarray, which: int) -> np.ndarray:
    """Hessian ``d^2 (m . X(u) v) / du^2`` (3, 3, symmetric) for constant m, v.

    Parameters
    ----------
    u : (3,) float64, rad
        CRV.
    m, v : (3,) float64
        Constant vectors.
    which : int
        0 for ``C_AB``, 1 for ``T``.
    """
    a, a1, a2, b, b1, b2 = coefficients(u, which)
    return hess_co(u, m, v, a, a1, a2, b, b1, b2)


@njit(cache=True)
def dx_into(out: np.ndarray, u: np.ndarray, k: np.ndarray, a: float, a1: float, b: float,
            b1: float) -> None:
    """:func:`dx` with precomputed coefficients, in place.

    Parameters
    ----------
    out, u, a, a1, b, b1
        As :func:`dxv_into`.
    k : (3,) float64
        Direction.
    """
    uk = u[0] * k[0] + u[1] * k[1] + u[2] * k[2]
    uu = u[0] * u[0] + u[1] * u[1] + u[2] * u[2]
    s1 = a1 * uk
    out[0, 0] = 0.0
    out[1, 1] = 0.0
    out[2, 2] = 0.0
    out[0, 1] = -s1 * u[2] - a * k[2]
    out[0, 2] = s1 * u[1] + a * k[1]
    out[1, 0] = s1 * u[2] + a * k[2]
    out[1, 2] = -s1 * u[0] - a * k[0]
    out[2, 0] = -s1 * u[1] - a * k[1]
    out[2, 1] = s1 * u[0] + a * k[0]
    # skew(u)^2 = u u^T - |u|^2 I;  skew(k) skew(u) + skew(u) skew(k) = u k^T + k u^T - 2 u.k I
    for i in range(3):
        for j in range(3):
            out[i, j] += b1 * uk * u[i] * u[j] + b * (u[i] * k[j] + k[i] * u[j])
        out[i, i] += -b1 * uk * uu - 2.0 * b * uk


@njit(cache=True)
def dx_co(u: np.ndarray, k: np.ndarray, a: float, a1: float, b: float, b1: float
          ) -> np.ndarray:
    """:func:`dx_into` returning a new (3, 3) array.

    Parameters
    ----------
    u, k, a, a1, b, b1
        As :func:`dx_into`.
    """
    out = np.empty((3, 3))
    dx_into(out, u, k, a, a1, b, b1)
    return out


@njit(cache=True)
def dx(u: np.ndarray, k: np.ndarray, which: int) -> np.ndarray:
    """Directional derivative ``sum_j (dX/du_j) k_j`` (3, 3) of X at u along k.

    Parameters
    ----------
    u : (3,) float64, rad
        CRV.
    k : (3,) float64
        Direction.
    which : int
        0 for ``C_AB``, 1 for ``T``.
    """
    a, a1, _, b, b1, _ = coefficients(u, which)
    return dx_co(u, k, a, a1, b, b1)


@njit(cache=True)
def a1_operator(psi: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``A1(psi, h) = d(T(psi) h)/d psi`` (3, 3), eq 3.12.

    Parameters
    ----------
    psi : (3,) float64, rad
        CRV.
    h : (3,) float64
        Constant vector (e.g. ``psi_dot``, rad/s).
    """
    return dxv(psi, h, 1)


def rotation_about(axis: np.ndarray | tuple[float, float, float], angle: float) -> np.ndarray:
    """Active rotation matrix (3, 3) by ``angle`` about an axis (``C_AB`` of the CRV).

    Parameters
    ----------
    axis
        ``(3,)`` rotation axis, any length (normalised here).
    angle
        Rotation angle (rad), right-handed about ``axis``.
    """
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    return crv2rot(np.ascontiguousarray(a * angle))  # B = rotated frame: C_AB = exp(skew)
