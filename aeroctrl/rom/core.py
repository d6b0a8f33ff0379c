"""What the dense and the large-scale balanced reductions share.

Both reduce the *standard form* of a discrete-time model (:meth:`DiscreteLTI.standard`)::

    xi[n+1] = A xi[n] + B u[n],     y[n] = C xi[n] + D u[n]

which for a model with inputs at the next step (the linearised UVLM, thesis eq 2.32) has the
state ``xi = x - E^-1 B_d u`` (``B_d`` the descriptor input matrix), ``A = E^-1 F``,
``B = A E^-1 B_d`` and ``D = D_d + C E^-1 B_d``; both forms share one transfer function. The
reduced model is explicit with inputs at the current step.

A balanced basis is a pair ``V, W`` ``(n, r)`` with ``W^T V = I`` (square-root method:
``V = L_c Z_r S_r^-1/2``, ``W = L_o U_r S_r^-1/2`` from ``L_o^T L_c = U S Z^T``, the Gramians
being ``P = L_c L_c^T`` and ``Q = L_o L_o^T``). From it:

* truncation: ``A_r = W^T A V``, ``B_r = W^T B``, ``C_r = C V``, ``D_r = D``;
* residualisation (singular perturbation, thesis eqs 6.2-6.3): the discarded balanced states
  are held at their steady state, ``x2[n+1] = x2[n]``. With ``X = (I - A)^-1 V``,
  ``Y = (I - A)^-1 B`` and ``S = W^T X`` this is::

      A_r = I - S^-1,   B_r = S^-1 W^T Y,   C_r = C X S^-1,   D_r = D + C Y - C X S^-1 W^T Y

  which is eq 6.2-6.3's ``A11 + A12 (I - A22)^-1 A21`` etc. written in the full coordinates (the
  discarded subspace is ``null(W^T)``, spanned by the discarded balanced directions), needing
  only solves with ``I - A`` -- so it works unchanged for large descriptor models, where
  ``(I - A)^-1 = (E - F)^-1 E``. The steady-state gain is the full model's exactly:
  ``C_r (I - A_r)^-1 B_r + D_r = C (I - A)^-1 B + D`` (eq 6.3). For a numerically non-minimal
  model the near-zero-HSV directions are residualised too, so the identity holds whatever the
  order.

The :class:`Projection` maps states both ways: ``x_r = W^T xi`` and, for the residualised
model, ``xi ~ V x_r + V_u u`` (the discarded states' quasi-steady value).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import scipy.linalg as sla

from ..errors import AeroctrlError, ArtifactError
from ..lti import DiscreteLTI
from ..scaling import Scaling

METHODS = ("residualise", "truncate")


class RomWarning(UserWarning):
    """Something was done that the caller should know about (unstable poles kept exactly, the
    order capped at the numerically minimal order)."""


class ReductionError(AeroctrlError, ValueError):
    """A model cannot be reduced as asked (order below the number of unstable poles, an
    unstable model given to the large-scale method, an impulse response that does not decay)."""


@dataclass(frozen=True)
class Projection:
    """How a reduced model's state relates to the full model's.

    Attributes
    ----------
    V
        ``(n, r)`` lift: ``xi ~ V x_r (+ V_u u)``. For truncation the balanced basis; for
        residualisation ``(I - A)^-1 V_bal S^-1`` (the kept states with the discarded ones at
        their quasi-steady value).
    W
        ``(n, r)`` restriction: ``x_r = W^T xi``; ``W^T V = I``.
    input_lift
        ``(n, m)`` ``V_u`` of a residualised model (``None`` for truncation).
    input_offset
        ``(n, m)`` ``E^-1 B_d`` for a model with inputs at the next step, whose state is
        ``x = xi + E^-1 B_d u`` (``None`` otherwise).
    method
        ``"residualise"`` or ``"truncate"``.
    algorithm
        ``"dense"`` or ``"lowrank"``.
    n_unstable
        Unstable poles kept exactly (the first ``n_unstable`` reduced states, upper Schur form).
    info
        Diagnostics: HSV error estimate, steps, capping, timings, ...
    """

    V: np.ndarray
    W: np.ndarray
    input_lift: np.ndarray | None
    input_offset: np.ndarray | None
    method: str
    algorithm: str
    n_unstable: int = 0
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def order(self) -> int:
        return self.V.shape[1]

    @property
    def n_states(self) -> int:
        return self.V.shape[0]

    def reduce_state(self, x: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Reduced state ``W^T (x - E^-1 B_d u)`` of full states.

        Parameters
        ----------
        x
            ``(n,)`` or ``(n, k)`` full-model states.
        u
            ``(m,)`` or ``(m, k)`` input at the same step; needed only for a model with
            inputs at the next step (``None``: taken as zero).
        """
        x = np.asarray(x, dtype=float)
        if self.input_offset is not None and u is not None:
            x = x - self.input_offset @ np.asarray(u, dtype=float)
        return self.W.T @ x

    def full_state(self, x_r: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
        """Approximate full state ``V x_r + (V_u + E^-1 B_d) u`` of reduced states.

        Parameters
        ----------
        x_r
            ``(r,)`` or ``(r, k)`` reduced states.
        u
            ``(m,)`` or ``(m, k)`` inputs at the same step; ``None`` for zero.
        """
        x = self.V @ np.asarray(x_r, dtype=float)
        if u is not None:
            u = np.asarray(u, dtype=float)
            for m in (self.input_lift, self.input_offset):
                if m is not None:
                    x = x + m @ u
        return x


class ReductionResult(NamedTuple):
    """``(rom, projection, hsv)`` as returned by :func:`aeroctrl.rom.reduce`.

    Attributes
    ----------
    rom
        The reduced model: explicit, inputs at the current step, same ``dt``, scaling and
        channel names as the full model.
    projection
        The :class:`Projection` between the full and reduced states.
    hsv
        Hankel singular values of the (stable part of the) full model, decreasing: all of them
        for the dense method, the leading ones for the low-rank method.
    """

    rom: DiscreteLTI
    projection: Projection
    hsv: np.ndarray

    def __repr__(self) -> str:
        p = self.projection
        lead = np.array2string(np.asarray(self.hsv[:4]), precision=3)
        return (f"ReductionResult(rom={self.rom!r}, {p.method} ({p.algorithm}) of "
                f"{p.n_states} states, {p.n_unstable} unstable kept, leading HSVs {lead})")

    def save(self, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
        """Save the ROM, its projection and HSVs as a checksummed artifact
        (:func:`aeroctrl.io.save_artifact`: atomic, no pickle).

        Parameters
        ----------
        path
            Target file (``.npz``).
        meta
            Extra JSON-ready metadata (case, settings).

        Returns
        -------
        Path
            ``path``.
        """
        from ..io import save_artifact

        return save_artifact(path, *result_to_arrays(self, meta))

    @classmethod
    def load(cls, path: str | Path) -> ReductionResult:
        """Load a reduction saved by :meth:`save` (or by ``aeroctrl reduce``).

        Parameters
        ----------
        path
            The ``.npz`` file.

        Raises
        ------
        aeroctrl.errors.ArtifactError
            Missing, corrupt or foreign file, or not a balanced ROM.
        """
        from ..io import load_artifact

        arrays, meta = load_artifact(path)
        try:
            return result_from_arrays(arrays, meta)
        except (ValueError, KeyError) as exc:
            raise ArtifactError(f"{path}: {exc}") from None

    def to_mat(self, path: str | Path) -> Path:
        """The ROM for MATLAB (:meth:`aeroctrl.lti.DiscreteLTI.to_mat`) with ``hsv``, ``V`` and
        ``W`` (the projection ``x_r = W^T xi``).

        Parameters
        ----------
        path
            Target file (``.mat``).
        """
        return self.rom.to_mat(path, {"hsv": np.asarray(self.hsv, float),
                                      "V": np.asarray(self.projection.V, float),
                                      "W": np.asarray(self.projection.W, float)})


KIND = "balanced_rom"
_OPTIONAL = ("input_lift", "input_offset")


def _json_info(info: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in info.items():
        if isinstance(v, bool | int | float | str) or v is None:
            out[k] = v
        elif isinstance(v, np.generic):
            out[k] = v.item()
        elif isinstance(v, list | tuple):  # e.g. unstable poles (complex)
            out[k] = [[float(np.real(z)), float(np.imag(z))] if np.iscomplexobj(z) else z
                      for z in v]
    return out
def result_to_arrays(result: ReductionResult, meta: dict[str, Any] | None = None
                     ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and metadata of a reduction (for :func:`aeroctrl.io.save_artifact`).

    Parameters
    ----------
    result
        ``(rom, projection, hsv)`` from :func:`aeroctrl.rom.reduce`.
    meta
        Extra JSON-ready metadata (case, settings), merged in.

    Returns
    -------
    arrays
        ``A, B, C, D`` of the ROM ``(r, r), (r, m), (p, r), (p, m)``, the projection ``V, W``
        ``(n, r)``, ``input_lift``/``input_offset`` ``(n, m)`` when present, and ``hsv``.
    meta
        ``kind``, ``order``, ``method``, ``algorithm``, ``states``, ``n_unstable``, ``dt``,
        ``scaling`` ``[chord, velocity, density]`` or ``None``, channel names and the
        projection's scalar diagnostics (``info``).
    """
    rom, proj, hsv = result
    arrays = {"A": np.asarray(rom.A, float), "B": np.asarray(rom.B, float),
              "C": np.asarray(rom.C, float), "D": np.asarray(rom.D, float),
              "V": np.asarray(proj.V, float), "W": np.asarray(proj.W, float),
              "hsv": np.asarray(hsv, float)}
    for name in _OPTIONAL:
        m = getattr(proj, name)
        if m is not None:
            arrays[name] = np.asarray(m, float)
    sc = rom.scaling
    out = dict(meta or {})
    out.update(kind=KIND, order=int(rom.n_states), method=proj.method,
               algorithm=proj.algorithm, states=int(proj.n_states),
               n_unstable=int(proj.n_unstable), dt=float(rom.dt),
               scaling=None if sc is None else [sc.chord, sc.velocity, sc.density],
               input_names=list(rom.input_names), output_names=list(rom.output_names),
               info=_json_info(proj.info))
    return arrays, out


def result_from_arrays(arrays: dict[str, np.ndarray], meta: dict[str, Any]
                       ) -> ReductionResult:
    """Inverse of :func:`result_to_arrays`.

    Parameters
    ----------
    arrays
        The arrays of :func:`result_to_arrays` (e.g. from :func:`aeroctrl.io.load_artifact`).
    meta
        Its metadata (``kind`` must be that of a balanced ROM).

    Raises
    ------
    ValueError
        If ``meta`` is not that of a balanced ROM.
    """
    if meta.get("kind") != KIND:
        raise ValueError(f"kind = {meta.get('kind')!r}: not a balanced ROM artifact "
                         f"(expected {KIND!r})")
    sc = Scaling(*meta["scaling"]) if meta.get("scaling") else None
    rom = DiscreteLTI(arrays["A"], arrays["B"], arrays["C"], arrays["D"], float(meta["dt"]),
                      scaling=sc, input_names=tuple(meta["input_names"]),
                      output_names=tuple(meta["output_names"]))
    proj = Projection(V=arrays["V"], W=arrays["W"], input_lift=arrays.get("input_lift"),
                      input_offset=arrays.get("input_offset"), method=meta["method"],
                      algorithm=meta["algorithm"], n_unstable=int(meta["n_unstable"]),
                      info=dict(meta.get("info", {})))
    return ReductionResult(rom, proj, arrays["hsv"])




def check_method(method: str) -> str:
    """``method`` itself if it is one of :data:`METHODS`, else a ``ValueError``.

    Parameters
    ----------
    method
        ``"residualise"`` or ``"truncate"``.
    """
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: allowed values are 'residualise', 'truncate'")
    return method


def check_order(order: int, n: int) -> int:
    """``order`` as an int if it lies in ``[0, n]``, else a ``ValueError``.

    Parameters
    ----------
    order
        Requested ROM order.
    n
        States of the full model.
    """
    if int(order) != order or not 0 <= order <= n:
        raise ValueError(f"order = {order!r}: must be an integer in [0, {n}] (the model has "
                         f"{n} states)")
    return int(order)


def minimal_order(hsv: np.ndarray, n: int) -> int:
    """Number of HSVs above ``n eps sigma_1`` (Slycot's numerically minimal order).

    Parameters
    ----------
    hsv
        Hankel singular values, decreasing.
    n
        States of the model.
    """
    if hsv.size == 0 or hsv[0] <= 0:
        return 0
    return int(np.count_nonzero(hsv > n * np.finfo(float).eps * hsv[0]))


def biorthogonalise(v: np.ndarray, w: np.ndarray) -> np.ndarray:
    """``W (V^T W)^-1``: restores ``W^T V = I`` lost to round-off.

    Parameters
    ----------
    v, w
        ``(n, r)`` trial and test bases.
    """
    if v.shape[1] == 0:
        return w
    return sla.solve((v.T @ w).T, w.T, check_finite=False).T


def truncate(apply_a: Callable[[np.ndarray], np.ndarray], b: np.ndarray, c: np.ndarray,
             d: np.ndarray, v: np.ndarray, w: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Petrov-Galerkin truncation ``(W^T A V, W^T B, C V, D)``.

    Parameters
    ----------
    apply_a
        ``x (n, k) -> A x``.
    b, c, d
        ``(n, m)``, ``(p, n)``, ``(p, m)`` of the standard form.
    v, w
        ``(n, r)`` with ``W^T V = I``.
    """
    return w.T @ apply_a(v), w.T @ b, c @ v, np.array(d, dtype=float)


def residualise(solve_i_minus_a: Callable[[np.ndarray], np.ndarray], b: np.ndarray,
                c: np.ndarray, d: np.ndarray, v: np.ndarray, w: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                           np.ndarray]:
    """Residualisation on ``span(V)`` along ``null(W^T)`` (eqs 6.2-6.3, see the module notes).

    Parameters
    ----------
    solve_i_minus_a
        ``r (n, k) -> (I - A)^-1 r``.
    b, c, d
        ``(n, m)``, ``(p, n)``, ``(p, m)`` of the standard form.
    v, w
        ``(n, r)`` with ``W^T V = I`` (``r = 0``: the static-gain model).

    Returns
    -------
    a_r, b_r, c_r, d_r
        The reduced model.
    lift, input_lift
        ``(n, r)`` ``X S^-1`` and ``(n, m)`` ``Y - X S^-1 W^T Y``: ``xi ~ lift x_r +
        input_lift u``.
    """
    r = v.shape[1]
    sol = np.real(np.asarray(solve_i_minus_a(np.hstack([v, b]))))
    x, y = sol[:, :r], sol[:, r:]
    s = w.T @ x
    wy = w.T @ y
    if r:
        lu = sla.lu_factor(s, check_finite=False)
        s_inv_wy = sla.lu_solve(lu, wy, check_finite=False)
        a_r = np.eye(r) - sla.lu_solve(lu, np.eye(r), check_finite=False)
        lift = sla.lu_solve(lu, x.T, trans=1, check_finite=False).T  # X S^-1
    else:
        s_inv_wy = np.zeros((0, b.shape[1]))
        a_r = np.zeros((0, 0))
        lift = np.zeros((v.shape[0], 0))
    input_lift = y - lift @ wy
    c_r = c @ lift
    d_r = d + c @ input_lift
    return a_r, s_inv_wy, c_r, d_r, lift, input_lift


def leading_svd(h: np.ndarray, k: int, seed: int = 0, power: int = 4
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ``k`` leading singular triplets ``h ~ U diag(s) Z^T`` of a dense matrix.

    Dense LAPACK SVD when the matrix is small; otherwise a seeded randomised subspace iteration
    (Halko, Martinsson & Tropp 2011, alg. 4.4) with ``k + max(k, 100)`` vectors and ``power``
    steps, re-orthonormalised each time. Oversampling matters: the HSVs of the UVLM level off
    after the first few tens, and with ``k + 20`` vectors the 20th value was off by 3e-6
    relative; with ``k + 100`` and 4 steps the leading 50 match the dense SVD to 2e-14 (Goland
    10 x 20 x 100 stand-in, ``H`` 1632 x 3264).

    Parameters
    ----------
    h
        ``(rows, cols)`` dense matrix.
    k
        Number of triplets (capped at ``min(rows, cols)``).
    seed
        Seed of the random test matrix.
    power
        Subspace (power) iterations.

    Returns
    -------
    u, s, z
        ``(rows, k)``, ``(k,)`` decreasing, ``(cols, k)``.
    """
    rows, cols = h.shape
    k = min(k, rows, cols)
    width = k + max(k, 100)
    if min(rows, cols) <= 1000 or 3 * width >= min(rows, cols):
        u, s, zt = sla.svd(h, full_matrices=False, check_finite=False)
        return u[:, :k], s[:k], zt[:k].T
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(h @ rng.standard_normal((cols, width)))
    for _ in range(power):
        p, _ = np.linalg.qr(h.T @ q)
        q, _ = np.linalg.qr(h @ p)
    ub, s, zt = sla.svd(q.T @ h, full_matrices=False, check_finite=False)
    return q @ ub[:, :k], s[:k], zt[:k].T


def _hankel_product(fm: np.ndarray, x: np.ndarray, n_b: int, size: int) -> np.ndarray:
    """``H x`` for the block Hankel matrix ``[M_(i+j)]`` of ``n_b x n_b`` blocks given the
    real FFT ``fm`` ``(size // 2 + 1, p, m)`` of its ``2 n_b`` blocks: a correlation, so a
    product of FFTs (``size >= 2 n_b``: no wrap-around on the rows kept).

    ``x`` is ``(m n_b, c)``; returns ``(p n_b, c)``."""
    from scipy import fft

    m, c = fm.shape[2], x.shape[1]
    xr = x.reshape(n_b, m, c)[::-1]  # x'_t = x_(n_b - 1 - t)
    fx = fft.rfft(xr, n=size, axis=0)
    y = fft.irfft(fm @ fx, n=size, axis=0)[n_b - 1:2 * n_b - 1]
    return y.reshape(-1, c)


def hankel_leading_svd(markov: np.ndarray, k: int, seed: int = 0, power: int = 4
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`leading_svd` of the block Hankel matrix ``H = [M_(i+j)]`` ``(p N, m N)`` of
    ``2N`` Markov parameters ``M_k`` ``(p, m)``, with its products by FFT.

    The same algorithm, test matrix and branches as :func:`leading_svd` on the formed matrix;
    only the products ``H X`` and ``H^T X`` differ: correlations of the parameters with the
    columns, ``O(N log N (m + p) c)`` by real FFTs of length ``>= 2N`` instead of
    ``2 p m N^2 c`` for the dense product (at 9600 states, ``N = 900``: ~0.2 s against ~5 s
    of one core, and no ``p m N^2`` matrix). The FFT products' round-off is
    ``~eps log N ||M|| ||X||``, the order of the dense product's.

    Parameters
    ----------
    markov
        ``(2N, p, m)`` Markov parameters.
    k, seed, power
        As :func:`leading_svd`.

    Returns
    -------
    u, s, z
        ``(p N, k)``, ``(k,)`` decreasing, ``(m N, k)``.
    """
    from scipy import fft

    n_b = markov.shape[0] // 2
    _, p, m = markov.shape
    rows, cols = p * n_b, m * n_b
    k = min(k, rows, cols)
    width = k + max(k, 100)
    if min(rows, cols) <= 1000 or 3 * width >= min(rows, cols):
        idx = np.arange(n_b)[:, None] + np.arange(n_b)[None, :]
        h = markov[idx].transpose(0, 2, 1, 3).reshape(rows, cols)
        return leading_svd(h, k, seed, power)
    size = fft.next_fast_len(2 * n_b, real=True)
    fm = fft.rfft(markov[:2 * n_b], n=size, axis=0)
    fmt = np.ascontiguousarray(fm.transpose(0, 2, 1))
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(_hankel_product(fm, rng.standard_normal((cols, width)), n_b, size))
    for _ in range(power):
        pp, _ = np.linalg.qr(_hankel_product(fmt, q, n_b, size))
        q, _ = np.linalg.qr(_hankel_product(fm, pp, n_b, size))
    ub, s, zt = sla.svd(_hankel_product(fmt, q, n_b, size).T, full_matrices=False,
                        check_finite=False)
    return q @ ub[:, :k], s[:k], zt[:k].T


def assemble_rom(model: DiscreteLTI, a: np.ndarray, b: np.ndarray, c: np.ndarray,
                 d: np.ndarray) -> DiscreteLTI:
    """The reduced model with the full model's sample time, scaling and channel names.

    Parameters
    ----------
    model
        The full model.
    a, b, c, d
        ``(r, r)``, ``(r, m)``, ``(p, r)``, ``(p, m)`` reduced matrices.
    """
    return DiscreteLTI(np.asarray(a, float), np.asarray(b, float), np.asarray(c, float),
                       np.asarray(d, float), model.dt, scaling=model.scaling,
                       input_names=model.input_names, output_names=model.output_names)
