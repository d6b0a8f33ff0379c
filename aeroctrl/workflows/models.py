"""The linear models of a case, each built once and kept as an artifact.

Every command and function that needs a case's full-order model asks here, so that one model is
one file (:func:`aeroctrl.io.cached`): ``aeroctrl build``, ``aeroctrl reduce``, ``aeroctrl gust``,
the sweeps and the Python API share it. The key is the case content the linear model depends on
(:func:`linear_content`: everything but the name, the description and the ``[gust]`` profile,
which only drives simulations), the :class:`~aeroctrl.coupling.linear.build.LinearSettings`,
the route and :data:`MODEL_VERSION`.

* :func:`full_order_model` -- the coupled linear model of a case: ``route="physical"`` the
  monolithic model in beam coordinates (route (b), eqs 4.18-4.19, the control-design plant),
  ``route="modal"`` the modal aerodynamics + modal beam (route (a)); both are
  :class:`~aeroctrl.lti.DiscreteLTI` with inputs ``[flaps; gust w/V]`` and outputs
  ``[root_bending_strain, root_torsion_strain, tip_displacement_z, q1..qn]``
  (:data:`aeroctrl.coupling.channels.STRUCTURAL_OUTPUTS`);
* :func:`modal_aero_model` -- the modal aerodynamics of eq 5.7 (the flutter model: one artifact
  serves every speed and density);
* :func:`build_report` -- the result of ``aeroctrl build``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..case import Case
from ..coupling.linear.build import LinearSettings, build_linear, resolved_settings
from ..coupling.linear.modal_aero import ModalAerodynamics
from ..errors import CaseError
from ..io import CacheInfo, cached
from ..lti import DiscreteLTI

ROUTES = ("physical", "modal")
MODEL_VERSION = 6  # 4: channel names of aeroctrl.coupling.channels; 5: the flaps' wake and
# reference-force terms about a loaded reference; 6: a lumped mass on a shared root node in its
# owner's material frame
"""Version of the linear models' construction; part of every model key."""


def linear_content(case: Case) -> dict[str, Any]:
    """The parts of a case its linear models depend on: all but ``name``, ``description`` and
    ``[gust]`` (the gust's profile drives simulations; the gust input of a linear model is
    ``w/V`` at the leading edge whatever the gust).

    Parameters
    ----------
    case
        The case (its raw mapping after overrides).
    """
    d = dict(case.raw)
    for k in ("name", "description", "gust"):
        d.pop(k, None)
    return d


@dataclass(frozen=True, repr=False)
class FullOrder:
    """The full-order coupled model of a case.

    Attributes
    ----------
    model
        Descriptor :class:`~aeroctrl.lti.DiscreteLTI` (sparse, inputs at the next step,
        nondimensional time with its scaling).
    route
        ``"physical"`` or ``"modal"``.
    blocks
        ``name -> (start, stop)`` of the state vector (physical route): ``aero``
        (``[Gamma; Gamma_w; Gamma']``, nondimensional), ``gust`` (lags ``g_j = w[n-j]``),
        ``eta`` (m, rad), ``eta_dot`` (SI), ``history`` (flap ``[beta[n], beta[n-1]]``).
    gust_reference
        x of the gust reference line (m): the gust input is ``w/V`` there; ``None`` without
        gust inputs.
    frequencies_hz
        In-vacuo natural frequencies of the modes used (Hz).
    info
        Where the artifact is and whether it was loaded (:class:`~aeroctrl.io.CacheInfo`).
    """

    model: DiscreteLTI
    route: str
    blocks: dict[str, tuple[int, int]]
    gust_reference: float | None
    frequencies_hz: tuple[float, ...]
    info: CacheInfo

    @property
    def n_states(self) -> int:
        return self.model.n_states

    def __repr__(self) -> str:
        where = "not cached" if self.path is None else (
            f"{'loaded from' if self.info.loaded else 'built, saved in'} {self.path.name}")
        return f"FullOrder({self.route} route, {where}, model={self.model!r})"

    @property
    def key(self) -> str:
        return self.info.key

    @property
    def path(self) -> Path | None:
        return self.info.path

    @property
    def build_time_s(self) -> float:
        """Seconds to build (0 when loaded from the cache)."""
        return 0.0 if self.info.loaded else self.info.seconds

    def with_outputs(self, names: tuple[str, ...]) -> FullOrder:
        """The same model with a selection of its outputs.

        Parameters
        ----------
        names
            Output names, a selection of the model's in any order.
        """
        import scipy.sparse as sp

        m = self.model
        missing = [n for n in names if n not in m.output_names]
        if missing:
            raise CaseError(f"outputs {missing}: the model has {list(m.output_names)}")
        rows = [m.output_names.index(n) for n in names]
        sub = DiscreteLTI(A=m.A, B=m.B, C=sp.csr_matrix(m.C)[rows], D=sp.csr_matrix(m.D)[rows],
                          dt=m.dt, E=m.E, inputs_at_next_step=m.inputs_at_next_step,
                          scaling=m.scaling, input_names=m.input_names,
                          output_names=tuple(names))
        return FullOrder(sub, self.route, self.blocks, self.gust_reference,
                         self.frequencies_hz, self.info)


