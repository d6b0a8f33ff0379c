"""Where the free-flying SFW's GLA design (``studies/sfw_gla_control.py``) spends its time:
each stage of the linear design pipeline of :mod:`aeroctrl.workflows.free_flight_gla` timed
once, at one wake length, and the two steps the pipeline no longer runs timed in the same run
for the ratio.

Stages: the full-order model (from the model cache if there), its design channel, the hidden
poles' removal (:func:`~aeroctrl.workflows.free_flight_gla.design_reduction_input`: an
eigendecomposition with both eigenvector sets, an ordered real Schur form, a Sylvester
equation), the balanced residualisation and the two laws
(:meth:`~aeroctrl.workflows.free_flight_gla.GlaDesign.of`: the stable part's Schur form, two
Hammarling Gramian factors, an SVD; the Kalman filter's and the LQR's Riccati equations are on
the 60-state ROM), the full model's poles (:func:`design_poles`, read off the Schur forms) and
the full-order closed loop's eigenvalues (:func:`closed_loop_roots`).

``--former`` also times what the pipeline did before, on the same matrices: the Sylvester
equation by ``scipy.linalg.solve_sylvester`` (which Schur-decomposes the kept block again; timed
with the removed block's eigenvalues as a real quasi-triangular ``T11`` and a random ``T12``: its
cost is that of the decompositions, not of the values) and ``scipy.linalg.eigvals`` of the full
model's ``A`` (run twice by the former study: its rigid-body poles and its open-loop roots),
and records how far :func:`design_poles` is from those eigenvalues.

One run per stage on a shared, loaded machine (the load average is recorded): the times are
indicative, the ratio of a removed step to the rest is what to compare.  Writes
``studies/benchmarks/results/sfw_gla_design_stages_wake<W>.json``.  Run:
``python studies/benchmarks/sfw_gla_design_stages.py [--wake 6] [--former]``
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from pathlib import Path

import numpy as np
import scipy.linalg as sla

from aeroctrl.io import write_json_atomic
from aeroctrl.workflows import free_flight as ff
from aeroctrl.workflows import free_flight_gla as fg

OUT = Path(__file__).resolve().parent / "results"
FLAP_MAX = np.radians(5.0)  # rad, as the study
ORDER = 60  # as the study


def _real_block(z: np.ndarray) -> np.ndarray:
    """A real quasi-triangular matrix with eigenvalues ``z`` (conjugate pairs as 2 x 2
    blocks)."""
    blocks, i, z = [], 0, np.asarray(z, complex)
    while i < z.size:
        if abs(z[i].imag) > 0 and i + 1 < z.size:
            a, b = z[i].real, abs(z[i].imag)
            blocks.append(np.array([[a, b], [-b, a]]))
            i += 2
        else:
            blocks.append(np.array([[z[i].real]]))
            i += 1
    return sla.block_diag(*blocks)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--wake", type=float, default=6.0, help="wake length (chords)")
    ap.add_argument("--velocity", type=float, default=30.0)
    ap.add_argument("--former", action="store_true", help="also time the replaced steps")
    a = ap.parse_args()
    times: dict[str, float] = {}

    def timed(name, f, *args, **kw):
        t = time.perf_counter()
        out = f(*args, **kw)
        times[name] = time.perf_counter() - t
        print(f"{name}: {times[name]:.1f} s", flush=True)
        return out

    load0 = os.getloadavg()
    case = fg.gla_case(a.velocity, (4, 8), a.wake)
    full = timed("model", fg.full_model, case)
    dm = timed("design_model", fg.design_model, full)
    hid = timed("drop_hidden", fg.design_reduction_input, dm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the ROM's "unstable poles kept exactly" notice
        design = timed("reduce_and_laws", fg.GlaDesign.of, hid.model, ORDER, FLAP_MAX)
    z = timed("design_poles", fg.design_poles, hid)
    timed("closed_loop_roots", fg.closed_loop_roots, dm, hid, design)
    res = {"case": "models/swept_flying_wing.toml", "panels": [4, 8], "wake_chords": a.wake,
           "velocity": a.velocity, "full_order_states": int(dm.n_states),
           "removed": int(hid.removed.size), "kept_states": int(hid.model.n_states),
           "rom_order": ORDER, "times_s": times}
    if a.former:
        t11 = _real_block(hid.removed)
        t12 = np.random.default_rng(0).standard_normal((t11.shape[0], hid.model.n_states))
        timed("former_solve_sylvester", sla.solve_sylvester, t11, -np.asarray(hid.model.A),
              -t12)
        ref = timed("former_eigvals_once", sla.eigvals, np.asarray(dm.A))
        dist = np.array([np.min(np.abs(z - x)) for x in ref])
        big = np.abs(ref) >= 0.5
        dt = dm.time_step_seconds
        s_new, s_old = (np.log(x[np.abs(x) > 1e-12].astype(complex)) / dt for x in (z, ref))
        low_new, low_old = (x[np.abs(x.imag) < 2 * np.pi * 30] for x in (s_new, s_old))
        bff_new, bff_old = (ff.bff_root(x, (1.0, 12.0)) for x in (s_new, s_old))
        rigid_old = fg.rigid_poles(None, dm.time_step_seconds, poles=ref)
        rigid_new = fg.rigid_poles(None, dm.time_step_seconds, poles=z)
        res["former"] = {
            "note": "the former pipeline ran solve_sylvester once and eigvals of A twice",
            "removed_s": times["former_solve_sylvester"] + 2 * times["former_eigvals_once"],
            "design_poles_minus_eigvals_max_abs_z": float(dist.max()),
            "design_poles_minus_eigvals_median_abs_z": float(np.median(dist)),
            "design_poles_minus_eigvals_max_abs_z_where_abs_z_ge_0.5": float(dist[big].max()),
            "poles_with_abs_z_ge_0.5": int(big.sum()),
            "open_loop_max_real_below_30hz_new_former": [float(low_new.real.max()),
                                                        float(low_old.real.max())],
            "least_damped_1_12hz_new_former": [[bff_new.real, bff_new.imag / (2 * np.pi)],
                                               [bff_old.real, bff_old.imag / (2 * np.pi)]],
            "rigid_poles_new_minus_former_max_abs_z": float(
                np.abs(np.sort_complex(rigid_new) - np.sort_complex(rigid_old)).max())
            if rigid_new.size == rigid_old.size else None}
        pipeline = sum(v for k, v in times.items() if not k.startswith("former"))
        res["former"]["pipeline_now_s"] = pipeline
        res["former"]["pipeline_former_s"] = pipeline + res["former"]["removed_s"] - (
            times["design_poles"])
    res["load_average_start_end"] = [list(load0), list(os.getloadavg())]
    OUT.mkdir(exist_ok=True)
    write_json_atomic(OUT / f"sfw_gla_design_stages_wake{a.wake:g}.json", res)
    print(res)


if __name__ == "__main__":
    main()
