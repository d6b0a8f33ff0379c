"""Body-freedom flutter of the swept flying wing from the free-flying linear model (thesis 5.4.2,
fig 5.18), at coarse lattices, about (a) the level-flight trim with gravity and (b) undeformed,
unloaded flight without gravity.

The free-flying coupled model (route (b), :func:`aeroctrl.coupling.linear.coupled.physical_model`
with the rigid-body states of eq 3.38), ``models/swept_flying_wing.toml`` (baseline lumped masses
at 10 % span) at rho = 1.225:

(a) trimmed (the thesis's reference): at every speed the case is trimmed in level flight
    (:func:`aeroctrl.coupling.trim.solve_trim`: alpha, elevator = the outer surfaces, thrust,
    deformation, gravity 9.81 m/s^2) and linearised about that trim (gravity's stiffness, the
    trim's load stiffness), 20-50 m/s (below about 18 m/s there is no level flight within
    20 deg).  A loaded reference holds at its own speed only, so each speed is a new model; the
    short-period, first-symmetric-bending and phugoid roots are followed by shift-invert
    eigensolves near the previous root (identified at ``V_ID`` by frequency band and by the
    symmetry of the eigenvector), and the bending root's zero crossing by secant steps on new
    trims.
(b) untrimmed: one model about the undeformed wing without gravity (``flight.gravity = false``,
    zero incidence) rescaled to every speed; the same shift-invert tracking of the bending root
    (``bending_crossing``); with ``--untrimmed-locus`` also the dense root locus of every root
    at 4-50 m/s (``run_panels``, minutes under load).

The discrete-time model's step is the aerodynamic one, ``c / (M V)``.

With the lumped masses' rotary inertias (``studies/sfw_geometry.py``) the model's first
symmetric bending is 5.06 Hz in vacuo (thesis 5.15 Hz), so the thesis's BFF speeds (fig 5.18/5.19:
40, 42, 54 m/s at 10/20/30 % span) are the comparison.  The short period and the bending root
merge before the crossing; either tracked branch may be the one that goes unstable, and the BFF
speed is the first crossing of the two (:func:`bff_speed`).  ``--masses 0.2 0.3`` adds the
20 % and 30 % configurations about the untrimmed reference.

Writes ``studies/results/sfw_bff_linear.json`` and ``sfw_bff_linear.png``.  Run:
``python studies/sfw_bff_linear.py [--panels M N ...] [--masses F ...]
[--bending-only M N ...]`` (about 10 min at 4 x 8 with ``--masses 0.2 0.3`` on a loaded
machine); ``--append --bending-only 6 12`` adds the 6 x 12 crossings to the committed results
(another 5-10 min).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import scipy.linalg as sl

from aeroctrl import load_case
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.coupling.linear.coupled import physical_state_slices
from aeroctrl.io import write_json_atomic
from aeroctrl.plotting import save_figure

OUT = Path(__file__).resolve().parent / "results"
CASE = Path(__file__).resolve().parents[1] / "models" / "swept_flying_wing.toml"
RHO = 1.225
V_ID = 30.0  # m/s: where the branches are identified (every elastic mode below Nyquist / 2)
UNTRIMMED = {"flight.gravity": False}  # (b): undeformed, unloaded, no gravity
THESIS_BFF = {"10% span": 40.0, "20% span": 42.0, "30% span": 54.0}  # m/s, fig 5.18


def spectrum(lin, v: float, vectors: bool = False):
    """Continuous-time eigenvalues ``s`` (1/s) of the model at ``v`` (upper half plane, below
    40 Hz, |Re s| < 40), with the symmetry indicator of each if ``vectors``."""
    sys = lin.physical(velocity=v, density=RHO, sparse=False)
    out = sl.eig(np.asarray(sys.A), np.asarray(sys.E), right=vectors)
    lam, vec = (out if vectors else (out, None))
    ok = np.isfinite(lam) & (np.abs(lam) > 0)
    s = np.log(lam[ok].astype(complex)) / sys.time_step_seconds
    keep = (s.imag >= -1e-9) & (s.imag < 2 * np.pi * 40) & (np.abs(s.real) < 40)
    s = s[keep]
    if not vectors:
        return s, None, np.pi / sys.time_step_seconds / (2 * np.pi)
    model = lin.system.model
    eta = physical_state_slices(lin.lm, model)["eta"]
    d0, d1 = (model.node_dof[model.tip_node(m)] + 2 for m in (0, 1))
    x = vec[:, ok][:, keep][eta]
    a, b = x[d0], x[d1]
    sym = (np.abs(a + b) - np.abs(a - b)) / np.maximum(np.abs(a) + np.abs(b), 1e-300)
    return s, sym, np.pi / sys.time_step_seconds / (2 * np.pi)


def identify(s: np.ndarray, sym: np.ndarray) -> dict[str, complex]:
    """The short period (lowest symmetric oscillatory root below 4 Hz), the first symmetric
    bending (least damped symmetric root at 4-12 Hz) and the least damped antisymmetric root
    above 12 Hz."""
    f = s.imag / (2 * np.pi)
    out = {}
    sel = np.nonzero((sym > 0.5) & (f > 0.3) & (f < 4))[0]
    out["short period"] = s[sel[np.argmin(f[sel])]]
    sel = np.nonzero((sym > 0.5) & (f > 4) & (f < 12) & (s.real > -5))[0]
    out["1st symmetric bending"] = s[sel[np.argmax(s[sel].real)]]
    sel = np.nonzero((sym < -0.5) & (f > 12) & (s.real > -5))[0]
    out["antisymmetric, 20-30 Hz"] = s[sel[np.argmax(s[sel].real)]]
    return out


def crossing(lin, branch_v: np.ndarray, branch_s: np.ndarray, iters: int = 3):
    """Speed and frequency where a tracked branch's real part crosses zero (secant on dense
    spectra), or ``None``."""
    re = branch_s.real
    idx = np.nonzero((re[:-1] < 0) & (re[1:] >= 0))[0]
    if idx.size == 0:
        return None
    i = int(idx[0])
    va, vb, sa, sb = branch_v[i], branch_v[i + 1], branch_s[i], branch_s[i + 1]
    for _ in range(iters):
        vc = va - sa.real * (vb - va) / (sb.real - sa.real)
        s, _, _ = spectrum(lin, vc)
        guess = sa + (sb - sa) * (vc - va) / (vb - va)
        sc = s[np.argmin(np.abs(s - guess))]
        if sc.real < 0:
            va, sa = vc, sc
        else:
            vb, sb = vc, sc
    vc = va - sa.real * (vb - va) / (sb.real - sa.real)
    return float(vc), float((sa.imag + (sb.imag - sa.imag) * (vc - va) / (vb - va))
                            / (2 * np.pi))


def run_panels(m: int, n: int, speeds: np.ndarray, wake: float) -> dict:
    t0 = time.perf_counter()
    case = load_case(CASE, {"aero.chordwise_panels": m, "aero.spanwise_panels": n,
                            "aero.wake_chords": wake, "flight.velocity": V_ID, **UNTRIMMED})
    lin = build_linear(case, LinearSettings(n_modes=8, gust=False))
    s_id, sym, _ = spectrum(lin, V_ID, vectors=True)
    ids = identify(s_id, sym)
    spectra = {float(v): spectrum(lin, float(v)) for v in speeds}
    branches = {}
    for name, s0 in ids.items():
        track = {}
        for direction in (1, -1):
            prev = s0
            vs = speeds[speeds >= V_ID] if direction > 0 else speeds[speeds < V_ID][::-1]
            for v in vs:
                s, _, nyq = spectra[float(v)]
                cand = s[np.argmin(np.abs(s - prev))]
                if cand.imag / (2 * np.pi) > 0.5 * nyq or abs(cand - prev) > 0.25 * abs(prev):
                    break  # unresolved (above Nyquist / 2) or lost
                track[float(v)] = cand
                prev = cand
        vv = np.array(sorted(track))
        ss = np.array([track[v] for v in vv])
        cross = crossing(lin, vv, ss)
        branches[name] = {"speeds": vv.tolist(), "real": ss.real.tolist(),
                          "frequency_hz": (ss.imag / (2 * np.pi)).tolist(),
                          "damping_ratio": (-ss.real / np.abs(ss)).tolist(),
                          "instability_speed": None if cross is None else cross[0],
                          "instability_frequency_hz": None if cross is None else cross[1]}
    unstable = {float(v): [[float(x.real), float(x.imag / (2 * np.pi))]
                           for x in spectra[float(v)][0] if x.real > 1e-6]
                for v in speeds}
    return {"panels": [m, n], "wake_chords": wake,
            "states": int(lin.physical(sparse=True).n_states),
            "elastic_frequencies_hz_in_vacuo": lin.basis.frequencies_hz.tolist(),
            "identified_at": V_ID,
            "branches": branches,
            "all_unstable_roots": {str(k): v for k, v in unstable.items()},
            "all_roots": {str(v): [[float(x.real), float(x.imag / (2 * np.pi))]
                                   for x in spectra[float(v)][0]] for v in speeds},
            "time_s": time.perf_counter() - t0}


def eig_near(sys, s_guess: complex, k: int = 4, vectors: bool = False):
    """The ``k`` eigenvalues ``s`` (1/s) of a descriptor model nearest ``s_guess`` (shift-invert,
    one sparse LU of ``A - exp(s_guess dt) E``), and their vectors if ``vectors``."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    dt = sys.time_step_seconds
    a, e = sp.csc_matrix(sys.A), sp.csc_matrix(sys.E)
    sig = np.exp(s_guess * dt)
    lu = spla.splu((a - sig * e).astype(complex).tocsc())
    op = spla.LinearOperator(a.shape, matvec=lambda x: lu.solve(e @ x), dtype=complex)
    if vectors:
        mu, vec = spla.eigs(op, k=k)
        return np.log(sig + 1.0 / mu) / dt, vec
    return np.log(sig + 1.0 / spla.eigs(op, k=k, return_eigenvectors=False)) / dt