def full_order_model(case: Case, settings: LinearSettings | None = None,
                     route: str = "physical", *, cache: bool = True,
                     root: str | Path | None = None, rebuild: bool = False,
                     progress: bool = False) -> FullOrder:
    """The full-order coupled model of a case at its flight condition, built once.

    Parameters
    ----------
    case
        A case with ``[[surfaces]]`` and a surface-following ``[beam]``.
    settings
        :class:`~aeroctrl.coupling.linear.build.LinearSettings` (default: 4 modes, undeformed
        reference, gust input, one flap input per control surface).
    route
        ``"physical"`` (route (b), default) or ``"modal"`` (route (a)).
    cache, root, rebuild
        As :func:`aeroctrl.io.cached` (the cache is ``models/generated`` under ``root``, or
        ``$AEROCTRL_CACHE``).
    progress
        Progress bar of the build (``tqdm.auto``: in a notebook too) and of the static solver
        (static references). The first build in a fresh install also compiles the Numba kernels
        (minutes; announced on stderr, :func:`aeroctrl._progress.compile_notice`).

    Returns
    -------
    FullOrder
    """
    from ..coupling.linear.coupled import physical_state_slices

    if route not in ROUTES:
        raise CaseError(f"--model {route!r}: allowed values are {', '.join(ROUTES)}")
    s = resolved_settings(case, settings)

    def build() -> FullOrder:
        from .._progress import compile_notice, stages

        with compile_notice("full-order model"), stages(
                ["linearise (UVLM, interface, modes)", f"couple ({route} route)"], progress,
                f"build {case.name}") as st:
            lin = build_linear(case, s, progress=progress)
            st.next()
            model = lin.physical() if route == "physical" else lin.modal()
            st.next()
        blocks: dict[str, tuple[int, int]] = {}
        if route == "physical":
            sl = physical_state_slices(lin.lm, lin.system.model, lin.gust)
            blocks = {k: (int(v.start), int(v.stop)) for k, v in sl.items()}
            # the wake-vertex states of a model about a trim come last, then (with a gust
            # input) the gust their vertices carry, one state per vertex
            n_wake = 0
            if lin.trim is not None:
                wm = lin.wake_motion()
                n_wake = 0 if wm.is_zero else wm.n_states
            n_carried = n_wake // 3 if lin.gust is not None else 0
            end = model.n_states - n_carried
            blocks["history"] = (blocks["eta_dot"][1], end - n_wake)
            if n_wake:
                blocks["wake_vertices"] = (end - n_wake, end)
            if n_carried:
                blocks["wake_gust"] = (end, model.n_states)
        x_ref = float(lin.gust.x_ref) if lin.gust is not None else None
        return FullOrder(model, route, blocks, x_ref,
                         tuple(float(f) for f in lin.basis.frequencies_hz), _NO_INFO)

    def encode(f: FullOrder) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays, meta = f.model.to_arrays(prefix="sys_")
        return arrays, {"case": case.name, "source": case.source, "route": route,
                        "settings": s.as_dict(), "model": meta, "blocks": f.blocks,
                        "gust_reference": f.gust_reference,
                        "frequencies_hz": list(f.frequencies_hz)}

    def decode(arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> FullOrder:
        model = DiscreteLTI.from_arrays(arrays, meta["model"], prefix="sys_")
        blocks = {k: (int(v[0]), int(v[1])) for k, v in meta["blocks"].items()}
        return FullOrder(model, route, blocks, meta["gust_reference"],
                         tuple(meta["frequencies_hz"]), _NO_INFO)

    value, info = cached(f"linear_{route}", (MODEL_VERSION, linear_content(case), s.as_dict()),
                         build, encode, decode, label=case.name, root=root, cache=cache,
                         rebuild=rebuild)
    return FullOrder(value.model, route, value.blocks, value.gust_reference,
                     value.frequencies_hz, info)


_NO_INFO = CacheInfo(None, "", False, 0.0)


def build_report(case: Case, route: str = "physical", n_modes: int = 4,
                 rebuild: bool = False, progress: bool = False) -> dict[str, Any]:
    """The result of ``aeroctrl build``.

    Parameters
    ----------
    case
        The case.
    route
        ``"physical"`` or ``"modal"``.
    n_modes
        Structural modes.
    rebuild
        Rebuild even if the artifact exists.
    progress
        Progress bars.

    Returns
    -------
    dict
        JSON keys ``artifact``, ``states``, ``inputs``, ``outputs``, ``build_time_s`` (and
        ``loaded``, ``route``, ``sample_time`` (s)).
    """
    if n_modes < 1:
        raise CaseError(f"--modes = {n_modes}: must be a positive integer")
    full = full_order_model(case, LinearSettings(n_modes=n_modes), route, rebuild=rebuild,
                            progress=progress)
    model = full.model
    return {"case": case.name, "route": route, "artifact": str(full.path),
            "loaded": full.info.loaded, "states": model.n_states,
            "inputs": list(model.input_names), "outputs": list(model.output_names),
            "build_time_s": full.info.seconds, "sample_time": model.time_step_seconds}


def modal_aero_model(case: Case, n_modes: int = 4, *, rebuild: bool = False,
                     cache: bool = True, root: str | Path | None = None
                     ) -> tuple[ModalAerodynamics, CacheInfo]:
    """The modal aerodynamics (eq 5.7, with flap and gust channels) of a case, built once.

    Parameters
    ----------
    case
        The case.
    n_modes
        In-vacuo modes of the basis.
    rebuild, cache, root
        As :func:`aeroctrl.io.cached`.

    Returns
    -------
    model, info
        The :class:`~aeroctrl.coupling.linear.modal_aero.ModalAerodynamics` and its
        :class:`~aeroctrl.io.CacheInfo`.
    """
    s = LinearSettings(n_modes=n_modes)

    def encode(ma: ModalAerodynamics) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        arrays, meta = ma.to_arrays()
        return arrays, {**meta, "case": case.name, "settings": s.as_dict()}

    return cached("modal_aero", (MODEL_VERSION, linear_content(case), s.as_dict()),
                  lambda: build_linear(case, s).modal_aero(), encode,
                  ModalAerodynamics.from_arrays, label=case.name, root=root, cache=cache,
                  rebuild=rebuild)
