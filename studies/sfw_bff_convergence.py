"""Lattice convergence of the swept flying wing's body-freedom flutter (thesis 5.4.2, fig 5.19:
40 / 42 / 54 m/s with the lumped masses at 10 / 20 / 30 % span), with Richardson-type
extrapolation in the chordwise (M) and spanwise (N, per side) panel counts, and the
higher-speed antisymmetric bending/torsion root (thesis: 150 m/s 14.3 Hz at 20 %, 121 m/s
12.45 Hz at 30 %) on the finer lattices.

The model and the tracking are those of ``studies/sfw_bff_linear.py``: the free-flying linear
model about the undeformed, unloaded reference without gravity (untrimmed; the level-flight trim
moved the BFF by +0.09 to +0.10 m/s at 4 x 10, 6 x 10 and 4 x 20), rho = 1.225, 8 elastic
modes, the wake ``--wake`` root chords long (8, as that study), one model per lattice and mass
position rescaled to every speed.  The short period and the first symmetric bending are
identified at 30 m/s and followed by shift-invert eigensolves at 30, 34, ... m/s until they go
unstable; the BFF speed is the first zero crossing of either (after they merge either may carry
the unstable root), refined by Illinois steps on new models to a bracket of 5 mm/s.  Spanwise
panels only 10 or 20 per side, so that the lumped masses sit on beam nodes.

Extrapolation (:func:`extrapolate`, :func:`extrapolate_antisymmetric` for the antisymmetric
root): the observed order ``p`` from three chordwise sizes at one N, V(M) = V_inf + C M^-p,
only for a monotone sequence; spanwise from two sizes with an assumed order (1 and 2, both
reported); the two combined assuming the effects add.  The chordwise sizes are the three
finest uniform lattices where there are three (:func:`chordwise_sizes`): the lattice puts a
station on the 75 % hinge line, so M = 6 and 10 have longer panels behind it than ahead and
are not refinements of M = 4, 8, 12.

Writes ``studies/results/sfw_bff_convergence.json`` (each run adds to it: ``--lattice M N``,
repeatable) and ``sfw_bff_convergence.png``.  Run, e.g.:
``python studies/sfw_bff_convergence.py --lattice 4 10 --lattice 6 10``;
``--antisymmetric`` also follows the antisymmetric root to 200 m/s (masses at 20 and 30 %),
``--antisymmetric --antisymmetric-only`` adds it to a lattice's BFF records (with ``--static``
instead the real symmetric roots' crossing, a static pitch instability; ``--anti-from 10``
follows the antisymmetric root below 30 m/s, for a lattice where it is unstable there);
``--figure`` recomputes the extrapolation from the JSON and redraws.  Each run and mass
position is written to the JSON as it finishes.  On the loaded 2-core machine a lattice and
mass position took 1 min (4 x 10) to 4-9 min (8 x 20); the antisymmetric root 2-6 min more
(8 x 20: 2.2 / 3.3 min at 20 / 30 %, 12 x 10: 5.6 min at 20 %).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import json
import time
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from aeroctrl import load_case
from aeroctrl.coupling.linear.build import LinearSettings, build_linear
from aeroctrl.io import write_json_atomic
from aeroctrl.lattice import stations
from aeroctrl.plotting import save_figure

try:  # run as a script (studies/ on sys.path) or imported as studies.sfw_bff_convergence
    import sfw_bff_linear as bff
except ImportError:  # pragma: no cover
    from studies import sfw_bff_linear as bff

OUT = Path(__file__).resolve().parent / "results"
JSON = OUT / "sfw_bff_convergence.json"
MASSES = (0.1, 0.2, 0.3)
THESIS = {0.1: 40.0, 0.2: 42.0, 0.3: 54.0}  # m/s, fig 5.19 (text p. 100)
THESIS_ANTI = {0.2: (150.0, 14.3), 0.3: (121.0, 12.45)}  # m/s, Hz
BFF_SPEEDS = np.arange(30.0, 90.0 + 1e-9, 4.0)  # m/s (followed until unstable)
ANTI_SPEEDS = np.arange(30.0, 200.0 + 1e-9, 10.0)
STATIC_SPEEDS = np.arange(42.0, 62.0 + 1e-9, 4.0)
CROSSING_TOL = 0.005  # m/s: Illinois bracket
CROSSING_ITERS = 10


def _branch(b: dict, stops: dict, crossing: tuple) -> dict:
    s = np.array(list(b.values()))
    return {"speeds": list(b), "real": s.real.tolist(), "frequency_hz": (s.imag / (2 * np.pi))
            .tolist(), "stops": stops, "lost": bff.lost(stops),
            "instability_speed": crossing[0], "instability_frequency_hz": crossing[1]}


def static_candidates(model_at):
    """:func:`bff.follow`'s candidates for the real symmetric roots (|s| > 1e-3 1/s: not the
    rigid-body zeros): the non-oscillatory short period and a static pitch instability."""
    def candidates(v: float, near: complex):
        lin, sys = model_at(float(v))
        shift = near - 0.2 if abs(near) < 0.1 else near  # off the rigid-body zeros
        s, vec = bff.eig_near(sys, shift, k=12, vectors=True)
        sym, lon = bff.indicators(lin, vec)
        ok = (np.abs(s.imag) < 1e-6) & (np.abs(s) > 1e-3) & (sym > 0.5) & (lon > 0.5)
        return s[ok].real.astype(complex), np.inf
    return candidates


def static_crossing(model_at) -> dict:
    """The largest real symmetric root at ``STATIC_SPEEDS`` and its first zero crossing
    (Illinois steps on the root nearest the interpolated one)."""
    cand = static_candidates(model_at)
    top = {}
    for v in STATIC_SPEEDS:
        c, _ = cand(float(v), -0.5 + 0j)
        if c.size:
            top[float(v)] = complex(c[np.argmax(c.real)])
    cr = bff.refine_crossing(cand, top, CROSSING_ITERS, CROSSING_TOL)
    return {"speeds": list(top), "largest_real_root": [s.real for s in top.values()],
            "instability_speed": cr[0]}


def run(m: int, n: int, f: float, wake: float, antisymmetric: bool,
        previous: dict | None = None, static: bool = False,
        anti_speeds: np.ndarray = ANTI_SPEEDS) -> dict:
    """BFF (and, if ``antisymmetric``, the antisymmetric root's crossing, followed over
    ``anti_speeds`` in m/s) of one lattice with the lumped masses at span fraction ``f``; with
    a ``previous`` record of the same lattice only the antisymmetric root, added to it."""
    t0 = time.perf_counter()
    over = {"aero.chordwise_panels": m, "aero.spanwise_panels": n, "aero.wake_chords": wake,
            "flight.velocity": bff.V_ID, **bff.UNTRIMMED, **bff.mass_overrides(f)}
    base = build_linear(load_case(bff.CASE, over), LinearSettings(n_modes=8, gust=False))
    t_build = time.perf_counter() - t0
    models: dict[float, tuple] = {}

    def model_at(v: float):
        if v not in models:
            models[v] = (base, base.physical(velocity=v, density=bff.RHO))
        return models[v]

    rec = {"panels": [m, n], "wake_chords": wake, "span_fraction": f, "branches": {}}
    speeds = BFF_SPEEDS
    # the branch that goes unstable first (measured at 4-8 x 10: the bending up to 20 % span,
    # the short period at 30 %) first: the other is then followed to that speed only; the BFF
    # speed does not depend on the order, the number of eigensolves does
    order = ("1st symmetric bending", "short period") if f < 0.25 else \
        ("short period", "1st symmetric bending")
    for name in () if previous else order:
        guess, band, kind = bff.BRANCHES[name]
        b, stops = bff.track(model_at, speeds, guess, band, kind, until_unstable=True)
        if b and max(b.values(), key=lambda s: s.real).real > 0:
            # the BFF is the first crossing: the second branch is needed up to here only
            speeds = BFF_SPEEDS[BFF_SPEEDS <= max(b)]
        cr = bff.secant_crossing(model_at, b, band, kind, CROSSING_ITERS, CROSSING_TOL) \
            if b else (None, None)
        rec["branches"][name] = _branch(b, stops, cr)
        print(f"{m}x{n} wake {wake:g}, masses {f:g}: {name} {stops} -> {cr}", flush=True)
    if previous:
        rec = dict(previous)
    else:
        rec["bff_speed"], rec["bff_frequency_hz"], rec["bff_branch"] = bff.bff_speed(rec)
    if antisymmetric:
        t_anti = time.perf_counter()
        guess, band = bff.ANTISYMMETRIC
        b, stops = bff.track(model_at, anti_speeds, guess, band, "antisymmetric",
                             until_unstable=True)
        cr = bff.secant_crossing(model_at, b, band, "antisymmetric", CROSSING_ITERS,
                                 CROSSING_TOL) if b else (None, None)
        rec["antisymmetric"] = _branch(b, stops, cr)
        rec["antisymmetric"]["time_s"] = time.perf_counter() - t_anti
        print(f"{m}x{n} wake {wake:g}, masses {f:g}: antisymmetric {stops} -> {cr}", flush=True)
    if static:
        rec["static"] = static_crossing(model_at)
        print(f"{m}x{n} wake {wake:g}, masses {f:g}: static {rec['static']}", flush=True)
    if previous:
        return rec
    rec["states"] = int(model_at(bff.V_ID)[1].n_states)
    rec["models"] = len(models)
    rec["build_s"] = t_build
    rec["time_s"] = time.perf_counter() - t0
    print(f"{m}x{n} wake {wake:g}, masses {f:g}: BFF {rec['bff_speed']} m/s at "
          f"{rec['bff_frequency_hz']} Hz ({rec['bff_branch']}); {rec['states']} states, build "
          f"{t_build:.0f} s, total {rec['time_s']:.0f} s", flush=True)
    return rec


def observed_order(h: np.ndarray, v: np.ndarray) -> dict:
    """Richardson extrapolation from three sizes ``h`` (coarse to fine, e.g. 1/M) of ``v``:
    the order ``p`` with ``(v0 - v1) / (v1 - v2) = (h0^p - h1^p) / (h1^p - h2^p)``, the limit
    ``v_inf = v2 - C h2^p`` and the fine-grid convergence index (Roache, safety 1.25), or the
    reason there is none (a non-monotone sequence, or no order in 0.05-8)."""
    d1, d2 = v[0] - v[1], v[1] - v[2]
    out = {"h": h.tolist(), "values": v.tolist(), "differences": [d1, d2]}
    if d1 * d2 <= 0:
        return {**out, "order": None, "reason": "not monotone: no extrapolation"}

    def g(p):
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - d1 / d2

    if g(0.05) * g(8.0) > 0:
        return {**out, "order": None, "reason": f"no order in 0.05-8 (ratio {d1 / d2:.3f} of "
                "successive differences)"}
    p = brentq(g, 0.05, 8.0, xtol=1e-10)
    c = d2 / (h[1] ** p - h[2] ** p)
    r = h[1] / h[2]
    return {**out, "order": p, "extrapolated": v[2] - c * h[2] ** p,
            "gci_fine": 1.25 * abs(d2) / (r ** p - 1) / abs(v[2])}


def extrapolate(runs: list[dict], wake: float = 8.0) -> dict:
    """Per mass position: the chordwise order and limit at each N with three M
    (:func:`chordwise_sizes`), the spanwise limits at each M with N = 10 and 20 (orders 1 and 2
    assumed), and the combined estimate."""
    out = {}
    for f in MASSES:
        v = {tuple(r["panels"]): r["bff_speed"] for r in runs
             if r["span_fraction"] == f and r["wake_chords"] == wake and r["bff_speed"]}
        e: dict = {"thesis": THESIS[f], "chordwise": {}, "spanwise": {}}
        for n in sorted({k[1] for k in v}):
            ms = chordwise_sizes(sorted(k[0] for k in v if k[1] == n))
            if len(ms) >= 3:
                e["chordwise"][str(n)] = {"M": ms, **observed_order(
                    1.0 / np.array(ms, float), np.array([v[(mm, n)] for mm in ms]))}
        for mm in sorted({k[0] for k in v}):
            if (mm, 10) in v and (mm, 20) in v:
                d = v[(mm, 20)] - v[(mm, 10)]
                e["spanwise"][str(mm)] = {"N": [10, 20], "values": [v[(mm, 10)], v[(mm, 20)]],
                                          "difference": d,
                                          "extrapolated_order_1": v[(mm, 20)] + d,
                                          "extrapolated_order_2": v[(mm, 20)] + d / 3}
        c10 = e["chordwise"].get("10", {})
        if c10.get("order") is not None and e["spanwise"]:
            mf = max(e["spanwise"], key=int)
            d = e["spanwise"][mf]["difference"]
            e["combined"] = {"chordwise_limit_at_N10": c10["extrapolated"],
                             "spanwise_difference_at_M": int(mf),
                             "order_1": c10["extrapolated"] + 2 * d,
                             "order_2": c10["extrapolated"] + 4 * d / 3}
            for k in ("order_1", "order_2"):
                e["combined"][f"{k}_minus_thesis_pct"] = 100 * (e["combined"][k] / THESIS[f] - 1)
        out[f"{f:g}"] = e
    return out


def _anti(r: dict) -> tuple[float | None, float | None] | None:
    """A run's antisymmetric crossing (m/s, Hz), ``(None, None)`` without an upward crossing
    (:func:`_no_crossing` says why), ``None`` if not run."""
    a = r.get("antisymmetric")
    return None if a is None else (a["instability_speed"], a["instability_frequency_hz"])


def _no_crossing(a: dict) -> str:
    """Why an antisymmetric record has no upward crossing: unstable already at the lowest
    speed followed (the crossing, if any, is below it), or where the branch stopped."""
    if a["real"] and a["real"][0] >= 0:
        return (f"unstable already at {a['speeds'][0]:g} m/s, the lowest speed followed "
                f"({a['real'][0]:+.3f} 1/s at {a['frequency_hz'][0]:.2f} Hz)")
    return f"no crossing: {a['stops'].get('up', a['stops'])}"


@functools.cache
def uniform_chordwise(m: int) -> bool:
    """Whether ``m`` chordwise panels are equally spaced on the case's wing: the lattice puts a
    station on every hinge line (:func:`aeroctrl.lattice.stations`; the SFW's at 75 % chord),
    so at M = 6 or 10 the panels behind the hinge are longer than those ahead (M = 6: 0.15 /
    0.25 chord, M = 10: 0.094 / 0.125) and those lattices are not refinements of one another."""
    spec = load_case(bff.CASE).surfaces[0]
    x = stations(m, "uniform", sorted({c.hinge for c in spec.control_surfaces}))
    return bool(np.allclose(np.diff(x), 1.0 / m, rtol=0.0, atol=1e-12))


def chordwise_sizes(ms: list[int]) -> list[int]:
    """The three finest of the chordwise panel counts ``ms`` (ascending) with a uniform lattice
    (:func:`uniform_chordwise`: one family, refined), or the three finest of all if there are
    fewer than three uniform ones (fewer than three: all of them)."""
    uniform = [m for m in ms if uniform_chordwise(m)]
    return (uniform if len(uniform) >= 3 else ms)[-3:]


def extrapolate_antisymmetric(runs: list[dict], wake: float = 8.0) -> dict:
    """Per mass position of ``THESIS_ANTI``: the antisymmetric root's crossing speed (m/s) and
    frequency (Hz) per lattice; their chordwise order and limit (:func:`observed_order`, 1/M)
    at each N with three M (:func:`chordwise_sizes`; and the speed's from
    every triple of M, to show how far the sequence is from asymptotic), the spanwise
    difference at each M with N = 10 and 20 (orders 1 and 2 assumed: two sizes cannot show
    one), and the two combined only if the chordwise speed sequence at N = 10 is monotone with
    an observed order, else the reason.
    A lattice whose root has no upward crossing in ``ANTI_SPEEDS`` (:func:`_no_crossing`)
    breaks the sequences it is in."""
    out = {}
    for f, (v_th, f_th) in THESIS_ANTI.items():
        got = {tuple(r["panels"]): (_anti(r), r["antisymmetric"]) for r in runs
               if r["span_fraction"] == f and r["wake_chords"] == wake and _anti(r) is not None}
        e: dict = {"thesis": {"speed": v_th, "frequency_hz": f_th}, "lattices": {
            f"{m}x{n}": {"speed": c[0], "frequency_hz": c[1], "stops": a["stops"],
                         **({} if c[0] is not None else {"no_crossing": _no_crossing(a)})}
            for (m, n), (c, a) in sorted(got.items())}, "chordwise": {}, "spanwise": {}}
        for n in sorted({k[1] for k in got}):
            every = sorted(k[0] for k in got if k[1] == n)
            ms = chordwise_sizes(every)
            if len(ms) < 3:
                continue
            c = e["chordwise"][str(n)] = {"M": ms, "uniform_lattices": [
                mm for mm in every if uniform_chordwise(mm)], "triples": {}}
            for t in itertools.combinations(every, 3):  # how far from asymptotic: every triple
                vt = [got[(mm, n)][0][0] for mm in t]
                o = {"order": None, "reason": "a lattice without a crossing"} if None in vt \
                    else observed_order(1.0 / np.array(t, float), np.array(vt))
                c["triples"][",".join(map(str, t))] = {
                    k: o[k] for k in ("order", "extrapolated", "reason") if k in o}
            stable = [mm for mm in ms if got[(mm, n)][0][0] is None]
            if stable:
                c["reason"] = ("no upward crossing at " + ", ".join(
                    f"{mm} x {n} ({_no_crossing(got[(mm, n)][1])})" for mm in stable)
                    + ": not extrapolated")
                continue
            h = 1.0 / np.array(ms, float)
            for i, key in enumerate(("speed", "frequency_hz")):
                c[key] = observed_order(h, np.array([got[(mm, n)][0][i] for mm in ms]))
        for mm in sorted({k[0] for k in got}):
            if (mm, 10) in got and (mm, 20) in got:
                a, b = got[(mm, 10)][0], got[(mm, 20)][0]
                if None in a + b:
                    continue
                e["spanwise"][str(mm)] = {"N": [10, 20], **{key: {
                    "values": [a[i], b[i]], "difference": b[i] - a[i],
                    "extrapolated_order_1": b[i] + (b[i] - a[i]),
                    "extrapolated_order_2": b[i] + (b[i] - a[i]) / 3}
                    for i, key in enumerate(("speed", "frequency_hz"))}}
        c10 = e["chordwise"].get("10", {}).get("speed", {})
        if c10.get("order") is None:
            e["combined"] = None
            e["combined_reason"] = ("chordwise speed sequence at N = 10: "
                                    + e["chordwise"].get("10", {}).get(
                                        "reason", c10.get("reason", "fewer than three M")))
        elif not e["spanwise"]:
            e["combined"] = None
            e["combined_reason"] = "no lattice with both N = 10 and N = 20"
        else:
            mf = max(e["spanwise"], key=int)
            d = e["spanwise"][mf]["speed"]["difference"]
            e["combined"] = {"chordwise_limit_at_N10": c10["extrapolated"],
                             "spanwise_difference_at_M": int(mf),
                             "order_1": c10["extrapolated"] + 2 * d,
                             "order_2": c10["extrapolated"] + 4 * d / 3}
        out[f"{f:g}"] = e
    return out


def wake_check(runs: list[dict], wake: float = 8.0) -> dict:
    """Per lattice and mass position run with another wake length: its BFF speed minus the
    ``wake``-chord one's (m/s), beside the lattice effects at that lattice (the next finer M and
    N, where run)."""
    v = {(tuple(r["panels"]), r["span_fraction"], r["wake_chords"]): r["bff_speed"]
         for r in runs}
    out = {}
    for (pan, f, w), val in v.items():
        base = v.get((pan, f, wake))
        if w == wake or base is None or val is None:
            continue
        finer_m = v.get(((pan[0] + 2, pan[1]), f, wake))
        finer_n = v.get(((pan[0], 2 * pan[1]), f, wake))
        out[f"{pan[0]}x{pan[1]}, masses {f:g}, wake {w:g}"] = {
            "bff_speed": val, f"bff_speed_wake_{wake:g}": base, "difference": val - base,
            "lattice_effect_M_plus_2": None if finer_m is None else finer_m - base,
            "lattice_effect_N_doubled": None if finer_n is None else finer_n - base}
    return out


def figure(results: dict) -> None:
    """BFF speed against 1/M (per N) and against 1/N (per M), per mass position, the thesis's
    speeds as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [r for r in results["runs"] if r["wake_chords"] == results["wake_chords"]]
    fig, axes = plt.subplots(3, 3, figsize=(15, 13.5), squeeze=False)
    for j, f in enumerate(MASSES):
        rr = [r for r in runs if r["span_fraction"] == f and r["bff_speed"]]
        ext = results["extrapolation"][f"{f:g}"]
        for row, (key, other) in enumerate(((0, 1), (1, 0))):
            ax = axes[row, j]
            for k, val in enumerate(sorted({r["panels"][other] for r in rr})):
                pts = sorted((1.0 / r["panels"][key], r["bff_speed"]) for r in rr
                             if r["panels"][other] == val)
                x, y = np.array(pts).T
                ax.plot(x, y, "o-", color=f"C{k}",
                        label=f"{'N' if other else 'M'} = {val}")
                if row == 0 and ext["chordwise"].get(str(val), {}).get("order") is not None:
                    c = ext["chordwise"][str(val)]
                    xs = np.linspace(0, max(x), 50)
                    yl = c["extrapolated"]
                    cc = (y[-1] - yl) / x[-1] ** c["order"] if x[-1] else 0.0
                    ax.plot(xs, yl + cc * xs ** c["order"], ":", color=f"C{k}",
                            label=f"fit p = {c['order']:.2f}: {yl:.1f} m/s")
                if row == 1 and str(val) in ext["spanwise"]:
                    s = ext["spanwise"][str(val)]
                    ax.plot([0, 0], [s["extrapolated_order_2"], s["extrapolated_order_1"]], "_",
                            ms=12, color=f"C{k}", mew=2,
                            label=f"M = {val}: N -> inf, order 2 / 1")
            ax.axhline(THESIS[f], color="k", ls="--", lw=1, label=f"thesis {THESIS[f]:g} m/s")
            none = [r for r in runs if r["span_fraction"] == f and not r["bff_speed"]]
            if none:
                ax.text(0.02, 0.88, "no BFF found: " + ", ".join(
                    f"{r['panels'][0]} x {r['panels'][1]} (to "
                    f"{max(max(b['speeds'], default=0) for b in r['branches'].values()):g} m/s)"
                    for r in none), transform=ax.transAxes, va="top", fontsize=8)
            if "combined" in ext and row == 1:
                cb = ext["combined"]
                ax.plot([0, 0], [cb["order_2"], cb["order_1"]], "k-", lw=3,
                        label=f"combined {cb['order_2']:.1f}-{cb['order_1']:.1f} m/s")
            ax.set_xlim(left=-0.005)
            ax.set_xlabel("1 / M (chordwise panels)" if row == 0
                          else "1 / N (spanwise panels per side)")
            ax.set_ylabel("BFF speed [m/s]")
            ax.set_title(f"masses at {f:.0%} span")
            ax.grid(alpha=0.3)
            ax.legend(fontsize=8)
    if "extrapolation_antisymmetric" in results:
        _figure_antisymmetric(axes[2], results["extrapolation_antisymmetric"])
    fig.suptitle(f"SFW body-freedom flutter (top) and antisymmetric bending/torsion root "
                 f"(bottom), untrimmed, rho = {bff.RHO}, {results['wake_chords']:g}-chord wake")
    fig.tight_layout()
    save_figure(fig, OUT / "sfw_bff_convergence.png")
    plt.close(fig)