def roots_near(lin, v: float, s_guess: complex, k: int = 4) -> np.ndarray:
    """:func:`eig_near` of an unloaded model rescaled to ``v``."""
    return eig_near(lin.physical(velocity=v, density=RHO), s_guess, k)


# --- (a) about the level-flight trim, and the same tracking about the untrimmed reference -------
BRANCHES = {  # guess at V_ID (1/s), frequency band (Hz), which eigenvectors qualify
    # at 4 x 8, 30 m/s: short period 1.8 Hz, first symmetric bending 4.4 Hz (5.0 Hz in vacuo);
    # they merge at 36-40 m/s, the bands overlap where they do (each branch follows the nearest
    # qualifying root: either may be the one that goes unstable, :func:`bff_speed`).  The short
    # period's band starts at 0.2 Hz: with the masses at 30 % span on the 4 x 20 lattice it is
    # 0.51 Hz at 30 m/s (4 x 10: 1.20 Hz), which a 0.8 Hz floor lost; the trimmed phugoid is at
    # most 0.11 Hz (20 m/s) and the untrimmed model has none.
    "short period": (-2.0 + 2j * np.pi * 1.8, (0.2, 3.8), "longitudinal"),
    "1st symmetric bending": (-2.3 + 2j * np.pi * 4.4, (2.5, 12.0), "symmetric"),
    "phugoid": (-0.02 + 0.45j, (0.02, 0.3), "longitudinal"),
}


