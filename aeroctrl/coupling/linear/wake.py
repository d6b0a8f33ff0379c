"""Wake-vertex motion states of route (b) (:func:`.coupled.physical_model`).

The nonlinear plant sheds its prescribed wake from the moving trailing edge and convects it
with the atmosphere only, while the body's origin ``r_A`` moves against it (trapezoidal rule on
``C_GA v_A``).  The linear lattice displacements ``dzeta`` are relative to the A origin (the
linear state has no ``r_A``), so the wake-vertex states ``s`` (chords, G components) are
carried relative to the A origin too; attitude and translation are then in the one term::

    s[n+1] = P s[n] + T dzeta[n] - (dt / 2c) 1 C_GA0 (dv_A[n] + dv_A[n+1])

with ``P`` the row shift and ``T`` the trailing-edge feed of
:class:`~aeroctrl.aero.linear_wake.WakeMotion`.  They enter the boundary condition through
``dR/dzeta_w`` and the vertex forces through ``dF/dzeta_w`` at the reference wake circulation.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...aero.linear import LinearUVLM
from ...aero.linear_wake import WakeMotion
from ...beam.model import BeamModel, BeamState
from ...beam.quaternions import quat2rot


def wake_rows(wm: WakeMotion, s_zeta: sp.csr_matrix, rotation: np.ndarray, dt_s: float,
              chord: float, rate_cols: slice | None, ns: int
              ) -> tuple[sp.csr_matrix, sp.csr_matrix]:
    """The wake states' own rows ``(E_w, A_w)`` against ``[x_s (ns), s (3Nw)]``.

    Parameters
    ----------
    wm
        The wake-vertex blocks.
    s_zeta
        ``(3Kz, ns)`` beam state -> lattice displacement (chords).
    rotation
        ``(3, 3)`` reference ``C_GA`` (the origin moves at ``C_GA v_A``).
    dt_s
        Time step (s).
    chord
        Reference chord (m).
    rate_cols
        Columns of ``v_A`` in the beam state (m/s), or ``None`` for a clamped beam.
    ns
        Number of beam states.

    Returns
    -------
    tuple of scipy.sparse.csr_matrix
        ``(3Nw, ns + 3Nw)`` each: ``E_w [x_s; s]+ = A_w [x_s; s]``.
    """
    nw3 = wm.n_states
    trans = sp.lil_matrix((nw3, ns))
    if rate_cols is not None:
        half = 0.5 * dt_s / chord * np.tile(np.asarray(rotation, float), (nw3 // 3, 1))
        trans[:, rate_cols] = half
    trans = trans.tocsr()
    eye = sp.identity(nw3, format="csr")
    e_w = sp.hstack([trans, eye], format="csr")
    a_w = sp.hstack([sp.csr_matrix(wm.feed @ s_zeta) - trans, wm.shift], format="csr")
    return e_w, a_w


def append_wake_states(e: sp.csr_matrix, a: sp.csr_matrix, b: sp.csr_matrix, wm: WakeMotion,
                       lm: LinearUVLM, lmat: sp.csr_matrix, s_mat: sp.csr_matrix,
                       fb: np.ndarray, bb: np.ndarray, q_inf: float, state: BeamState | None,
                       model: BeamModel, dt_s: float, chord: float, x0: int, ns: int
                       ) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix, np.ndarray]:
    """Append the wake-vertex states after all states of route (b)'s ``(E, A, B)``.

    Parameters
    ----------
    e, a, b
        Route (b)'s descriptor matrices ``(n, n)``, ``(n, n)``, ``(n, m)``; the first ``K``
        rows are the boundary condition, rows ``x0:x0+ns`` the beam.
    wm
        The wake-vertex blocks.
    lm
        The linear UVLM.
    lmat
        ``(6nn, 3Kz)`` vertex forces -> nodal loads.
    s_mat
        ``(9Kz, ns)`` beam state -> aerodynamic inputs (nondimensional).
    fb, bb
        Beam load inputs at ``n+1`` and ``n`` (``E_s x+ + F_s u+ = A_s x + B_s u``).
    q_inf
        ``rho V^2 c^2`` (N).
    state
        Beam reference (its attitude ``C_GA``); ``None``: undeformed.
    model
        The beam.
    dt_s
        Time step (s).
    chord
        Reference chord (m).
    x0, ns
        First beam state and number of beam states.

    Returns
    -------
    tuple
        ``(E, A, B)`` with ``3 Nw`` more states and the loads per wake state ``L dF/dzeta_w``
        ``(6nn, 3Nw)`` (nondimensional, times ``q_inf`` for N).
    """
    n, nw3, k, n3 = e.shape[0], wm.n_states, lm.n_rings, 3 * lm.n_vertices
    ref = BeamState.reference(model) if state is None else state
    rot = quat2rot(np.asarray(ref.quaternion)) if model.free_flying else np.eye(3)
    rate = slice(2 * model.n_dof, 2 * model.n_dof + 3) if model.free_flying else None
    e_w, a_w = wake_rows(wm, sp.csr_matrix(s_mat)[n3:2 * n3], rot, dt_s, chord, rate, ns)
    ld_w = np.asarray(lmat @ wm.D_wake)
    col = sp.lil_matrix((n, nw3))
    col[:k] = wm.R_wake  # the boundary condition: + dR/dzeta_w s on the left
    col_a = sp.lil_matrix((n, nw3))
    col[x0:x0 + ns] = q_inf * fb @ ld_w
    col_a[x0:x0 + ns] = q_inf * bb @ ld_w
    lead = sp.csr_matrix((nw3, x0))
    tail = sp.csr_matrix((nw3, n - x0 - ns))
    e = sp.block_array([[e, col.tocsr()],
                        [sp.hstack([lead, e_w[:, :ns], tail]), e_w[:, ns:]]], format="csr")
    a = sp.block_array([[a, col_a.tocsr()],
                        [sp.hstack([lead, a_w[:, :ns], tail]), a_w[:, ns:]]], format="csr")
    b = sp.vstack([b, sp.csr_matrix((nw3, b.shape[1]))], format="csr")
    return e, a, b, ld_w