def _figure_antisymmetric(axes, ext: dict) -> None:
    """Antisymmetric crossing speed against 1/M per N (one axis per mass position) and its
    frequency (third axis), the thesis's values as lines, the chordwise fits where there is
    an order, lattices without a crossing listed."""
    for j, (key, e) in enumerate(ext.items()):
        ax = axes[j]
        lat = {tuple(map(int, k.split("x"))): v for k, v in e["lattices"].items()}
        for k, n in enumerate(sorted({mn[1] for mn in lat})):
            pts = sorted((1.0 / m, v["speed"], v["frequency_hz"], uniform_chordwise(m))
                         for (m, nn), v in lat.items() if nn == n and v["speed"] is not None)
            if not pts:
                continue
            x, y, fr, uni = np.array(pts).T
            uni = uni.astype(bool)
            ax.plot(x[uni], y[uni], "o-", color=f"C{k}", label=f"N = {n}")
            if (~uni).any():
                ax.plot(x[~uni], y[~uni], "o", mfc="none", color=f"C{k}",
                        label=f"N = {n}, M = " + ", ".join(f"{1 / h:.0f}" for h in x[~uni])
                        + ": unequal panels about the hinge")
            axes[2].plot(x[uni], fr[uni], "os"[j] + "-", color=f"C{k}",
                         label=f"{float(key):.0%} span, N = {n}")
            axes[2].plot(x[~uni], fr[~uni], "os"[j], mfc="none", color=f"C{k}")
            x, y = x[uni], y[uni]
            c = e["chordwise"].get(str(n), {}).get("speed", {})
            if c.get("order") is not None:
                xs = np.linspace(0, max(x), 50)
                cc = (y[-1] - c["extrapolated"]) / x[-1] ** c["order"]
                ax.plot(xs, c["extrapolated"] + cc * xs ** c["order"], ":", color=f"C{k}",
                        label=f"fit p = {c['order']:.2f}: {c['extrapolated']:.1f} m/s")
        if e.get("combined"):
            cb = e["combined"]
            ax.plot([0, 0], [cb["order_2"], cb["order_1"]], "k-", lw=3, label=(
                f"N = 10 limit + N -> inf at M = {cb['spanwise_difference_at_M']} (order 1 / 2):"
                f" {cb['order_1']:.1f}-{cb['order_2']:.1f} m/s"))
        stable = [k for k, v in e["lattices"].items() if v["speed"] is None]
        if stable:
            ax.text(0.02, 0.04, "no upward crossing: " + "; ".join(
                f"{k.replace('x', ' x ')}, {e['lattices'][k]['no_crossing']}" for k in stable),
                transform=ax.transAxes, fontsize=7, wrap=True)
        ax.axhline(e["thesis"]["speed"], color="k", ls="--", lw=1,
                   label=f"thesis {e['thesis']['speed']:g} m/s")
        axes[2].axhline(e["thesis"]["frequency_hz"], color="k", ls=("--", ":")[j], lw=1,
                        label=f"thesis {e['thesis']['frequency_hz']:g} Hz ({float(key):.0%})")
        ax.set_ylabel("antisymmetric crossing speed [m/s]")
        ax.set_title(f"antisymmetric root, masses at {float(key):.0%} span")
    axes[2].set_ylabel("antisymmetric crossing frequency [Hz]")
    axes[2].set_title("antisymmetric root's frequency at its crossing")
    for ax in axes:
        ax.set_xlim(left=-0.005)
        ax.set_xlabel("1 / M (chordwise panels)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)


def main(argv: list[str] | None = None) -> dict:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--lattice", type=int, nargs=2, action="append", default=[],
                   metavar=("M", "N"), help="chordwise and spanwise (per side) panels, N in "
                   "{10, 20}; repeatable")
    p.add_argument("--masses", type=float, nargs="+", default=list(MASSES),
                   help="lumped-mass span fractions (default 0.1 0.2 0.3)")
    p.add_argument("--wake", type=float, default=8.0, help="wake length in root chords")
    p.add_argument("--antisymmetric", action="store_true",
                   help="also the antisymmetric root to 200 m/s (masses at 0.2 and 0.3 only)")
    p.add_argument("--antisymmetric-only", action="store_true",
                   help="with --antisymmetric: only the antisymmetric root, added to the "
                   "lattice's BFF record")
    p.add_argument("--static", action="store_true",
                   help="with --antisymmetric-only: instead the real symmetric roots at 42-62 "
                   "m/s and their zero crossing (a static pitch instability), added to the "
                   "lattice's BFF records")
    p.add_argument("--anti-from", type=float, default=float(ANTI_SPEEDS[0]),
                   help="lowest speed (m/s) of the antisymmetric root, followed down from "
                   f"{bff.V_ID:g} m/s in 10 m/s steps (default {ANTI_SPEEDS[0]:g})")
    p.add_argument("--figure", action="store_true",
                   help="no runs: recompute the extrapolation from the JSON and redraw")
    args = p.parse_args(argv)
    low = (bff.V_ID - args.anti_from) / 10.0
    if not (0 <= low < bff.V_ID / 10.0 and low == int(low)):
        p.error(f"--anti-from: {args.anti_from:g}; allowed {bff.V_ID:g} m/s or below it in 10 m/s "
                "steps, above 0")
    for _m, n in args.lattice:
        if n not in (10, 20):
            p.error(f"--lattice: N = {n}; allowed 10, 20 (the masses on beam nodes)")
    results = json.loads(JSON.read_text()) if JSON.exists() else {
        "case": bff.CASE.name, "density": bff.RHO, "reference": "untrimmed: undeformed, "
        "unloaded, no gravity, zero incidence", "wake_chords": 8.0, "thesis_bff": THESIS,
        "thesis_antisymmetric": {f"{k:g}": v for k, v in THESIS_ANTI.items()}, "runs": []}
    if args.figure:  # the extrapolation and wake check recomputed from the runs, and redrawn
        args.lattice = []
    for m, n in args.lattice:
        for f in args.masses:
            def same(r, f=f, m=m, n=n):
                return (r["panels"] == [m, n] and r["span_fraction"] == f
                        and r["wake_chords"] == args.wake)
            prev = next((r for r in results["runs"] if same(r)), None)
            if args.antisymmetric_only and (prev is None or f not in THESIS_ANTI):
                continue
            rec = run(m, n, f, args.wake, args.antisymmetric and f in THESIS_ANTI
                      and not args.static, prev if args.antisymmetric_only else None,
                      args.static, np.arange(args.anti_from, ANTI_SPEEDS[-1] + 1e-9, 10.0))
            results["runs"] = [r for r in results["runs"] if not same(r)] + [rec]
            results["extrapolation"] = extrapolate(results["runs"], results["wake_chords"])
            OUT.mkdir(exist_ok=True)
            write_json_atomic(JSON, results)  # after every run: a stopped run loses one
    results["extrapolation"] = extrapolate(results["runs"], results["wake_chords"])
    results["extrapolation_antisymmetric"] = extrapolate_antisymmetric(
        results["runs"], results["wake_chords"])
    results["wake_check"] = wake_check(results["runs"], results["wake_chords"])
    write_json_atomic(JSON, results)
    figure(results)
    return results


if __name__ == "__main__":
    main()
