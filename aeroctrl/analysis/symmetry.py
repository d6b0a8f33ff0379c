"""Symmetric and antisymmetric halves of a mirrored wing's modal aerodynamics, and modes the air
does not see.

A clamped mirrored wing (``surfaces.mirror = true``: both halves of the lattice, a beam of two
members sharing the clamped root) has its in-vacuo modes in pairs of equal frequency, one per
member or any combination of the two; the aerodynamics couple the members and split each pair
into a symmetric and an antisymmetric mode about 1 % apart (thesis 5.2.2 wing). Tracked as they
come, the two members of a pair are hard to keep apart (a shift-and-invert solve at their common
prediction finds one eigenvalue twice). Because the lattice is its own mirror image, the coupled
problem splits exactly into a symmetric and an antisymmetric half:

* :func:`mirror_permutation` -- the ring and wake-ring permutation ``P`` of the mirror image,
  accepted only if the influence coefficients are invariant under it (``P A0 P^T = A0`` and
  likewise the wake's, to ``1e-8`` relative);
* :func:`symmetric_split` -- in each group of modes of equal frequency (``1e-5`` relative) the
  orthogonal combinations that are eigenvectors of the mirror map (eigenvalue ``+1``:
  symmetric, ``-1``: antisymmetric) as seen by the aerodynamics (the normal-wash of each mode
  on the rings and its generalised-force row, both permuted by ``P``); any orthogonal
  combination of modes of one frequency is again a mass-orthonormal set of modes of that
  frequency, so the structure is unchanged (the frequencies of a group, equal to about
  ``1e-7`` on the HALE wing, are set to their mean); the model is then rotated into the new
  basis (:func:`rotate_modes`) and each half is the model restricted to its modes
  (:func:`select_modes`): a symmetric motion induces a symmetric flow, which exerts no
  generalised force on an antisymmetric mode, so each half's eigenvalues are exactly those of
  the coupled problem (plus uncoupled aerodynamic ones);
* :func:`inert_modes` -- modes the air does not couple (input columns times output row below
  ``1e-12`` of the largest, relative; e.g. the edgewise modes of a flat wing at zero
  incidence): their coupled eigenvalues are ``i omega`` at every speed and density to
  round-off (neutral, never flutter), so they are reported without being tracked.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..coupling.linear.modal_aero import ModalAerodynamics, ModalBasis
from ..lti import DiscreteLTI

INERT_TOLERANCE = 1e-12
"""Product of a mode's relative input and output coupling below which it is inert."""
SYMMETRY_TOLERANCE = 1e-6
"""Largest departure of a mirror-map eigenvalue from +-1 (relative) accepted as a symmetry."""
DEGENERATE_TOLERANCE = 1e-5
"""Relative frequency difference below which modes form one group of equal frequency."""


def mirror_permutation(ma: ModalAerodynamics, rtol: float = 1e-8
                       ) -> tuple[np.ndarray, np.ndarray] | None:
    """The ring and wake-ring permutations of the mirror image about the x-z plane, if the
    lattice is one mirrored surface (strips reversed) and its influence coefficients are
    invariant under them; else ``None``.

    Parameters
    ----------
    ma
        Modal aerodynamics (rings ordered row by row, spanwise index fastest, appendix A).
    rtol
        Relative tolerance of the invariance check.
    """
    table = np.asarray(ma.wake_table)
    ns = table.shape[1]
    k = ma.n_rings
    if ns < 2 or k % ns:
        return None
    m = k // ns
    strips = np.arange(ns)[::-1]
    rings = (np.arange(m)[:, None] * ns + strips[None, :]).ravel()
    if not np.array_equal(np.asarray(ma.strip_te)[strips], np.asarray(ma.strip_te)[::-1]):
        return None
    wake = np.empty(ma.n_wake, dtype=np.int64)
    wake[table.ravel()] = table[:, strips].ravel()
    a0, aw0 = ma.A0, ma.Aw0
    scale = max(float(np.abs(a0).max(initial=0.0)), 1e-300)
    if np.abs(a0[np.ix_(rings, rings)] - a0).max(initial=0.0) > rtol * scale:
        return None
    if aw0.size and np.abs(aw0[np.ix_(rings, wake)] - aw0).max(initial=0.0) > rtol * scale:
        return None
    return rings, wake