def mass_overrides(span_fraction: float) -> dict:
    """Case overrides putting both lumped masses at ``span_fraction`` of the span."""
    return {f"beam.lumped_masses.{k}.span_fraction": span_fraction for k in range(2)}


def bff_speed(run: dict) -> tuple[float | None, float | None, str | None]:
    """BFF speed (m/s), frequency (Hz) and branch: the first zero crossing of the short-period
    and first-symmetric-bending branches (after they merge, the unstable root may be tracked
    from either)."""
    best = (None, None, None)
    for name in ("short period", "1st symmetric bending"):
        b = run["branches"].get(name)
        if b and b["instability_speed"] is not None and (
                best[0] is None or b["instability_speed"] < best[0]):
            best = (b["instability_speed"], b["instability_frequency_hz"], name)
    return best


def indicators(lin, vec: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per eigenvector: symmetry from the two tip nodes' vertical displacements (+1 symmetric,
    -1 antisymmetric) and the in-plane share ``(|v_x| + |v_z|) / |v|`` of the body velocity
    (1: longitudinal)."""
    model = lin.system.model
    sl = physical_state_slices(lin.lm, model)
    d0, d1 = (model.node_dof[model.tip_node(m)] + 2 for m in (0, 1))
    x = vec[sl["eta"]]
    a, b = x[d0], x[d1]
    sym = (np.abs(a + b) - np.abs(a - b)) / np.maximum(np.abs(a) + np.abs(b), 1e-300)
    v = np.abs(vec[sl["rigid_body"]][:3])
    return sym, (v[0] + v[2]) / np.maximum(v.sum(axis=0), 1e-300)


def qualifying(lin, sys, near: complex, band: tuple[float, float], kind: str,
               k: int = 10) -> np.ndarray:
    """The eigenvalues ``s`` (1/s) among the ``k`` nearest ``near`` whose frequency is inside
    ``band`` (Hz) and whose eigenvector is of ``kind`` ("symmetric", "antisymmetric" or
    "longitudinal", :func:`indicators`)."""
    s, vec = eig_near(sys, near, k=k, vectors=True)
    sym, lon = indicators(lin, vec)
    f = s.imag / (2 * np.pi)
    which = {"symmetric": sym > 0.5, "antisymmetric": sym < -0.5}.get(kind, lon > 0.5)
    return s[(f > band[0]) & (f < band[1]) & which]


def pick(lin, sys, guess: complex, band: tuple[float, float], kind: str) -> complex | None:
    """The qualifying eigenvalue nearest ``guess`` (``None`` if none of the ten nearest)."""
    c = qualifying(lin, sys, guess, band, kind)
    return None if c.size == 0 else complex(c[np.argmin(np.abs(c - guess))])


def follow(candidates, speeds: np.ndarray, v_id: float, guess: complex,
           max_jump: float = 0.35, until_unstable: bool = False
           ) -> tuple[dict[float, complex], dict[str, str]]:
    """A root identified at ``v_id`` (the candidate nearest ``guess``) and followed up and down
    ``speeds`` by the candidate nearest the previous root.

    Parameters
    ----------
    candidates : callable
        ``candidates(v, near) -> (roots, limit_hz)``: the qualifying roots (1/s, complex array)
        near ``near`` at speed ``v`` (m/s), and the highest frequency (Hz) resolved there.
    speeds : ndarray, shape (n,)
        Speeds (m/s) to follow the root to.
    v_id : float
        Speed (m/s) where the root is identified.
    guess : complex
        Root (1/s) to identify at ``v_id``.
    max_jump : float
        Largest step between consecutive roots, as a fraction of the previous ``|s|``.
    until_unstable : bool
        Stop upwards at the first speed where the root is unstable (enough to bracket its first
        crossing, :func:`refine_crossing`).

    Returns
    -------
    branch : dict
        Speed (m/s) -> root (1/s), ascending in speed.
    stops : dict
        Why the branch ends, for "up" and "down" ("end of speeds", "unstable at ...",
        "no qualifying root at ...", "jump of ...", "above the resolved frequency ...") or,
        if it was not identified, {"identified": "no qualifying root ..."}: a branch is never
        lost silently.
    """
    c0, _ = candidates(v_id, guess)
    if c0.size == 0:
        return {}, {"identified": f"no qualifying root near {guess:.3f} 1/s at {v_id:g} m/s"}
    s0 = complex(c0[np.argmin(np.abs(c0 - guess))])
    out, stops = {float(v_id): s0}, {}
    for key, vs in (("up", speeds[speeds > v_id]), ("down", speeds[speeds < v_id][::-1])):
        prev, stops[key] = s0, "end of speeds"
        for v in vs:
            c, limit = candidates(float(v), prev)
            if c.size == 0:
                stops[key] = f"no qualifying root at {v:g} m/s"
                break
            cand = complex(c[np.argmin(np.abs(c - prev))])
            if abs(cand - prev) > max_jump * abs(prev):
                stops[key] = (f"jump of {abs(cand - prev) / abs(prev):.0%} of |s| at {v:g} m/s "
                              f"(to {cand:.3f} 1/s)")
                break
            if cand.imag / (2 * np.pi) > limit:
                stops[key] = f"above the resolved frequency {limit:.1f} Hz at {v:g} m/s"
                break
            out[float(v)] = prev = cand
            if until_unstable and key == "up" and cand.real > 0:
                stops[key] = f"unstable at {v:g} m/s"
                break
    return dict(sorted(out.items())), stops


def refine_crossing(candidates, branch: dict[float, complex], iters: int = 2,
                    tol: float = 0.0) -> tuple[float | None, float | None]:
    """Speed (m/s) and frequency (Hz) where a followed branch's real part first crosses zero
    upwards: regula falsi (Illinois) on the bracketing pair of ``branch``, a new root
    (the candidate nearest the interpolated one) at each step, at most ``iters`` steps or until
    the bracket is narrower than ``tol`` (m/s); ``(None, None)`` without an upward crossing.
    ``candidates`` as in :func:`follow`."""
    vv, ss = np.array(list(branch)), np.array(list(branch.values()))
    idx = np.nonzero((ss.real[:-1] < 0) & (ss.real[1:] >= 0))[0]
    if idx.size == 0:
        return None, None
    i = int(idx[0])
    va, vb, sa, sb = float(vv[i]), float(vv[i + 1]), complex(ss[i]), complex(ss[i + 1])
    fa, fb, side = sa.real, sb.real, 0  # Illinois: the retained end's value is halved
    for _ in range(iters):
        if vb - va <= tol:
            break
        vc = va - fa * (vb - va) / (fb - fa)
        guess = sa + (sb - sa) * (vc - va) / (vb - va)
        c, _ = candidates(vc, guess)
        if c.size == 0:
            break
        sc = complex(c[np.argmin(np.abs(c - guess))])
        if sc.real < 0:
            va, sa, fa = vc, sc, sc.real
            fb = fb / 2 if side == -1 else fb
            side = -1
        else:
            vb, sb, fb = vc, sc, sc.real
            fa = fa / 2 if side == 1 else fa
            side = 1
    vc = va - sa.real * (vb - va) / (sb.real - sa.real)
    return float(vc), float((sa.imag + (sb.imag - sa.imag) * (vc - va) / (vb - va))
                            / (2 * np.pi))


def sfw_candidates(model_at, band: tuple[float, float], kind: str):
    """:func:`follow`'s ``candidates`` for the SFW: :func:`qualifying` roots of
    ``model_at(v) -> (lin, sys)``, resolved to half the Nyquist frequency."""
    def candidates(v: float, near: complex):
        lin, sys = model_at(float(v))
        return qualifying(lin, sys, near, band, kind), 0.25 / sys.time_step_seconds
    return candidates


def track(model_at, speeds: np.ndarray, guess: complex, band, kind: str,
          until_unstable: bool = False) -> tuple[dict[float, complex], dict[str, str]]:
    """A branch identified at ``V_ID`` near ``guess`` and followed to every speed by the nearest
    qualifying root (:func:`follow`): the branch and why it stops (lost: a jump above 35 % of
    |s| or no qualifying root; above Nyquist / 2; or the end of ``speeds``)."""
    return follow(sfw_candidates(model_at, band, kind), speeds, V_ID, guess,
                  until_unstable=until_unstable)


def secant_crossing(model_at, branch: dict, band, kind: str, iters: int = 2, tol: float = 0.0):
    """:func:`refine_crossing` of an SFW branch on new models (``model_at``)."""
    return refine_crossing(sfw_candidates(model_at, band, kind), branch, iters, tol)


def lost(stops: dict[str, str]) -> str | None:
    """Why a branch was lost (not identified, or stopped upwards before the end of the speeds
    other than by the resolved frequency), else ``None``."""
    if "identified" in stops:
        return stops["identified"]
    up = stops.get("up", "")
    return None if up == "end of speeds" or up.startswith(("above the resolved", "unstable")) \
        else up


def run_tracks(m: int, n: int, wake: float, speeds: np.ndarray, trimmed: bool,
               names: tuple[str, ...] = tuple(BRANCHES), span_fraction: float = 0.1,
               crossing_iters: int = 2, crossing_tol: float = 0.0) -> dict:
    """The tracked branches (``names``) and their crossings about the trim (a new trim and
    model at every speed) or about the untrimmed reference (one model, rescaled), with the
    lumped masses at ``span_fraction``; each crossing refined by at most ``crossing_iters``
    Illinois steps or to a bracket of ``crossing_tol`` (m/s)."""
    t0 = time.perf_counter()
    over = {"aero.chordwise_panels": m, "aero.spanwise_panels": n, "aero.wake_chords": wake,
            **mass_overrides(span_fraction)}
    models: dict[float, tuple] = {}
    if trimmed:
        def model_at(v: float):
            if v not in models:
                lin = build_linear(load_case(CASE, {**over, "flight.velocity": v,
                                                    "flight.gravity": True}),
                                   LinearSettings(n_modes=8, gust=False))
                models[v] = (lin, lin.physical())
                t = lin.trim
                print(f"{m}x{n} trim at {v:.2f} m/s: alpha {np.degrees(t.alpha):.3f} deg, "
                      f"elevator {np.degrees(t.elevator):.3f} deg, thrust {t.thrust:.2f} N",
                      flush=True)
            return models[v]
    else:
        base = build_linear(load_case(CASE, {**over, "flight.velocity": V_ID, **UNTRIMMED}),
                            LinearSettings(n_modes=8, gust=False))

        def model_at(v: float):
            if v not in models:
                models[v] = (base, base.physical(velocity=v, density=RHO))
            return models[v]
    branches = {}
    for name, (guess, band, kind) in BRANCHES.items():
        if name not in names or (name == "phugoid" and not trimmed):
            continue  # no gravity: no phugoid
        b, stops = track(model_at, speeds, guess, band, kind)
        vc, fc = (secant_crossing(model_at, b, band, kind, iters=crossing_iters,
                                  tol=crossing_tol) if b else (None, None))
        s_arr = np.array(list(b.values()))
        branches[name] = {"speeds": list(b), "real": s_arr.real.tolist(),
                          "frequency_hz": (s_arr.imag / (2 * np.pi)).tolist(),
                          "damping_ratio": (-s_arr.real / np.abs(s_arr)).tolist(),
                          "instability_speed": vc, "instability_frequency_hz": fc,
                          "stops": stops, "lost": lost(stops)}
        print(f"{m}x{n} {'trimmed' if trimmed else 'untrimmed'}: {name}: tracked "
              f"{min(b, default=0):.0f}-{max(b, default=0):.0f} m/s ({stops}), instability "
              f"{vc} m/s at {fc} Hz", flush=True)
        if lost(stops) and vc is None:
            print(f"WARNING {m}x{n}, masses at {span_fraction:g}: {name} lost before any "
                  f"crossing: {lost(stops)}", flush=True)
    out = {"panels": [m, n], "wake_chords": wake, "identified_at": V_ID, "branches": branches,
           "span_fraction": span_fraction}
    out["bff_speed"], out["bff_frequency_hz"], out["bff_branch"] = bff_speed(out)
    print(f"{m}x{n} {'trimmed' if trimmed else 'untrimmed'}, masses at {span_fraction:g}: BFF "
          f"{out['bff_speed']} m/s at {out['bff_frequency_hz']} Hz ({out['bff_branch']})",
          flush=True)
    if trimmed:
        out["trim"] = {str(v): {"alpha_deg": float(np.degrees(lin.trim.alpha)),
                                "elevator_deg": float(np.degrees(lin.trim.elevator)),
                                "thrust_N": lin.trim.thrust,
                                "newton_iterations": lin.trim.iterations}
                       for v, (lin, _) in sorted(models.items())}
    out["states"] = int(next(iter(models.values()))[1].n_states)
    out["time_s"] = time.perf_counter() - t0
    return out


#: the antisymmetric bending/torsion root of the thesis's second instability (fig 5.19: 150 m/s
#: 14.3 Hz at 20 % span, 121 m/s 12.45 Hz at 30 %): guess at V_ID, band (Hz)
ANTISYMMETRIC = (-1.0 + 2j * np.pi * 16.0, (9.0, 25.0))


def antisymmetric_flutter(m: int, n: int, wake: float, span_fraction: float,
                          speeds: np.ndarray, crossing_iters: int = 2,
                          crossing_tol: float = 0.0) -> dict:
    """The least damped antisymmetric root at 9-25 Hz (nearest 16 Hz at ``V_ID``) about the
    untrimmed reference, followed to ``speeds`` (one model, rescaled), and its crossing."""
    t0 = time.perf_counter()
    over = {"aero.chordwise_panels": m, "aero.spanwise_panels": n, "aero.wake_chords": wake,
            "flight.velocity": V_ID, **UNTRIMMED, **mass_overrides(span_fraction)}
    base = build_linear(load_case(CASE, over), LinearSettings(n_modes=8, gust=False))
    models: dict[float, tuple] = {}

    def model_at(v: float):
        if v not in models:
            models[v] = (base, base.physical(velocity=v, density=RHO))
        return models[v]

    guess, band = ANTISYMMETRIC
    b, stops = track(model_at, speeds, guess, band, "antisymmetric")
    vc, fc = (secant_crossing(model_at, b, band, "antisymmetric", iters=crossing_iters,
                              tol=crossing_tol) if b else (None, None))
    s_arr = np.array(list(b.values()))
    print(f"{m}x{n} untrimmed, masses at {span_fraction:g}: antisymmetric root tracked "
          f"{min(b, default=0):.0f}-{max(b, default=0):.0f} m/s ({stops}), instability {vc} m/s "
          f"at {fc} Hz",
          flush=True)
    return {"panels": [m, n], "wake_chords": wake, "span_fraction": span_fraction,
            "speeds": list(b), "real": s_arr.real.tolist(),
            "frequency_hz": (s_arr.imag / (2 * np.pi)).tolist(),
            "instability_speed": vc, "instability_frequency_hz": fc,
            "stops": stops, "lost": lost(stops), "states": int(models[V_ID][1].n_states),
            "in_vacuo_hz": base.basis.frequencies_hz.tolist(),
            "time_s": time.perf_counter() - t0}


def bending_crossing(m: int, n: int, wake: float, speeds=(36.0, 40.0, 44.0, 48.0, 52.0, 56.0)
                     ) -> dict:
    """The first symmetric bending root (least damped at 4.5-8.5 Hz near 6.5 Hz) at
    ``speeds`` and its zero crossing (linear interpolation then one secant step)."""
    case = load_case(CASE, {"aero.chordwise_panels": m, "aero.spanwise_panels": n,
                            "aero.wake_chords": wake, "flight.velocity": V_ID, **UNTRIMMED})
    lin = build_linear(case, LinearSettings(n_modes=8, gust=False))

    def bending(v, guess=-1.0 + 2j * np.pi * 6.5):
        r = roots_near(lin, v, guess)
        r = r[(r.imag > 2 * np.pi * 4.5) & (r.imag < 2 * np.pi * 8.5)]
        return r[np.argmax(r.real)]

    vs, ss = [], []
    for v in speeds:
        vs.append(v)
        ss.append(bending(v))
        print(f"{m}x{n} {v:.1f} m/s: bending {ss[-1].real:+.3f} 1/s, "
              f"{ss[-1].imag / (2 * np.pi):.3f} Hz", flush=True)
        if ss[-1].real > 0:
            break
    out = {"panels": [m, n], "speeds": vs, "real": [x.real for x in ss],
           "frequency_hz": [x.imag / (2 * np.pi) for x in ss], "instability_speed": None,
           "instability_frequency_hz": None}
    if len(ss) > 1 and ss[-1].real > 0 and ss[-2].real < 0:
        va, vb, sa, sb = vs[-2], vs[-1], ss[-2], ss[-1]
        vc = va - sa.real * (vb - va) / (sb.real - sa.real)
        sc = bending(vc, sa + (sb - sa) * (vc - va) / (vb - va))
        va, sa, vb, sb = (vc, sc, vb, sb) if sc.real < 0 else (va, sa, vc, sc)
        vc = va - sa.real * (vb - va) / (sb.real - sa.real)
        out["instability_speed"] = float(vc)
        out["instability_frequency_hz"] = float((sa.imag + (sb.imag - sa.imag) * (vc - va)
                                                 / (vb - va)) / (2 * np.pi))
    return out


def figure(results: dict) -> None:
    """Per lattice: the tracked root loci about the trim (solid) and the untrimmed reference
    (dashed), and the bending root's real part against speed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pairs = list(zip(results["trimmed"]["runs"], results["untrimmed"]["runs"], strict=True))
    fig, axes = plt.subplots(len(pairs), 2, figsize=(13, 5 * len(pairs)), squeeze=False)
    colours = {"short period": "C0", "1st symmetric bending": "C3", "phugoid": "C2"}
    for (ax, ax2), (tr, un) in zip(axes, pairs, strict=True):
        for run, style, label in ((tr, "-o", "trimmed"), (un, "--s", "untrimmed")):
            for name, b in run["branches"].items():
                ax.plot(b["real"], b["frequency_hz"], style, ms=3, color=colours[name],
                        label=f"{name} ({label})")
                if b["instability_speed"] is not None:
                    ax.annotate(f"{b['instability_speed']:.2f} m/s ({label})",
                                (0.0, b["instability_frequency_hz"]),
                                xytext=(6, 4 if label == "trimmed" else -12),
                                textcoords="offset points", fontsize=8)
            for name in ("short period", "1st symmetric bending"):
                b = run["branches"][name]
                ax2.plot(b["speeds"], b["real"], style, ms=3, color=colours[name],
                         label=f"{name} ({label})")
        for k, mc in enumerate(r for r in results["untrimmed"].get("mass_configurations", [])
                               if r["panels"] == tr["panels"]):
            if mc["bff_branch"] is None:
                continue
            b = mc["branches"][mc["bff_branch"]]
            ax2.plot(b["speeds"], b["real"], ":", color=f"C{4 + k}",
                     label=f"masses at {mc['span_fraction']:g}, {mc['bff_branch']} (untrimmed):"
                     f" BFF {mc['bff_speed']:.1f} m/s")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_xlim(-15, 12)
        ax.set_ylim(0, 12)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("frequency [Hz]")
        m, n = tr["panels"]
        ax.set_title(f"SFW tracked roots, rho = {RHO}, {m} x {n} panels per side")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
        ax2.axhline(0.0, color="k", lw=0.6)
        ax2.set_xlabel("speed [m/s]")
        ax2.set_ylabel("Re s [1/s]")
        ax2.set_title("body-freedom flutter: short period and first symmetric bending")
        ax2.grid(alpha=0.3)
        ax2.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, OUT / "sfw_bff_linear.png")
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--panels", type=int, nargs=2, action="append",
                   help="chordwise and spanwise (per side) panels; repeatable (default 4 8)")
    p.add_argument("--wake", type=float, default=8.0, help="wake length in root chords")
    p.add_argument("--step", type=float, default=2.0, help="speed step (m/s)")
    p.add_argument("--vmax", type=float, default=60.0, help="highest speed (m/s)")
    p.add_argument("--convergence", type=int, nargs=2, action="append",
                   help="panels of an untrimmed bending-branch-only crossing search "
                   "(repeatable)")
    p.add_argument("--bending-only", type=int, nargs=2, action="append",
                   help="panels of a trimmed and untrimmed bending-branch crossing at 30-54 m/s "
                   "(4 m/s steps; repeatable); with --append and --masses also the untrimmed "
                   "mass configurations at 30-70 m/s")
    p.add_argument("--append", action="store_true",
                   help="run only --bending-only and add it to the existing results JSON")
    p.add_argument("--masses-only", action="store_true",
                   help="with --append: only the --masses configurations at the --bending-only "
                   "lattices")
    p.add_argument("--figure", action="store_true",
                   help="only redraw the figure from the results JSON")
    p.add_argument("--masses", type=float, nargs="+", default=[],
                   help="extra lumped-mass span fractions tracked about the untrimmed "
                   "reference only (e.g. 0.2 0.3; thesis fig 5.19)")
    p.add_argument("--antisymmetric", type=float, nargs="+", default=[],
                   help="lumped-mass span fractions whose antisymmetric bending/torsion root "
                   "is tracked to 200 m/s about the untrimmed reference; with --append added "
                   "to the committed results")
    p.add_argument("--untrimmed-locus", action="store_true",
                   help="also the dense untrimmed root locus at 4-50 m/s (slow)")
    args = p.parse_args(argv)
    if args.append:
        return _append(args)
    if args.figure:
        import json

        results = json.loads((OUT / "sfw_bff_linear.json").read_text())
        figure(results)
        return results
    panels = args.panels or [[4, 8]]
    speeds = np.arange(20.0, args.vmax + 1e-9, args.step)
    trimmed = [run_tracks(m, n, args.wake, speeds, True) for m, n in panels]
    untrimmed = [run_tracks(m, n, args.wake, speeds, False) for m, n in panels]
    dense = [run_panels(m, n, np.arange(4.0, 50.0 + 1e-9, args.step), args.wake)
             for m, n in panels] if args.untrimmed_locus else []
    masses = [run_tracks(m, n, args.wake, speeds, False, span_fraction=f)
              for m, n in panels for f in args.masses]
    conv = [bending_crossing(m, n, args.wake) for m, n in (args.convergence or [])]
    extra = _bending_only(args)
    diff = _differences(list(zip(trimmed, untrimmed, strict=True)) + extra)
    results = {"case": CASE.name, "density": RHO, "thesis_bff_speed": THESIS_BFF,
               "trimmed": {"reference": "level-flight trim with gravity (9.81 m/s^2) at every "
                           "speed: alpha, elevator (outer surfaces), thrust, deformation",
                           "runs": trimmed},
               "untrimmed": {"reference": "undeformed, unloaded, no gravity, zero incidence",
                             "runs": untrimmed, "dense_root_locus": dense,
                             "mass_configurations": masses,
                             "bending_crossing_convergence": conv},
               "bending_only": [{"trimmed": a, "untrimmed": b} for a, b in extra],
               "bff_speed": diff}
    OUT.mkdir(exist_ok=True)
    write_json_atomic(OUT / "sfw_bff_linear.json", results)
    figure(results)
    return results


