"""Quaternions and the rotation-matrix logarithm (thesis eqs 3.2-3.3).

Quaternions ``chi = [chi0, chi_v]`` parameterise ``C_GA`` (eq 3.2).  The attitude propagation
used here is ``chi_dot = 1/2 chi (x) [0, omega_A]``, i.e. ``chi0_dot = -1/2 omega . chi_v``,
``chi_v_dot = 1/2 (chi0 omega - omega x chi_v)``, which makes ``d C_GA/dt = C_GA skew(omega_A)``
hold exactly with eq 3.2; the flattened eq 3.3 of the thesis text reads with the opposite sign on
``chi0 omega``, which is inconsistent with eq 3.2 (checked numerically in the tests), so we take
the consistent form.

The conversions from a rotation matrix to a quaternion (Shepperd) and to a CRV (the logarithm of
eq 3.4, with the CRV conventions of :mod:`aeroctrl.beam.rotations`), and the CRV branch nearest a
reference, live here too.  Every name is also importable from :mod:`aeroctrl.beam.rotations`.

All functions are ``numba.njit(cache=True)`` and operate on float64 arrays of shape (3,), (3, 3)
or (4,).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache
from .linalg3 import skew

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def rot2quat(c: np.ndarray) -> np.ndarray:
    """Unit quaternion ``[q0, qv]`` (4,) with ``exp(skew(theta n)) = c``, q0 >= 0 (Shepperd).

    Parameters
    ----------
    c : (3, 3) float64
        Rotation matrix.
    """
    tr = c[0, 0] + c[1, 1] + c[2, 2]
    q = np.empty(4)
    if tr >= max(c[0, 0], c[1, 1], c[2, 2]):
        s = 2.0 * np.sqrt(1.0 + tr)
        q[0] = 0.25 * s
        q[1] = (c[2, 1] - c[1, 2]) / s
        q[2] = (c[0, 2] - c[2, 0]) / s
        q[3] = (c[1, 0] - c[0, 1]) / s
    elif c[0, 0] >= c[1, 1] and c[0, 0] >= c[2, 2]:
        s = 2.0 * np.sqrt(1.0 + c[0, 0] - c[1, 1] - c[2, 2])
        q[0] = (c[2, 1] - c[1, 2]) / s
        q[1] = 0.25 * s
        q[2] = (c[0, 1] + c[1, 0]) / s
        q[3] = (c[0, 2] + c[2, 0]) / s
    elif c[1, 1] >= c[2, 2]:
        s = 2.0 * np.sqrt(1.0 + c[1, 1] - c[0, 0] - c[2, 2])
        q[0] = (c[0, 2] - c[2, 0]) / s
        q[1] = (c[0, 1] + c[1, 0]) / s
        q[2] = 0.25 * s
        q[3] = (c[1, 2] + c[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + c[2, 2] - c[0, 0] - c[1, 1])
        q[0] = (c[1, 0] - c[0, 1]) / s
        q[1] = (c[0, 2] + c[2, 0]) / s
        q[2] = (c[1, 2] + c[2, 1]) / s
        q[3] = 0.25 * s
    if q[0] < 0.0:
        q = -q
    return q / np.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)


@njit(cache=True)
def quat2crv(q: np.ndarray) -> np.ndarray:
    """CRV (3,) with angle in [0, pi] of a unit quaternion.

    Parameters
    ----------
    q : (4,) float64
        Unit quaternion ``[q0, qv]`` (either sign).
    """
    qq = q
    if qq[0] < 0.0:
        qq = -q
    sv = np.sqrt(qq[1] ** 2 + qq[2] ** 2 + qq[3] ** 2)
    phi = 2.0 * np.arctan2(sv, qq[0])
    out = np.zeros(3)
    if sv < 1e-12:
        # phi ~ 2 sv / q0: first-order small-angle limit
        out[0] = 2.0 * qq[1]
        out[1] = 2.0 * qq[2]
        out[2] = 2.0 * qq[3]
        return out
    for i in range(3):
        out[i] = phi * qq[i + 1] / sv
    return out


@njit(cache=True)
def rot2crv(c: np.ndarray) -> np.ndarray:
    """CRV psi (3,), |psi| <= pi, with ``crv2rot(psi) = c`` (c = C_AB; the logarithm of eq 3.4).

    Parameters
    ----------
    c : (3, 3) float64
        Rotation matrix ``C_AB``.
    """
    return quat2crv(rot2quat(c))


@njit(cache=True)
def crv_nearest(psi: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """The CRV equivalent to psi (same rotation, angle shifted by multiples of 2 pi) nearest ref.

    Nodal CRVs of a continuous beam must vary continuously; the logarithm alone may jump by
    ``2 pi n`` across the angle pi.

    Parameters
    ----------
    psi : (3,) float64, rad
        CRV to shift (candidates ``n (phi + 2 pi k)``, ``k = -2..2``).
    ref : (3,) float64, rad
        Reference CRV (e.g. the neighbouring node's).
    """
    phi = np.sqrt(psi[0] ** 2 + psi[1] ** 2 + psi[2] ** 2)
    best = psi.copy()
    dbest = np.sum((psi - ref) ** 2)
    if phi < 1e-12:
        return best
    n = psi / phi
    for k in (-2, -1, 1, 2):
        cand = n * (phi + 2.0 * np.pi * k)
        d = np.sum((cand - ref) ** 2)
        if d < dbest:
            dbest = d
            best = cand
    return best


@njit(cache=True)
def quat2rot(q: np.ndarray) -> np.ndarray:
    """``C_GA`` (3, 3) of a unit quaternion, eq 3.2.

    Parameters
    ----------
    q : (4,) float64
        Unit quaternion ``[q0, qv]`` of the body frame A relative to G.
    """
    q0 = q[0]
    qv = np.empty(3)
    for i in range(3):
        qv[i] = q[i + 1]
    out = 2.0 * q0 * skew(qv)
    for i in range(3):
        out[i, i] += 2.0 * q0 * q0 - 1.0
    for i in range(3):
        for j in range(3):
            out[i, j] += 2.0 * qv[i] * qv[j]
    return out


@njit(cache=True)
def quat_multiply(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product ``p (x) q`` of quaternions.

    Parameters
    ----------
    p, q : (4,) float64
        Quaternions ``[q0, qv]``.
    """
    out = np.empty(4)
    out[0] = p[0] * q[0] - p[1] * q[1] - p[2] * q[2] - p[3] * q[3]
    out[1] = p[0] * q[1] + p[1] * q[0] + p[2] * q[3] - p[3] * q[2]
    out[2] = p[0] * q[2] - p[1] * q[3] + p[2] * q[0] + p[3] * q[1]
    out[3] = p[0] * q[3] + p[1] * q[2] - p[2] * q[1] + p[3] * q[0]
    return out


@njit(cache=True)
def quat_rate(q: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Attitude propagation ``chi_dot`` (4,) for body angular velocity omega_A (3,), eq 3.3.

    ``chi_dot = 1/2 chi (x) [0, omega]``, consistent with ``d C_GA/dt = C_GA skew(omega)``.

    Parameters
    ----------
    q : (4,) float64
        Attitude quaternion ``chi`` of ``C_GA``.
    omega : (3,) float64, rad/s
        Body angular velocity in A components.
    """
    w = np.zeros(4)
    for i in range(3):
        w[i + 1] = omega[i]
    return 0.5 * quat_multiply(q, w)


@njit(cache=True)
def quat_step(q: np.ndarray, omega: np.ndarray, dt: float) -> np.ndarray:
    """Exact attitude update (4,) for a constant body rate, renormalised.

    Parameters
    ----------
    q : (4,) float64
        Attitude quaternion ``chi`` of ``C_GA`` at the start.
    omega : (3,) float64, rad/s
        Constant body angular velocity ``omega_A``.
    dt : float, s
        Time step.
    """
    w = np.sqrt(omega[0] ** 2 + omega[1] ** 2 + omega[2] ** 2)
    half = 0.5 * w * dt
    d = np.zeros(4)
    d[0] = np.cos(half)
    if w > 1e-14:
        s = np.sin(half) / w
    else:
        s = 0.5 * dt
    for i in range(3):
        d[i + 1] = omega[i] * s
    out = quat_multiply(q, d)
    return out / np.sqrt(np.sum(out * out))