def _coupling(ma: ModalAerodynamics) -> np.ndarray:
    """``(3K, nm)``: each mode's normal-wash per unit ``q'`` and ``q`` and its generalised-force
    row over the ring circulations."""
    nm = ma.n_modes
    b = ma.boundary
    return np.vstack([b[:, :nm], b[:, nm:2 * nm], ma.C_gamma[:nm].T])


def inert_modes(aero: ModalAerodynamics | DiscreteLTI, n_modes: int,
                tol: float = INERT_TOLERANCE) -> np.ndarray:
    """Modes with no aerodynamic coupling: ``(nm,)`` bool.

    A mode enters the coupled problem through the product of its input columns (``q'`` and
    ``q``: normal-wash and feedthrough) and its output row (``Q``): the first-order change of
    its eigenvalue is proportional to both. It is inert when the product of the two, each
    relative to the largest over the modes, is at most ``tol``; the eigenvalue then moves from
    ``i omega`` by about ``tol`` of the change of a fully coupled mode (``1e-12``: below the
    round-off of the eigenvalues). On the HALE wing at zero incidence the edgewise pair
    couples at ``3e-9`` in and out (product ``1e-17``): its eigenvalue's real part is round-off
    (``1e-14`` 1/s) at every speed.

    Parameters
    ----------
    aero
        Modal aerodynamics, or an aerodynamic :class:`~aeroctrl.lti.DiscreteLTI` with inputs
        ``[q'; q; ...]`` and outputs ``Q``.
    n_modes
        Number of modes ``nm``.
    tol
        Relative tolerance.
    """
    nm = n_modes
    if isinstance(aero, ModalAerodynamics):
        b = np.abs(aero.boundary[:, :2 * nm])
        c = np.abs(np.hstack([aero.C_gamma, aero.C_wake, aero.C_rate])[:nm])
        d = np.abs(aero.D[:nm, :2 * nm])
    else:
        def dense(m):
            return np.abs(m.toarray() if hasattr(m, "toarray") else np.asarray(m))

        b = dense(aero.B)[:, :2 * nm]
        c = dense(aero.C)[:nm]
        d = dense(aero.D)[:nm, :2 * nm]
    size_in = np.maximum(np.maximum(b[:, :nm].max(axis=0, initial=0.0),
                                    b[:, nm:].max(axis=0, initial=0.0)),
                         np.maximum(d[:, :nm].max(axis=0, initial=0.0),
                                    d[:, nm:].max(axis=0, initial=0.0)))
    size_out = np.maximum(c.max(axis=1, initial=0.0), d.max(axis=1, initial=0.0))
    top_in, top_out = float(size_in.max(initial=0.0)), float(size_out.max(initial=0.0))
    if top_in == 0.0 or top_out == 0.0:
        return np.ones(nm, bool)
    return (size_in / top_in) * (size_out / top_out) <= tol


