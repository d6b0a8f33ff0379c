"""Wake-vertex motion states of route (b) (:func:`.coupled.physical_model`).

The nonlinear plant sheds its prescribed wake from the moving trailing edge and convects it
with the atmosphere only, while the body's origin ``r_A`` moves against it (trapezoidal rule on
``C_GA v_A``).  The linear lattice displacements ``dzeta`` are relative to the A origin (the
linear state has no ``r_A``), so the wake-vertex states ``s`` (chords, G components) are
carried relative to the A origin too; attitude and translation are then in the one term::

    s[n+1] = P s[n] + T (dzeta[n] + Z_flap beta[n]) - (dt / 2c) 1 C_GA0 (dv_A[n] + dv_A[n+1])

with ``P`` the row shift and ``T`` the trailing-edge feed of
:class:`~aeroctrl.aero.linear_wake.WakeMotion`; ``dzeta`` the beam's lattice displacement and
``Z_flap beta`` the flaps' (chords per rad: a deflected flap's trailing edge sheds the wake, as
in the plant).  They enter the boundary condition through
``dR/dzeta_w`` and the vertex forces through ``dF/dzeta_w`` at the reference wake circulation.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ...aero.linear import LinearUVLM
from ...aero.linear_maps import GustLag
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
                       model: BeamModel, dt_s: float, chord: float, x0: int, ns: int,
                       flap_zeta: sp.csr_matrix | None = None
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
    flap_zeta
        ``(3Kz, n - x0 - ns)`` lattice displacement (chords) per state after the beam (the
        flap input history; ``zeta_flap beta[n]``), or ``None``: the trailing edge the wake's
        first row is shed from moves with the flaps as with the beam.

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
    tail_a = tail if flap_zeta is None else sp.csr_matrix(wm.feed @ sp.csr_matrix(flap_zeta))
    if tail_a.shape != tail.shape:
        raise ValueError(f"flap_zeta of {flap_zeta.shape[1]} columns: expected {tail.shape[1]} "
                         "(the states after the beam)")
    e = sp.block_array([[e, col.tocsr()],
                        [sp.hstack([lead, e_w[:, :ns], tail]), e_w[:, ns:]]], format="csr")
    a = sp.block_array([[a, col_a.tocsr()],
                        [sp.hstack([lead, a_w[:, :ns], tail_a]), a_w[:, ns:]]], format="csr")
    b = sp.vstack([b, sp.csr_matrix((nw3, b.shape[1]))], format="csr")
    return e, a, b, ld_w


def append_wake_gust_states(e: sp.csr_matrix, a: sp.csr_matrix, b: sp.csr_matrix,
                            wm: WakeMotion, gust: GustLag, g0: int, s0: int, n_vertices: int,
                            step_chords: float
                            ) -> tuple[sp.csr_matrix, sp.csr_matrix, sp.csr_matrix]:
    """Append the gust carried by the wake vertices (after the wake-vertex states).

    The plant convects its wake with the whole atmosphere, the gust included
    (:meth:`aeroctrl.aero.uvlm.UVLM.convect_wake`): a wake vertex rises by ``dt w`` per step,
    ``w`` the gust at the vertex.  A frozen gust convected with the free stream is constant
    along a vertex's path, so each carried vertex keeps the (vertical, ``w/V``) gust of the
    trailing edge it left: states ``h`` (one per carried vertex) with
    ``h[n+1] = P h[n] + T w_te[n]``, ``w_te`` the gust lag's trailing-edge values at step
    ``n`` (read through ``gust.to_inputs``: interpolated in the delay as at the lattice's
    other vertices, ``gust.interpolation``, linear or cubic; then carried unchanged, as the
    frozen gust is along the vertex's path), and the wake-vertex states gain
    ``s[n+1] += (dt V / c) e_z h[n+1]`` (their move over the step, from the gust at their
    position at ``t_n``)::

        s[n+1] - (dt V / c) e_z h[n+1] = (as before)

    Parameters
    ----------
    e, a, b
        The descriptor matrices after :func:`append_wake_states` (``(n, n)``, ``(n, n)``,
        ``(n, m)``).
    wm
        The wake-vertex blocks (their row shift and trailing-edge feed).
    gust
        The gust lag states (their map to the vertex velocity inputs, ``w/V``).
    g0
        First gust lag state.
    s0
        First wake-vertex state.
    n_vertices
        Lattice vertices ``Kz``.
    step_chords
        ``dt V / c`` (-): the free stream's travel per step in chords.

    Returns
    -------
    tuple of scipy.sparse.csr_matrix
        ``(E, A, B)`` with ``Nw`` more states.
    """
    n, nw3, kz = e.shape[0], wm.n_states, n_vertices
    nw = nw3 // 3
    shift = sp.csr_matrix(wm.shift)[2::3, 2::3]  # (Nw, Nw): the z rows of the row shift
    feed = sp.csr_matrix(wm.feed)[2::3, 2::3]  # (Nw, Kz)
    to_z = sp.csr_matrix(gust.to_inputs)[6 * kz + 2:9 * kz:3]  # (Kz, J): vertical w/V
    lift = sp.csr_matrix((np.full(nw, step_chords), (3 * np.arange(nw) + 2, np.arange(nw))),
                         shape=(nw3, nw))
    col_e = sp.lil_matrix((n, nw))
    col_e[s0:s0 + nw3] = -lift
    row_a = sp.lil_matrix((nw, n))
    row_a[:, g0:g0 + gust.n_states] = feed @ to_z
    e = sp.block_array([[e, col_e.tocsr()],
                        [sp.csr_matrix((nw, n)), sp.identity(nw, format="csr")]], format="csr")
    a = sp.block_array([[a, sp.csr_matrix((n, nw))], [row_a.tocsr(), shift]], format="csr")
    b = sp.vstack([b, sp.csr_matrix((nw, b.shape[1]))], format="csr")
    return e, a, b
