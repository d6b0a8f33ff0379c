"""Wake-vertex motion for the linearised UVLM (:mod:`aeroctrl.aero.linear`).

The linear UVLM freezes the wake geometry apart from its attached first row. The nonlinear
prescribed wake (:meth:`aeroctrl.aero.uvlm.UVLM.convect_wake`) convects every wake vertex with
the atmosphere only, so a vertex shed from a displaced trailing edge keeps that displacement
relative to its undisturbed convected position while it travels downstream.  Linearised about
a reference with wake circulation ``Gamma_w0``, this adds (nondimensional, lengths in chords):

* a shift register of wake-vertex displacements ``dzeta_w`` (rows ``1..Mw``; row 0 is the
  trailing edge, already in the linear model)::

      dzeta_w[row i+1, n+1] = dzeta_w[row i, n]        (i >= 1)
      dzeta_w[row 1,   n+1] = dzeta_te[n]

* the derivative of the normalwash at the collocation points with respect to those vertices,
  ``dR/dzeta_w`` ``(K, 3 Kzw)``, and of the Joukowski vertex forces through the induced
  velocity at the segment midpoints, ``dF/dzeta_w`` ``(3 Kz, 3 Kzw)``, both at the reference
  wake circulation (Biot-Savart derivative of each wake segment with respect to its end
  points, the Numba kernel :func:`~aeroctrl.aero.linear_kernels.source_jacobian`).

Both derivatives are proportional to ``Gamma_w0``: they are exactly zero about a reference
with zero circulation (the kernel skips segments of zero circulation), so a model about such a
reference is unchanged by them.

The coupling into the aeroelastic descriptor model (the trailing-edge displacement of the beam
and the A origin's translation against the wake) is :mod:`aeroctrl.coupling.linear.wake`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .kernels import columns
from .linear import LinearUVLM, _items, skew
from .linear_kernels import source_jacobian


@dataclass(frozen=True)
class WakeMotion:
    """Linearised wake-vertex motion of a :class:`~aeroctrl.aero.linear.LinearUVLM`.

    Attributes
    ----------
    vertices
        ``(Nw,)`` wake vertex indices (rows ``1..Mw``) carried as states, in state order.
    R_wake
        ``(K, 3 Nw)`` derivative of the nondimensional normalwash ``/V`` at the ring centres
        with respect to the displacement (chords) of those vertices.
    D_wake
        ``(3 Kz, 3 Nw)`` derivative of the vertex forces ``/(rho V^2 c^2)`` with respect to
        the same displacements.
    shift
        ``(3 Nw, 3 Nw)`` sparse convection of the displacements one row downstream.
    feed
        ``(3 Nw, 3 Kz)`` sparse feed of row 1 from the trailing-edge vertex displacements.
    """

    vertices: np.ndarray
    R_wake: np.ndarray
    D_wake: np.ndarray
    shift: sp.csr_matrix
    feed: sp.csr_matrix

    @property
    def n_states(self) -> int:
        """``3 Nw``: displacement components of the carried wake vertices."""
        return 3 * self.vertices.size

    @property
    def is_zero(self) -> bool:
        """``True`` when both derivatives vanish exactly (zero reference wake circulation)."""
        return not (np.any(self.R_wake) or np.any(self.D_wake))

    @classmethod
    def of(cls, lm: LinearUVLM) -> WakeMotion:
        """The wake-vertex blocks of a linear UVLM about its reference.

        Parameters
        ----------
        lm
            The linear UVLM (reference geometry, wake circulation, cut-off).
        """
        uv = lm.uvlm
        row = uv.wake_vertex_row
        carried = np.nonzero(row >= 1)[0]
        index = np.full(row.size, -1, dtype=np.int64)
        index[carried] = np.arange(carried.size)
        nw, k, kz = carried.size, lm.n_rings, lm.n_vertices
        geo = lm._geometry()
        c1, c2 = columns(index[uv.wake_seg_ends])
        cut = lm.cutoff
        r_wake = source_jacobian(np.arange(k + 1, dtype=np.int64), np.arange(k, dtype=np.int64),
                                 np.ascontiguousarray(geo.normal[:, None, :]), geo.colloc,
                                 *geo.wake, geo.g_w, c1, c2, nw, cut)
        # forces: each segment's half force to each end, d/dv_mid = -Gamma_s [l_s]x / 2
        ends = uv.seg_ends
        bound = geo.g_s.copy()
        bound[uv.te_segments] += lm.wake_gamma0[uv.wake_first_rings]
        seg = lm.zeta0[ends[:, 1]] - lm.zeta0[ends[:, 0]]
        vptr, vseg = _items(ends, kz)
        fac = np.ascontiguousarray((-0.5 * bound[:, None, None] * skew(seg))[vseg])
        d_wake = source_jacobian(vptr, vseg, fac, geo.mid, *geo.wake, geo.g_w, c1, c2, nw, cut)
        # convection: row i+1 <- row i for carried rows; row 1 <- trailing edge (row 0)
        dst, src = uv.wake_vertex_shift
        inner = index[src] >= 0
        first = ~inner
        te_of_first = np.full(row.size, -1, dtype=np.int64)
        te_of_first[uv.wake_first_vertices] = uv.te_vertices
        eye3 = np.arange(3)
        d_i, s_i = index[dst[inner]], index[src[inner]]
        shift = sp.csr_matrix((np.ones(3 * d_i.size),
                               ((3 * d_i[:, None] + eye3).ravel(),
                                (3 * s_i[:, None] + eye3).ravel())), shape=(3 * nw, 3 * nw))
        d_f, t_f = index[dst[first]], te_of_first[src[first]]
        feed = sp.csr_matrix((np.ones(3 * d_f.size),
                              ((3 * d_f[:, None] + eye3).ravel(),
                               (3 * t_f[:, None] + eye3).ravel())), shape=(3 * nw, 3 * kz))
        return cls(carried, r_wake, d_wake, shift, feed)

    def displacement(self, wake: np.ndarray, wake0: np.ndarray) -> np.ndarray:
        """The state vector ``(3 Nw,)`` of a perturbed wake.

        Parameters
        ----------
        wake, wake0
            ``(Kzw, 3)`` perturbed and reference wake vertices, in the same units (chords
            for the nondimensional blocks).
        """
        return (np.asarray(wake, float) - np.asarray(wake0, float))[self.vertices].ravel()