def rotate_modes(ma: ModalAerodynamics, r: np.ndarray, frequencies_hz: np.ndarray
                 ) -> ModalAerodynamics:
    """The model in the modes ``Phi R`` (``R`` orthogonal, mixing modes of equal frequency).

    Parameters
    ----------
    ma
        Modal aerodynamics.
    r
        ``(nm, nm)`` orthogonal matrix.
    frequencies_hz
        ``(nm,)`` frequencies of the new modes (Hz).
    """
    nm = ma.n_modes
    rt = r.T
    b = ma.boundary.copy()
    b[:, :nm] = ma.boundary[:, :nm] @ r
    b[:, nm:2 * nm] = ma.boundary[:, nm:2 * nm] @ r
    d = rt @ ma.D
    d[:, :nm] = d[:, :nm] @ r
    d[:, nm:2 * nm] = d[:, nm:2 * nm] @ r
    basis = ModalBasis(np.asarray(frequencies_hz, float), ma.basis.shapes @ r,
                       ma.basis.outputs @ r, ma.basis.output_names)
    gust = ma.gust
    if gust is not None:
        gust = replace(gust, feedthrough=rt @ gust.feedthrough)
    return replace(ma, boundary=b, C_gamma=rt @ ma.C_gamma, C_wake=rt @ ma.C_wake,
                   C_rate=rt @ ma.C_rate, D=d, basis=basis, gust=gust)


def select_modes(ma: ModalAerodynamics, modes: np.ndarray) -> ModalAerodynamics:
    """The model restricted to some of its modes (their inputs and generalised forces only).

    Parameters
    ----------
    ma
        Modal aerodynamics.
    modes
        Indices of the kept modes (0-based, increasing).
    """
    nm = ma.n_modes
    idx = np.asarray(modes, dtype=int)
    cols = np.concatenate([idx, nm + idx, np.arange(2 * nm, ma.n_inputs)])
    names = tuple(ma.input_names[i] for i in cols)
    basis = ModalBasis(ma.basis.frequencies_hz[idx], ma.basis.shapes[:, idx],
                       ma.basis.outputs[:, idx], ma.basis.output_names)
    gust = ma.gust
    if gust is not None:
        gust = replace(gust, feedthrough=gust.feedthrough[idx])
    return replace(ma, boundary=ma.boundary[:, cols], C_gamma=ma.C_gamma[idx],
                   C_wake=ma.C_wake[idx], C_rate=ma.C_rate[idx], D=ma.D[np.ix_(idx, cols)],
                   input_names=names, output_names=tuple(ma.output_names[i] for i in idx),
                   basis=basis, gust=gust)


@dataclass(frozen=True)
class SymmetrySplit:
    """A mirrored wing's modal aerodynamics in symmetric and antisymmetric modes.

    Attributes
    ----------
    model
        The model in the new basis (all modes).
    rotation
        ``(nm, nm)`` orthogonal ``R``: new modes ``Phi R`` (block diagonal over the groups of
        equal frequency).
    parity
        ``(nm,)`` ``+1`` symmetric, ``-1`` antisymmetric, ``0`` inert (uncoupled).
    """

    model: ModalAerodynamics
    rotation: np.ndarray
    parity: np.ndarray

    def half(self, parity: int) -> tuple[np.ndarray, ModalAerodynamics]:
        """The modes of one parity and the model restricted to them.

        Parameters
        ----------
        parity
            ``+1`` (symmetric) or ``-1`` (antisymmetric).
        """
        idx = np.flatnonzero(self.parity == parity)
        return idx, select_modes(self.model, idx)


def _equal_frequency_groups(f: np.ndarray, skip: np.ndarray, degenerate: float
                            ) -> list[list[int]]:
    """Groups of the modes not in ``skip`` whose frequencies ``f`` (ascending) lie within
    ``degenerate`` (relative) of the group's first."""
    groups: list[list[int]] = []
    for j in np.argsort(f, kind="stable"):
        if skip[j]:
            continue
        if groups and abs(f[j] - f[groups[-1][0]]) <= degenerate * max(f[j], 1e-300):
            groups[-1].append(int(j))
        else:
            groups.append([int(j)])
    return groups


TIE_TOLERANCE = 1e-8
"""Relative difference below which two eigenvalues' parts count as equal in
:func:`degenerate_order`."""


