"""Small fixed-size linear algebra for the beam kernels: 3-vectors and 3x3 matrices.

Skew-symmetric matrices, cross products, matrix-vector and matrix-matrix products (plain and
transposed), block placement into a larger matrix, and the ``*_into`` variants that write into a
preallocated output so that a Numba kernel allocates nothing per point.  These are the helpers
the finite-rotation operators of :mod:`aeroctrl.beam.rotations` and the point kernels are built
from; every name is also importable from :mod:`aeroctrl.beam.rotations`.

All functions are ``numba.njit(cache=True)`` and operate on float64 arrays of shape (3,) or
(3, 3) (``put``: any 2-D destination).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._kernel_cache import activate as _keyed_kernel_cache

_keyed_kernel_cache()  # Numba imported: its keyed cache locator installed (even past import hooks)


@njit(cache=True)
def skew(v: np.ndarray) -> np.ndarray:
    """Skew-symmetric cross-product matrix ``skew(v) w = v x w``.

    Parameters
    ----------
    v : (3,) float64

    Returns
    -------
    (3, 3) float64
    """
    out = np.zeros((3, 3))
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
    return out


@njit(cache=True)
def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product ``a x b`` of two 3-vectors.

    Parameters
    ----------
    a, b : (3,) float64

    Returns
    -------
    (3,) float64
    """
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit(cache=True)
def matvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``a x`` (explicit loops: cheap to compile).

    Parameters
    ----------
    a : (m, n) float64
    x : (n,) float64

    Returns
    -------
    (m,) float64
    """
    m, n = a.shape
    out = np.zeros(m)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += a[i, j] * x[j]
        out[i] = acc
    return out


@njit(cache=True)
def matTvec(a: np.ndarray, x: np.ndarray) -> np.ndarray:  # noqa: N802
    """``a^T x``.

    Parameters
    ----------
    a : (m, n) float64
    x : (m,) float64

    Returns
    -------
    (n,) float64
    """
    m, n = a.shape
    out = np.zeros(n)
    for i in range(m):
        xi = x[i]
        for j in range(n):
            out[j] += a[i, j] * xi
    return out


@njit(cache=True)
def matmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a b`` (skips zero entries of ``a``).

    Parameters
    ----------
    a : (m, k) float64
    b : (k, n) float64

    Returns
    -------
    (m, n) float64
    """
    m, k = a.shape
    n = b.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for p in range(k):
            aip = a[i, p]
            if aip != 0.0:
                for j in range(n):
                    out[i, j] += aip * b[p, j]
    return out


@njit(cache=True)
def matTmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:  # noqa: N802
    """``a^T b`` (skips zero entries of ``a``).

    Parameters
    ----------
    a : (k, m) float64
    b : (k, n) float64

    Returns
    -------
    (m, n) float64
    """
    k, m = a.shape
    n = b.shape[1]
    out = np.zeros((m, n))
    for p in range(k):
        for i in range(m):
            api = a[p, i]
            if api != 0.0:
                for j in range(n):
                    out[i, j] += api * b[p, j]
    return out


# one explicit signature: the callers pass constant offsets, each of which would otherwise be a
# specialisation of its own (``Literal[int]``; 13 in the inertial point kernel), all the same code
# once LLVM has inlined it
@njit("void(float64[:, ::1], int64, int64, float64[:, ::1], float64)", cache=True)
def put(dst: np.ndarray, i0: int, j0: int, src: np.ndarray, scale: float) -> None:
    """In place ``dst[i0:i0+m, j0:j0+n] += scale * src`` (explicit loops).

    Compiled for C-contiguous float64 ``dst`` and ``src`` only (what the point kernels pass).

    Parameters
    ----------
    dst : (M, N) float64
        Accumulated into.
    i0, j0 : int
        Row and column of the block's first entry in ``dst``.
    src : (m, n) float64
    scale : float
    """
    m, n = src.shape
    for i in range(m):
        for j in range(n):
            dst[i0 + i, j0 + j] += scale * src[i, j]


@njit(cache=True)
def transpose3(a: np.ndarray) -> np.ndarray:
    """Transpose of a (3, 3) matrix as a new C-contiguous array.

    Parameters
    ----------
    a : (3, 3) float64
    """
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            out[i, j] = a[j, i]
    return out


@njit(cache=True)
def mm3_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out = a b`` for (3, 3) matrices (out must not alias a or b).

    Parameters
    ----------
    out : (3, 3) float64
        Overwritten.
    a, b : (3, 3) float64
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[0, j] + a[i, 1] * b[1, j] + a[i, 2] * b[2, j]


@njit(cache=True)
def mtm3_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out = a^T b`` for (3, 3) matrices (out must not alias a or b).

    Parameters
    ----------
    out, a, b
        As :func:`mm3_into`.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = a[0, i] * b[0, j] + a[1, i] * b[1, j] + a[2, i] * b[2, j]


@njit(cache=True)
def mmt3_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out = a b^T`` for (3, 3) matrices (out must not alias a or b).

    Parameters
    ----------
    out, a, b
        As :func:`mm3_into`.
    """
    for i in range(3):
        for j in range(3):
            out[i, j] = a[i, 0] * b[j, 0] + a[i, 1] * b[j, 1] + a[i, 2] * b[j, 2]


@njit(cache=True)
def mv3_into(out: np.ndarray, a: np.ndarray, x: np.ndarray) -> None:
    """``out = a x`` for a (3, 3) matrix (out must not alias x).

    Parameters
    ----------
    out : (3,) float64
        Overwritten.
    a : (3, 3) float64
    x : (3,) float64
    """
    for i in range(3):
        out[i] = a[i, 0] * x[0] + a[i, 1] * x[1] + a[i, 2] * x[2]


@njit(cache=True)
def mtv3_into(out: np.ndarray, a: np.ndarray, x: np.ndarray) -> None:
    """``out = a^T x`` for a (3, 3) matrix (out must not alias x).

    Parameters
    ----------
    out, a, x
        As :func:`mv3_into`.
    """
    for i in range(3):
        out[i] = a[0, i] * x[0] + a[1, i] * x[1] + a[2, i] * x[2]


@njit(cache=True)
def cross_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out = a x b`` (out must not alias a or b).

    Parameters
    ----------
    out : (3,) float64
        Overwritten.
    a, b : (3,) float64
    """
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def skew_into(out: np.ndarray, v: np.ndarray) -> None:
    """``out = skew(v)``.

    Parameters
    ----------
    out : (3, 3) float64
        Overwritten.
    v : (3,) float64
    """
    out[0, 0] = 0.0
    out[1, 1] = 0.0
    out[2, 2] = 0.0
    out[0, 1] = -v[2]
    out[0, 2] = v[1]
    out[1, 0] = v[2]
    out[1, 2] = -v[0]
    out[2, 0] = -v[1]
    out[2, 1] = v[0]