def _bending_only(args) -> list[tuple[dict, dict]]:
    """The trimmed and untrimmed short-period and bending branches at 30-54 m/s (4 m/s steps)
    for each ``--bending-only``."""
    coarse_v = np.arange(30.0, 54.0 + 1e-9, 4.0)
    bend = ("short period", "1st symmetric bending")
    return [(run_tracks(m, n, args.wake, coarse_v, True, bend),
             run_tracks(m, n, args.wake, coarse_v, False, bend))
            for m, n in (args.bending_only or [])]


def _differences(pairs: list[tuple[dict, dict]]) -> dict:
    """BFF speeds (m/s, :func:`bff_speed`) trimmed, untrimmed and their difference, per
    lattice."""
    diff = {}
    for tr, un in pairs:
        a, b = bff_speed(tr)[0], bff_speed(un)[0]
        diff[f"{tr['panels'][0]}x{tr['panels'][1]}"] = {
            "trimmed": a, "untrimmed": b,
            "difference": None if a is None or b is None else a - b}
    print("BFF (bending crossing):", diff)
    return diff


def _append(args) -> dict:
    """``--append``: the ``--bending-only`` runs added to the committed results (each run of
    the script stays under ten minutes)."""
    import json

    path = OUT / "sfw_bff_linear.json"
    results = json.loads(path.read_text())
    panels = args.panels or [[4, 8]]
    anti = [antisymmetric_flutter(m, n, args.wake, f, np.arange(30.0, 200.0 + 1e-9, 10.0))
            for m, n in panels for f in args.antisymmetric]
    if anti:
        keep = {(tuple(a["panels"]), a["span_fraction"]) for a in anti}
        results["antisymmetric_flutter"] = [
            a for a in results.get("antisymmetric_flutter", [])
            if (tuple(a["panels"]), a["span_fraction"]) not in keep] + anti
    extra = [] if args.masses_only else _bending_only(args)
    bend = ("short period", "1st symmetric bending")
    masses = [run_tracks(m, n, args.wake, np.arange(30.0, 70.0 + 1e-9, 4.0), False, bend,
                         span_fraction=f)
              for m, n in (args.bending_only or []) for f in args.masses]
    done = {(tuple(a["panels"]), a["span_fraction"]) for a in masses}
    results["untrimmed"]["mass_configurations"] = [
        a for a in results["untrimmed"].get("mass_configurations", [])
        if (tuple(a["panels"]), a["span_fraction"]) not in done] + masses
    results["bending_only"] = [e for e in results.get("bending_only", [])
                               if tuple(e["trimmed"]["panels"]) not in
                               {tuple(a["panels"]) for a, _ in extra}] + \
        [{"trimmed": a, "untrimmed": b} for a, b in extra]
    results["bff_speed"].update(_differences(extra))
    write_json_atomic(path, results)
    return results


if __name__ == "__main__":
    main()