def degenerate_order(frequencies_hz: np.ndarray, values: np.ndarray,
                     skip: np.ndarray | None = None, parity: np.ndarray | None = None,
                     degenerate: float = DEGENERATE_TOLERANCE) -> np.ndarray:
    """Mode labels of a sweep that do not depend on the eigensolver's choice of in-vacuo modes.

    The in-vacuo modes of a group of equal frequency (a mirrored wing's pairs) are any
    orthonormal combination within their eigenspace, which differs between BLAS builds and
    CPUs, and a branch tracked from vacuum follows whichever member its start mode resembles.
    Within each group (frequencies within ``degenerate`` relative; of one ``parity`` if given)
    the branches are therefore numbered in order of their coupled eigenvalue ``values`` at the
    sweep's first speed: ascending imaginary part (frequency), then ascending real part
    (parts equal within :data:`TIE_TOLERANCE` of ``|lambda|`` count as equal).

    Parameters
    ----------
    frequencies_hz
        ``(nm,)`` in-vacuo frequencies (Hz).
    values
        ``(nm,)`` each mode's coupled eigenvalue at the first speed (rad/s).
    skip
        ``(nm,)`` modes left where they are (e.g. the inert ones).
    parity
        ``(nm,)`` classes that are never mixed (e.g. the mirror parity), or ``None``.
    degenerate
        Relative frequency difference of one group.

    Returns
    -------
    np.ndarray
        ``(nm,)`` integer permutation: label ``j`` carries the branch tracked from mode
        ``perm[j]`` (the identity where no group has two members).
    """
    import functools

    f = np.asarray(frequencies_hz, float)
    v = np.asarray(values, complex)
    skip = np.zeros(f.size, bool) if skip is None else np.asarray(skip, bool)
    cls = np.zeros(f.size, int) if parity is None else np.asarray(parity, int)

    def before(a: int, b: int) -> int:
        tol = TIE_TOLERANCE * max(abs(v[a]), abs(v[b]), 1e-300)
        for pa, pb in ((v[a].imag, v[b].imag), (v[a].real, v[b].real)):
            if abs(pa - pb) > tol:
                return -1 if pa < pb else 1
        return 0

    perm = np.arange(f.size)
    for c in np.unique(cls):
        for g in _equal_frequency_groups(f, skip | (cls != c), degenerate):
            if len(g) > 1:
                perm[sorted(g)] = sorted(sorted(g), key=functools.cmp_to_key(before))
    return perm


def symmetric_split(ma: ModalAerodynamics, degenerate: float = DEGENERATE_TOLERANCE,
                    tol: float = SYMMETRY_TOLERANCE) -> SymmetrySplit | None:
    """Symmetric and antisymmetric modes of a mirrored wing (module docstring), or ``None`` if
    the lattice is not one mirrored surface or the modes do not split cleanly.

    Parameters
    ----------
    ma
        Modal aerodynamics of a clamped wing.
    degenerate
        Relative frequency difference of one group of equal frequency.
    tol
        Largest departure of the mirror-map eigenvalues from +-1.
    """
    perm = mirror_permutation(ma)
    if perm is None:
        return None
    rings, _ = perm
    nm = ma.n_modes
    f = ma.basis.frequencies_hz
    inert = inert_modes(ma, nm)
    x = _coupling(ma)
    k = ma.n_rings
    px = np.vstack([x[rings], x[k + rings], x[2 * k + rings]])
    groups = _equal_frequency_groups(f, inert, degenerate)
    r = np.eye(nm)
    parity = np.zeros(nm, dtype=int)
    freq = f.copy()
    for g in groups:
        xg, pg = x[:, g], px[:, g]
        gram = xg.T @ xg
        t = np.linalg.solve(gram, xg.T @ pg)
        t = 0.5 * (t + t.T)
        mu, v = np.linalg.eigh(t)
        if np.any(np.abs(np.abs(mu) - 1.0) > tol):
            return None
        r[np.ix_(g, g)] = v
        parity[g] = np.where(mu > 0, 1, -1)
        freq[g] = f[g].mean()
    if not np.any(parity == 1) or not np.any(parity == -1):
        return None
    return SymmetrySplit(rotate_modes(ma, r, freq), r, parity)
