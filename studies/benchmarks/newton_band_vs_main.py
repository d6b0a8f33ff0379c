"""The compiled beam Newton step (``aeroctrl.beam.band_newton.newton_band``) of this checkout
against a previous implementation, on the Goland GLA plant's own calls, in one run.

Case: models/goland_gla.toml (M = 8, N = 20, 80 wake rows, 10 three-noded elements = 120
DOFs, clamped, dt = 1.633 ms, 0.5 % Newmark damping, the strong fast coupling with the shared
beam matrix, 1 thread).  Three parts, each in child processes (one per implementation, the
order alternating round by round so that both see the machine's load alike):

* ``record`` (a child of the previous implementation): the plant warmed and stepped
  ``--warm`` steps, then the arguments and results of every ``newton_band`` call of the next
  ``--steps`` steps (two per step: the FSI sub-iterations, the second one on the first one's
  factors), handed to the replaying children as a checksummed ``.npz`` artifact
  (``studies/stages.py``, no pickle);
* ``replay``: each implementation replays the recorded calls ``--replays`` times (a call that
  starts from shared factors gets those of its own replay of the call that built them, in the
  implementation's layout); per call min / median / p99 / max (us), split into calls that
  build and factorise the matrix and calls on shared factors, and whether the results equal
  the record bit for bit;
* ``plant``: the fast plant alone (``--plant-steps`` steps after the warm-up), wall time per
  step (ms), its outputs and FSI iterations.

``--before DIR`` is a checkout of the previous implementation with its own Numba cache (e.g.
``git worktree add DIR main``).  Writes ``--output`` (default
``results/newton_band_vs_main.json``).  ``--reference PATH`` instead writes the reference of
``tests/beam/test_newton_band_reference.py`` from the checkout it runs in (run it on the code
before a change: ``PYTHONPATH=<old checkout> python <this script> --reference PATH``).  Run::

    python studies/benchmarks/newton_band_vs_main.py --before DIR [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUTPUTS = ("root_bending_strain", "root_torsion_strain", "tip_displacement_z")
SMOKE = {"aero.wake_chords": 5.0}
"""The coarse plant of the reference: a 5-chord wake (40 rows instead of 80), the case's 8 x 20
lattice (its time step, 1.633 ms) and 10-element beam (one node per lattice station; band
storage: the compiled Newton loop)."""
REFERENCE_STEPS = 3
"""Plant steps of the full-size run whose ``newton_band`` calls the reference keeps."""
REFERENCE_PLANT_STEPS = 60
"""Steps of the coarse plant whose outputs and iteration counts the reference keeps."""


def _stats(a: list[float], unit: str) -> dict:
    x = np.asarray(a, dtype=float)
    return {"min": float(x.min()), "median": float(np.median(x)),
            "p99": float(np.percentile(x, 99)), "max": float(x.max()), "unit": unit,
            "n": int(x.size)}


def _plant(overrides: dict | None = None):
    from aeroctrl import load_case
    from aeroctrl.coupling import NonlinearPlant, PlantSettings

    case = load_case(Path.cwd() / "models" / "goland_gla.toml", overrides or {})
    return NonlinearPlant.from_case(case, PlantSettings(
        newmark_damping=0.005, threads=1, coupling="strong", outputs=OUTPUTS))


def _copy(a):
    if not isinstance(a, np.ndarray):
        return a
    c = np.array(a)
    c.flags.writeable = a.flags.writeable
    return c


def _caller():
    """The module whose ``newton_band`` the beam step calls: ``aeroctrl.beam.band_step`` since
    the band path was split from ``dynamic``, ``aeroctrl.beam.dynamic`` in checkouts before."""
    try:
        from aeroctrl.beam import band_step as module
    except ImportError:
        from aeroctrl.beam import dynamic as module
    return module


def record_calls(plant, steps: int) -> list[tuple[list, list]]:
    """The arguments and results of every ``newton_band`` call of ``steps`` plant steps."""
    dyn = _caller()

    real = dyn.newton_band
    calls: list[tuple[list, list]] = []

    def spy(*args):
        res = real(*args)
        calls.append(([_copy(a) for a in args], [_copy(r) for r in res]))
        return res

    dyn.newton_band = spy
    try:
        for _ in range(steps):
            plant.step()
    finally:
        dyn.newton_band = real
    return calls


def replay(calls: list, newton_band, rounds: int) -> dict:
    """Time the recorded calls (module docstring); the shared factors from this replay."""
    built, shared = [], []
    equal = True
    for r in range(rounds + 1):  # the first pass warms the caches and checks the results
        last = None
        for args, rec in calls:
            a = list(args)
            if a[44]:  # use_shared: the factors of this implementation's own build
                a[42], a[43] = last
            t0 = time.perf_counter()
            res = newton_band(*a)
            dt = 1e6 * (time.perf_counter() - t0)
            if res[12]:
                last = (res[10], res[11])
            if r == 0:
                for k in range(10):  # status, history and the state after the step
                    x, y = res[k], rec[k]
                    equal = equal and (np.array_equal(x, y) if isinstance(y, np.ndarray)
                                       else x == y)
            else:
                (built if res[12] else shared).append(dt)
    return {"built": built, "shared": shared, "all": built + shared, "equal_to_record": equal}


def _stages():
    """``studies/stages.py`` (the calls' artifact encoding), importable in either checkout's
    child: it lies next to this script's directory."""
    sys.path.insert(0, str(HERE.parent))
    try:
        import stages
    finally:
        sys.path.pop(0)
    return stages


def save_calls(path: str, calls: list) -> None:
    """The recorded calls as a checksummed ``.npz`` artifact (arrays with their writeable
    flags, scalars with their NumPy types; no pickle)."""
    from aeroctrl.io import save_artifact

    arrays, tree = _stages().to_artifact(calls)
    save_artifact(path, arrays, {"kind": "newton_band_calls", "tree": tree})


def load_calls(path: str) -> list:
    """The calls saved by :func:`save_calls` (checksum verified)."""
    from aeroctrl.io import load_artifact

    arrays, meta = load_artifact(path)
    return _stages().from_artifact(arrays, meta["tree"])


def worker(part: str, path: str, warm: int, steps: int, replays: int, plant_steps: int) -> dict:
    """One child process: ``record`` (saved to ``path``), ``replay`` or ``plant``."""
    from aeroctrl.beam.band_newton import newton_band

    out: dict = {"load": list(os.getloadavg())}
    if part == "record":
        plant = _plant()
        plant.warm_up()
        for _ in range(warm):
            plant.step()
        calls = record_calls(plant, steps)
        save_calls(path, calls)
        out["calls"] = len(calls)
    elif part == "replay":
        out.update(replay(load_calls(path), newton_band, replays))
    else:
        plant = _plant()
        plant.warm_up()
        wall, ys = [], []
        for _ in range(plant_steps):
            t0 = time.perf_counter()
            y = plant.step()
            wall.append(1e3 * (time.perf_counter() - t0))
            ys.append(np.asarray(y).tolist())
        out.update(wall_ms=wall, outputs=ys,
                   fsi=[int(r.iterations) for r in plant.fsi_history])
    return out


def coarse_run(steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The coarse plant (:data:`SMOKE`) over ``steps`` steps: its outputs (steps, 3), the FSI
    iterations of each step and the residual evaluations of each ``newton_band`` call."""
    dyn = _caller()

    plant = _plant(SMOKE)
    real = dyn.newton_band
    counts: list[int] = []

    def spy(*args):
        res = real(*args)
        counts.append(int(res[1]))
        return res

    dyn.newton_band = spy
    try:
        ys = np.array([np.asarray(plant.step()) for _ in range(steps)])
    finally:
        dyn.newton_band = real
    return ys, np.array([r.iterations for r in plant.fsi_history]), np.array(counts)


MODEL_ARRAYS = ("nk", "dnk", "wk", "stiff", "gamma0", "kappa0", "nm", "wm", "mass", "cg",
                "inertia", "lumped_node", "lumped_mass", "lumped_cg", "lumped_inertia")
"""``newton_band``'s model arguments 12-26, in order (the reference keeps them)."""


def write_reference(path: str) -> None:
    """The reference of ``tests/beam/test_newton_band_reference.py`` from this checkout: the
    ``newton_band`` calls of :data:`REFERENCE_STEPS` steps of the full-size plant after 30
    (their states, loads and results) and the coarse plant's outputs, FSI iterations and
    Newton residual counts over :data:`REFERENCE_PLANT_STEPS` steps."""
    from aeroctrl.io import atomic_write

    plant = _plant()
    for _ in range(30):
        plant.step()
    calls = record_calls(plant, REFERENCE_STEPS)
    data: dict[str, np.ndarray] = {}
    names = ("pos0", "crv0", "vel0", "crvr0", "acc0", "crva0")
    for k, (args, res) in enumerate(calls):
        for i, name in enumerate(names):
            data[f"call{k}_{name}"] = args[5 + i]
        data[f"call{k}_g"], data[f"call{k}_dead"], data[f"call{k}_follower"] = (
            args[11], args[27], args[28])
        data[f"call{k}_scalars"] = np.array([args[29], *args[30:36], *args[38:42]], dtype=float)
        data[f"call{k}_use_shared"] = np.array(bool(args[44]))
        data[f"call{k}_history"] = res[2][:res[1]]
        data[f"call{k}_status"] = np.array(res[0])
        for i, name in enumerate(("pos", "crv", "vel", "crvr", "acc", "crva")):
            data[f"call{k}_out_{name}"] = res[4 + i]
    data["calls"] = np.array(len(calls))
    model_args = ("conn", "node_dof", "ndof", "kl", "ku")
    for i, name in enumerate(model_args):
        data[f"model_{name}"] = np.asarray(calls[0][0][i])
    for i, name in enumerate(MODEL_ARRAYS):
        data[f"model_{name}"] = np.asarray(calls[0][0][12 + i])
    ys, fsi, counts = coarse_run(REFERENCE_PLANT_STEPS)
    data["coarse_outputs"], data["coarse_fsi"], data["coarse_newton_residuals"] = ys, fsi, counts
    data["platform"] = np.array(f"{platform.machine()} {' '.join(platform.libc_ver())}")
    atomic_write(path, lambda fh: np.savez_compressed(fh, **data))
    print(f"wrote {path}: {len(calls)} calls, {len(counts)} coarse-plant solves")


def _child(root: Path, args: list[str]) -> dict:
    env = dict(os.environ, PYTHONPATH=str(root), NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", *args],
                         capture_output=True, text=True, check=True, env=env, cwd=str(root))
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--before", help="checkout of the previous implementation")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--warm", type=int, default=30)
    p.add_argument("--steps", type=int, default=50, help="plant steps whose calls are recorded")
    p.add_argument("--replays", type=int, default=20)
    p.add_argument("--plant-steps", type=int, default=300)
    p.add_argument("--output", default=str(HERE / "results" / "newton_band_vs_main.json"))
    p.add_argument("--reference", help="write the test reference from this checkout and stop")
    p.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.reference:
        write_reference(a.reference)
        return
    if a.worker:
        part, path = a.worker
        print(json.dumps(worker(part, path, a.warm, a.steps, a.replays, a.plant_steps)))
        return
    if not a.before:
        p.error("--before DIR is required (or --reference PATH)")
    roots = {"before": Path(a.before).resolve(), "after": ROOT}
    common = ["--warm", str(a.warm), "--steps", str(a.steps), "--replays", str(a.replays),
              "--plant-steps", str(a.plant_steps)]
    with tempfile.TemporaryDirectory() as tmp:
        calls_path = str(Path(tmp) / "calls.npz")
        rec = _child(roots["before"], ["record", calls_path, *common])
        print(f"recorded {rec['calls']} calls", flush=True)
        runs: dict[str, dict[str, list]] = {n: {"replay": [], "plant": []} for n in roots}
        for r in range(a.rounds):
            order = ("before", "after") if r % 2 == 0 else ("after", "before")
            for part in ("replay", "plant"):
                for name in order:
                    res = _child(roots[name], [part, calls_path, *common])
                    runs[name][part].append(res)
                    key = "all" if part == "replay" else "wall_ms"
                    print(f"round {r} {part} {name}: median {np.median(res[key]):.3f} "
                          f"{'us' if part == 'replay' else 'ms'}", flush=True)
    result: dict = {"case": "models/goland_gla.toml", "rounds": a.rounds, "warm": a.warm,
                    "recorded_steps": a.steps, "calls": rec["calls"], "replays": a.replays,
                    "plant_steps": a.plant_steps, "before": str(roots["before"])}
    for name, rs in runs.items():
        rep = rs["replay"]
        result[name] = {
            "newton_band_per_call": _stats([x for r in rep for x in r["all"]], "us"),
            "newton_band_built": _stats([x for r in rep for x in r["built"]], "us"),
            "newton_band_shared": _stats([x for r in rep for x in r["shared"]], "us"),
            "replay_equal_to_record": all(r["equal_to_record"] for r in rep),
            "plant_step": _stats([x for r in rs["plant"] for x in r["wall_ms"]], "ms"),
            "plant_step_median_per_child": [float(np.median(r["wall_ms"])) for r in rs["plant"]],
            "load": [r["load"] for r in rep + rs["plant"]]}
    b, f = result["before"], result["after"]
    pairs = [float(np.median(x["wall_ms"]) / np.median(y["wall_ms"]))
             for x, y in zip(runs["before"]["plant"], runs["after"]["plant"], strict=True)]
    result["ratios_before_over_after"] = {
        "newton_band_median": b["newton_band_per_call"]["median"]
        / f["newton_band_per_call"]["median"],
        "newton_band_built_median": b["newton_band_built"]["median"]
        / f["newton_band_built"]["median"],
        "newton_band_shared_median": b["newton_band_shared"]["median"]
        / f["newton_band_shared"]["median"],
        "plant_step_median": b["plant_step"]["median"] / f["plant_step"]["median"],
        "plant_step_median_per_pair": pairs}
    ya = np.array(runs["after"]["plant"][0]["outputs"])
    yb = np.array(runs["before"]["plant"][0]["outputs"])
    result["plant_outputs_max_difference_rel_peak"] = float(
        (np.abs(ya - yb).max(axis=0) / np.abs(yb).max(axis=0)).max())
    result["plant_fsi_equal"] = (runs["after"]["plant"][0]["fsi"]
                                 == runs["before"]["plant"][0]["fsi"])
    sys.path.insert(0, str(ROOT))
    from aeroctrl.io import write_json_atomic

    write_json_atomic(a.output, result)
    print(json.dumps({k: result[k] for k in ("ratios_before_over_after",
                                             "plant_outputs_max_difference_rel_peak",
                                             "plant_fsi_equal")}))
    print(f"wrote {a.output}")


if __name__ == "__main__":
    main()
