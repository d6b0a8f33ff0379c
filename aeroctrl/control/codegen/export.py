"""Export a designed :class:`~aeroctrl.control.mpc.MPC` as library-free C99 (``.h``/``.c``).

The generated pair is the whole controller, from measurement to command: the estimator
(state feedback, prediction enhancement, Kalman filter or disturbance observer) and its
steady-state target, the condensed QP of the design (box input bounds, rate bounds, soft
output/state bounds with their slacks, terminal weight and terminal set) solved by the dual
active-set method of the ``fast`` backend (:mod:`aeroctrl.control.backends.fast`), the
fallback after a failed solve (the shifted previous plan, then the LQR) and the final rate and
input limiting. It allocates nothing and uses no library beyond ``<math.h>``'s ``fabs`` and
the ``isfinite``/``INFINITY`` macros. Every constant is computed here, in float64, exactly as
the ``fast`` backend computes its own (``H^-1`` applied to the parameter maps, the Gram matrix
``G = A H^-1 A'``, ``A H^-1``), and printed with 17 significant digits (9 in float32).

The C iteration differs from the backend's in its bookkeeping only, not in its result (the QP
is strictly convex, its solution unique and certified by the KKT conditions): the warm start
keeps the previous optimal working set and its LDL' factor as they are, instead of shifting
the set along the horizon and factoring it anew (``G`` is constant, so only the right-hand
side is solved again: ``O(n_w^2)`` instead of ``O(n_w^3)``), the rows that its solution
violates join in one block, the multipliers take one back substitution of a forward-solved
right-hand side kept up to date with the factor, and the primal residual is computed on the
rows outside the working set only.

Use::

    exp = mpc.to_c("out/", name="gla_mpc")           # out/gla_mpc.h, out/gla_mpc.c
    exp.memory                                       # {"constants": bytes, "work": bytes}

Bounded time: each step runs at most two attempts (warm-started, then cold) of at most
``max_iterations`` active-set iterations, each ``O(n_c n_v)`` flops; what is proven about
this and what :func:`aeroctrl.control.codegen.bound.iteration_study` measures is in
:mod:`aeroctrl.control.codegen.bound`.
"""

from __future__ import annotations

import os
import re
import tempfile
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.linalg as sla

if TYPE_CHECKING:  # pragma: no cover
    from ..mpc import MPC

PRECISIONS = {"double": 8, "float": 4}
"""C types of a build and their size in bytes."""

_TOLERANCES = {  # primal (constraint units), dual (relative), singular pivot (relative)
    "double": (1e-9, 1e-12, 1e-10),
    "float": (1e-3, 1e-6, 1e-6),
}
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,40}$")


@dataclass(frozen=True)
class CExport:
    """The files and figures of one export.

    Attributes
    ----------
    header, source
        Paths of ``NAME.h`` and ``NAME.c``.
    name
        The C prefix of every symbol (``NAME_init``, ``NAME_step``, ...).
    precision
        ``"double"`` or ``"float"``.
    memory
        ``{"constants": bytes, "work": bytes}`` of static storage.
    sizes
        ``nx, nu, nw, nmeas, horizon, nv, nc, nt, preview_len, max_iterations``.
    estimator
        ``"state"``, ``"prediction_enhancement"``, ``"kalman"`` or ``"disturbance_observer"``.
    extra
        ``preview`` (the step takes the disturbance over the horizon) and the hard bounds
        ``u_min``, ``u_max``, ``du_max`` (per sample, or ``None``) in command units.
    """

    header: Path
    source: Path
    name: str
    precision: str
    memory: dict[str, int]
    sizes: dict[str, int]
    estimator: str
    extra: dict[str, Any] = field(default_factory=dict)


def _write_text_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _fmt(x: float, precision: str) -> str:
    if np.isposinf(x):
        return "AC_INF"
    if np.isneginf(x):
        return "-AC_INF"
    if precision == "float":
        s = f"{np.float32(x):.9g}"
        return s + ("f" if any(c in s for c in ".e") else ".0f")
    return f"{x:.17g}"


def _array(name: str, values: np.ndarray, precision: str, integer: bool = False
           ) -> tuple[str, int]:
    """A ``static const`` C array (one zero for an empty one) and its size in bytes."""
    flat = np.asarray(values).ravel()
    if flat.size == 0:
        flat = np.zeros(1, np.int64 if integer else float)
    if integer:
        ctype, items, size = "int", [str(int(v)) for v in flat], 4
    else:
        if not np.all(np.isfinite(flat) | np.isinf(flat)):
            raise ValueError(f"export: the constant {name} holds NaN")
        ctype, items, size = "real", [_fmt(float(v), precision) for v in flat], \
            PRECISIONS[precision]
    lines, line = [], ""
    for it in items:
        if len(line) + len(it) > 92:
            lines.append(line.rstrip())
            line = ""
        line += it + ", "
    lines.append(line.rstrip().rstrip(","))
    body = "\n    ".join(lines)
    return (f"static const {ctype} {name}[{flat.size}] = {{\n    {body}\n}};",
            flat.size * size)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("aeroctrl")
    except PackageNotFoundError:  # pragma: no cover - a source tree without metadata
        return "(source tree)"


def qp_constants(mpc: MPC) -> dict[str, np.ndarray]:
    """The solver's constants of a design (float64), as the ``fast`` backend builds them.

    Parameters
    ----------
    mpc
        The designed controller.

    Returns
    -------
    dict
        ``UU0`` ``(nv,)``, ``UTH`` ``(nt, nv)``, ``C0`` ``(nc,)``, ``CTH`` ``(nt, nc)``,
        ``L0``/``U0`` ``(nc,)``, the column-compressed ``L``/``U`` parameter maps
        (``LPTR, LIDX, LVAL``, ``UPTR, UIDX, UVAL``), ``G`` ``(nc, nc)`` and ``KT``
        ``(nc, nv)``.
    """
    from ..backends.fast import _csc_by_column

    qp = mpc.qp
    h = np.asarray(qp.P, float)
    a = np.asarray(qp.A, float)
    chol = sla.cho_factor(h, lower=True, check_finite=False)
    uu0 = -sla.cho_solve(chol, qp.q0, check_finite=False)
    uth = -sla.cho_solve(chol, np.asarray(qp.Q, float), check_finite=False)
    hinv_at = sla.cho_solve(chol, a.T, check_finite=False)
    gram = a @ hinv_at
    gram = 0.5 * (gram + gram.T)
    lp, li, lv = _csc_by_column(np.asarray(qp.L, float))
    up, ui, uv = _csc_by_column(np.asarray(qp.U, float))
    return {"UU0": uu0, "UTH": uth.T, "C0": a @ uu0, "CTH": (a @ uth).T, "L0": qp.l0,
            "U0": qp.u0, "LPTR": lp, "LIDX": li, "LVAL": lv, "UPTR": up, "UIDX": ui,
            "UVAL": uv, "G": gram, "KT": hinv_at.T}


def _estimator(mpc: MPC) -> tuple[str, dict[str, np.ndarray], int, int, bool]:
    """Kind, constants, estimator state size, measurement size and whether it estimates a
    disturbance."""
    from ..estimation import DisturbanceObserver, KalmanFilter

    cm = mpc.model
    n, nw = cm.n, cm.nw
    bw = cm.Bw if nw else np.zeros((n, 1))
    if mpc.prediction_enhancement:
        return "prediction_enhancement", {"AM": cm.A, "BM": cm.B, "BWM": bw}, n, n, False
    est = mpc.estimator
    if est is None:
        return "state", {}, n, n, False
    if isinstance(est, KalmanFilter):
        o = est.outputs
        c, d, dw = cm.C[o], cm.D[o], cm.Dw[o]
        ae, be, bwe, ce, gain = cm.A, cm.B, bw, c, est.gain
        kind, dist, nz = "kalman", False, n
    elif isinstance(est, DisturbanceObserver):
        nd = est.Bd.shape[1]
        ae = est.a_aug
        be = np.vstack([cm.B, np.zeros((nd, cm.m))])
        bwe = np.vstack([bw, np.zeros((nd, bw.shape[1]))])
        ce, d, dw, gain = est.c_aug, cm.D, cm.Dw, est.gain
        kind, dist, nz = "disturbance_observer", True, n + nd
    else:
        raise TypeError(f"export: an estimator of type {type(est).__name__} cannot be "
                        "exported (KalmanFilter and DisturbanceObserver can)")
    dwe = dw if nw else np.zeros((ce.shape[0], 1))
    out = {"AE": ae, "BE": be, "BWE": bwe, "CE": ce, "DE": d, "DWE": dwe, "LE": gain}
    if dist:
        out["BDM"], out["CDM"] = est.Bd, est.Cd
    return kind, out, nz, ce.shape[0], dist


def _target(mpc: MPC) -> dict[str, np.ndarray]:
    """The steady-state target's linear maps from the state offset (``TE``) and the output
    offset (``TD``) to ``[x_s; u_s]``, probed column by column."""
    tg = mpc.target
    if tg is None:
        return {}
    cm = mpc.model
    n, m, p = cm.n, cm.m, cm.p
    te = np.zeros((n + m, n))
    td = np.zeros((n + m, max(p, 1)))
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        xs, us = tg.solve(e, None, None, None)
        te[:, j] = np.concatenate([xs, us])
    for j in range(p):
        e = np.zeros(p)
        e[j] = 1.0
        xs, us = tg.solve(None, e, None, None)
        td[:, j] = np.concatenate([xs, us])
    return {"TE": te, "TD": td, "CM": cm.C, "DM": cm.D}


def check_name(name: object) -> str:
    """Check the C prefix of the generated symbols and files.

    Parameters
    ----------
    name
        The prefix.

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    ValueError
        One line when it is not a C identifier of at most 41 characters.
    """
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"name = {name!r}: must be a C identifier (letters, digits, _) of at "
                         "most 41 characters")
    return name


def export_c(mpc: MPC, outdir: str | Path, *, name: str = "aeroctrl_mpc",
             precision: str = "double", max_iterations: int | None = None) -> CExport:
    """Write ``NAME.h`` and ``NAME.c``: the designed MPC as library-free C99.

    Parameters
    ----------
    mpc
        The designed controller (any backend; the condensed QP is exported).
    outdir
        Directory for the two files (created; the files are written atomically).
    name
        C identifier prefix of every symbol and the file names.
    precision
        ``"double"`` (default) or ``"float"``.
    max_iterations
        Active-set iteration cap per attempt; default that of the design's ``fast`` backend,
        ``4 (n_v + n_c)``.

    Returns
    -------
    CExport
        Paths, sizes and the static memory report.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision = {precision!r}: allowed values are "
                         f"{', '.join(PRECISIONS)}")
    check_name(name)
    qp, cm, pr = mpc.qp, mpc.model, mpc.problem
    nv, nc, nt = qp.n_variables, qp.n_constraints, pr.layout.size
    if max_iterations is None:
        max_iterations = 4 * (nv + nc)
    if int(max_iterations) != max_iterations or max_iterations < 1:
        raise ValueError(f"max_iterations = {max_iterations}: must be a positive integer")
    max_iterations = int(max_iterations)
    n, m, nw, p, h = cm.n, cm.m, cm.nw, cm.p, mpc.horizon
    consts = qp_constants(mpc)
    m_inf = np.full(m, np.inf)
    consts.update(ULO=-m_inf if mpc.u_min is None else mpc.u_min,
                  UHI=m_inf if mpc.u_max is None else mpc.u_max,
                  KLQR=mpc.K)
    if mpc.du_max is not None:
        consts["DU"] = mpc.du_max
    kind, est, nz, nmeas, dist = _estimator(mpc)
    consts.update(est)
    target = _target(mpc)
    if not dist:
        target.pop("TD", None)
    consts.update(target)
    refine = 2 if precision == "float" else 0
    if refine:
        consts["AROW"] = np.asarray(qp.A, float)
    ints = {"LPTR", "LIDX", "UPTR", "UIDX"}
    blocks, const_bytes = [], 0
    for key, arr in consts.items():
        text, size = _array(key, arr, precision, integer=key in ints)
        blocks.append(text)
        const_bytes += size
    rs = PRECISIONS[precision]
    ld = nv + 1
    ncs, nws, nps = max(nc, 1), max(nw, 1), max(p, 1)
    work_reals = nt + 9 * ld + ld * ld + 3 * ncs + 2 * nv + m + nws + 2 * n + (n + m) + nps
    work_reals += 2 * ncs if refine else 0
    work_ints = 2 * ld + ncs + 6
    if kind == "prediction_enhancement":
        work_reals += n
        work_ints += 1
    elif kind in ("kalman", "disturbance_observer"):
        work_reals += 2 * nz + nps
        work_ints += 1
    work_bytes = work_reals * rs + work_ints * 4
    lay = pr.layout
    tol = _TOLERANCES[precision]
    if kind == "state" or kind == "prediction_enhancement":
        meas_doc = f"the {n} states of the controller's model"
    else:
        meas_doc = f"the {nmeas} measured outputs"
    if mpc.preview:
        preview_len = h * nw
        preview_doc = f"the disturbance over the horizon, time-major ({h} steps x {nw})"
    else:
        preview_len, preview_doc = nw, f"the current disturbance ({nw}), for the estimator"
    summary = (f"H = {h}, {n} states, {m} inputs, {nw} disturbances, dt = {cm.dt:.6g} s, "
               f"{nv} QP variables, {nc} constraint rows, estimator {kind}"
               f"{', gust preview' if mpc.preview else ''}, {precision}")
    subs = {
        "P": name, "PU": name.upper(), "VERSION": _version(), "SUMMARY": summary,
        "REAL": precision, "NX": n, "NU": m, "NW": nw, "NP": p, "NZ": nz, "NMEAS": nmeas,
        "H": h, "PREVIEW_LEN": preview_len, "NV": nv, "NC": nc, "NT": nt,
        "MAXIT": max_iterations, "DT": f"{cm.dt:.17g}",
        "EST": {"state": 0, "prediction_enhancement": 1}.get(kind, 2),
        "HAS_DIST": int(dist), "HAS_TARGET": int(bool(target)),
        "PREVIEW": int(mpc.preview), "HAS_RATE": int(mpc.du_max is not None),
        "TH_X": lay.x.start, "TH_UPREV": lay.u_prev.start, "TH_OFF": lay.offset.start,
        "TH_XREF": lay.x_ref.start, "TH_UREF": lay.u_ref.start, "TH_YREF": lay.y_ref.start,
        "TH_PREV": lay.preview.start, "PRIMAL_TOL": f"((real){tol[0]:g})",
        "DUAL_TOL": f"((real){tol[1]:g})", "SING_TOL": f"((real){tol[2]:g})",
        "REFINE": refine, "CONST_BYTES": const_bytes, "WORK_BYTES": work_bytes,
        "MEAS_DOC": meas_doc,
        "PREVIEW_DOC": preview_doc, "CONSTANTS": "\n".join(blocks),
    }
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for ext in ("h", "c"):
        tpl = resources.files(__package__).joinpath(f"templates/controller.{ext}.in")
        text = tpl.read_text()
        text = re.sub(r"@([A-Z_]+)@", lambda mt: str(subs[mt.group(1)]), text)
        path = out / f"{name}.{ext}"
        _write_text_atomic(path, text)
        paths[ext] = path
    sizes = {"nx": n, "nu": m, "nw": nw, "nmeas": nmeas, "horizon": h, "nv": nv, "nc": nc,
             "nt": nt, "preview_len": preview_len, "max_iterations": max_iterations}
    return CExport(header=paths["h"], source=paths["c"], name=name, precision=precision,
                   memory={"constants": const_bytes, "work": work_bytes}, sizes=sizes,
                   estimator=kind,
                   extra={"preview": bool(mpc.preview),
                          "u_min": [float(v) for v in consts["ULO"]],
                          "u_max": [float(v) for v in consts["UHI"]],
                          "du_max": (None if mpc.du_max is None
                                     else [float(v) for v in mpc.du_max])})
