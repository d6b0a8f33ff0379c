"""Gust-load alleviation end to end (thesis section 6.3): case -> full-order coupled model ->
balanced ROM -> MPC / LQR -> closed-loop runs against the nonlinear plant.

The pipeline, every stage a plain function::

    case = load_case("models/goland_gla.toml", {"gust.length": 20.0})
    full = full_order_model(case)                  # cached artifact (models/generated/)
    rom = reduced_model(full, 8)                   # balanced ROM, cached too
    spec = load_controller_spec("controllers/goland_gla_mpc.toml")
    report = gust_run(case, spec, plant="nonlinear", full=full)

* :func:`full_order_model` -- the monolithic linear aeroelastic model of thesis eqs 4.18-4.19
  (:func:`aeroctrl.coupling.linear.coupled.physical_model`: linearised UVLM, Newmark beam with the
  case's ``beam.newmark_damping`` as in the plant, the linearised FSI interface about the
  undeformed wing, or about its static aeroelastic equilibrium when the case's incidence,
  gravity or tip loads load it (:func:`linear_settings`): the trimmed, deformed wing that is
  the nonlinear plant's reference too), the artifact of
  :func:`aeroctrl.workflows.models.full_order_model` that ``aeroctrl build`` writes too, with
  inputs ``[flap (rad), gust w/V at the gust reference line]`` (the gust lag states of eq 5.6)
  and outputs :data:`MODEL_OUTPUTS` ``[root bending strain, root torsion strain (1/m), tip
  vertical displacement (m)]`` -- the strains being ``kappa_1`` and ``kappa_2`` of the root
  node, the plant's :data:`aeroctrl.coupling.plant.OUTPUTS`.
* :func:`reduced_model` -- the balanced ROM (:func:`aeroctrl.rom.reduce`) of the strain outputs
  from both inputs, balanced together, scaled (:func:`rom_scales`) and frequency-limited to
  ``k <= ROM_BAND_K`` (the thesis's flap-only balancing: ``balancing="flap"``; order 8 for
  control, 10 for comparison: thesis figs 6.8-6.9), cached with
  the restriction ``W`` and the input offset that map a full state to the reduced one (the
  artifact ``aeroctrl reduce CASE --model physical`` writes too).
* :class:`StateMap` -- the controller's state from the nonlinear plant (thesis 6.3.3: full-state
  feedback "through the balancing transformation"): the plant's circulations, wake and beam
  deviations in the linear model's coordinates (:meth:`NonlinearPlant.linear_state`), the gust
  lag states from the known gust history, the flap history, then ``x_r = W^T (x - E^-1 B u)``.
  A controller spec with ``estimator.kind = "kalman"`` instead estimates the ROM state from the
  measured strains alone.
* :func:`gust_run` -- open loop and closed loop on the same gust against ``"nonlinear"`` (the
  plant), ``"linear"`` (the full-order model) or ``"rom"`` plants, with the JSON keys of the
  ``aeroctrl gust`` contract (DESIGN.md).

Timing convention: a command ``u[k]`` chosen at sample ``k`` is the flap the nonlinear plant
reaches at ``k + 1`` (:meth:`NonlinearPlant.step`), while the controller's model (the standard
form, inputs at the current step) and the linear plants apply it at ``k``: against the
nonlinear plant the loop has one sample (1.63 ms) more delay than its design model.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import scipy.sparse as sp

from ...case import Case
from ...coupling.channels import STRUCTURAL_OUTPUTS
from ...coupling.linear.build import LinearSettings
from ...errors import CaseError
from ...io import cached
from ...lti import DiscreteLTI
from ..models import FullOrder
from ..models import full_order_model as _full_order_model

U_DESIGN = 17.07
"""Design gust velocity (m/s), FAR 25.341 as used in thesis 6.3.1."""
GUST_LENGTHS = (10.0, 20.0, 40.0, 60.0, 80.0)
"""The '1 - cos' family of thesis fig 6.6 (m)."""
CRITICAL_LENGTH = 20.0
"""The critical gust length for peak bending (m, thesis 6.3.1)."""
DURATION = 0.9
"""Simulated time of the thesis's gust responses (s, figs 6.6-6.12)."""
PLANT_OUTPUTS = STRUCTURAL_OUTPUTS
"""The runs' outputs, of the plant and of the linear models alike (one spelling, one order:
:data:`aeroctrl.coupling.channels.STRUCTURAL_OUTPUTS`): root bending and torsion strains (1/m),
vertical tip displacement (m)."""
MODEL_OUTPUTS = STRUCTURAL_OUTPUTS
"""Outputs of the pipeline's full-order model (the same channels)."""
ROM_OUTPUTS = 2
"""The ROM keeps the first two outputs (the strains, bending and torsion; thesis 6.3.2)."""
PLANTS = ("nonlinear", "linear", "rom")
ROM_VERSION = 6  # 6: outputs [bending, torsion]; 5: command form (the plant's timing)
"""Version of the strain ROMs' construction; part of their key with the balancing and its
settings (4: both inputs, scaled, frequency-limited; 3: the flap-only balancing)."""
ROM_BALANCINGS = ("weighted", "flap")
"""How the strain ROMs are balanced (:func:`reduced_models`): ``"weighted"`` -- both inputs,
scaled by :func:`rom_scales`, on the band ``k <= ROM_BAND_K`` (default); ``"flap"`` -- the
thesis's flap-only ordinary balancing (6.3.2) with the gust column appended."""
FLAP_RANGE_DEG = 10.0
"""Expected flap range (deg) that scales the ROM's flap input: the flap limit of the
controllers (``limits.input_max_deg`` of ``controllers/goland_gla_*.toml``; thesis 6.3.3)."""
ROM_BAND_K = 1.5
"""Upper edge of the ROMs' balancing band, reduced frequency ``k = omega c/(2V)``: the range in
which the thesis asks its ROMs to agree with the full order (fig 6.9) and that holds the modes
the controller acts on (first bending 7.6 Hz, k ~ 0.31 at 140 m/s; the first torsion and the
20 m design gust's spectrum, ``k = pi c/L = 0.29``, lie below it too)."""
ROM_BAND_METHOD = "auto"
"""Frequency-limited Gramians of the weighted ROMs (:func:`aeroctrl.rom.reduce`): the exact
ones, and the modified (stable) ones for an order whose exact ROM would be unstable."""
SCALE_WINDOW_S = 3.0
"""Simulated time (s) of the design-gust response whose peaks scale the ROM's outputs."""


@dataclass(frozen=True)
class GlaSettings:
    """Settings of the gust runs (the Newmark damping of both the plant and the linear models is
    the case's ``beam.newmark_damping``; thesis 6.3.1: 0.5 %).

    Parameters
    ----------
    rom_method
        ``"residualise"`` or ``"truncate"`` (:func:`aeroctrl.rom.reduce`).
    duration
        Simulated time (s).
    coupling
        The nonlinear plant's coupling: ``"strong"`` (converged, the default: the system the
        linear models describe) or ``"staggered"`` (thesis eq 4.17, for comparison).
    """

    rom_method: str = "residualise"
    duration: float = DURATION
    coupling: str = "strong"

    def __post_init__(self) -> None:
        if self.coupling not in ("strong", "staggered"):
            raise CaseError(f"GlaSettings.coupling = {self.coupling!r}: allowed values are "
                            "strong, staggered")
        if not self.duration > 0:
            raise CaseError(f"GlaSettings.duration = {self.duration}: must be positive (s)")

    def as_dict(self) -> dict[str, Any]:
        return {"rom_method": self.rom_method, "duration": self.duration,
                "coupling": self.coupling}


LINEAR_SETTINGS = LinearSettings(n_modes=4, reference="undeformed", gust=True,
                                 flap_rate="difference")
"""The linear model of the pipeline for an unloaded wing: that of ``aeroctrl build`` (4 modes for
the generalised-coordinate outputs; the physical route does not truncate the structure)."""


def linear_settings(case: Case) -> LinearSettings:
    """The pipeline's linear model of a case: about the undeformed wing when it carries no load
    (zero incidence, no gravity: :data:`LINEAR_SETTINGS`), else about its static aeroelastic
    equilibrium at the case's incidence and gravity (the trimmed, deformed wing), which is the
    nonlinear plant's reference too.

    Parameters
    ----------
    case
        The case.
    """
    loaded = abs(case.flight.alpha_deg) > 0 or case.flight.gravity or any(
        np.any(np.asarray(getattr(case.beam, k))) for k in ("tip_force", "tip_moment",
                                                             "tip_follower_force",
                                                             "tip_follower_moment"))
    if not loaded:
        return LINEAR_SETTINGS
    return LinearSettings(n_modes=4, reference="static", gust=True, flap_rate="difference")


def _check(case: Case) -> None:
    if sum(len(s.control_surfaces) for s in case.surfaces) != 1:
        raise CaseError(f"{case.source}: surfaces.0.control_surfaces: the gust-alleviation "
                        f"pipeline needs exactly one control surface (the flap)")


def _gust_front(case: Case) -> float:
    """Gust reference line (m): the case's gust front, else the most upstream leading edge."""
    if case.gust is not None and case.gust.front is not None:
        return float(case.gust.front)
    return float(min(s.origin[0] for s in case.surfaces))


def full_order_model(case: Case, settings: GlaSettings | None = None, *, cache: bool = True,
                     root: str | Path | None = None, progress: bool = False,
                     rebuild: bool = False) -> FullOrder:
    """The full-order coupled model of a case, built once and cached.

    Parameters
    ----------
    case
        A wing with one flap and a beam following it (e.g. ``models/goland_gla.toml``).
    settings
        :class:`GlaSettings` (unused by the model; kept for a uniform signature).
    cache
        Load from / save to :func:`aeroctrl.io.cache_dir` (``models/generated``).
    root
        Root of the cache directory (default the current directory).
    progress
        Progress bar of the build (``tqdm.auto``: in a notebook too).
    rebuild
        Build and overwrite even if the artifact exists.

    Returns
    -------
    FullOrder
        The physical model with outputs :data:`MODEL_OUTPUTS`, about the reference of
        :func:`linear_settings` (undeformed, or the static equilibrium of a loaded wing).
    """
    _check(case)
    x_ref = _gust_front(case)
    # the same check on a cold and a warm cache, and before a build: a front farther from the
    # roots' leading edges than any surface extends cannot be the model's leading edge
    x_root = float(min(s.origin[0] for s in case.surfaces))
    extent = max(s.span + max(s.chord) for s in case.surfaces)
    if not abs(x_ref - x_root) <= extent:
        raise CaseError(f"{case.source}: gust.front = {x_ref} m: the linear model's gust input "
                        f"is the gust at the leading edge (x = {x_root:.6g} m at the root); put "
                        "the gust front there (or omit gust.front)")
    full = _full_order_model(case, linear_settings(case), "physical", cache=cache, root=root,
                             progress=progress, rebuild=rebuild)
    if full.gust_reference is None or abs(full.gust_reference - x_ref) > 1e-9 * case.scaling.chord:
        raise CaseError(f"{case.source}: gust.front = {x_ref} m: the linear model's gust input "
                        f"is the gust at the leading edge (x = {full.gust_reference:.6g} m); put "
                        "the gust front there (or omit gust.front)")
    return full.with_outputs(MODEL_OUTPUTS)


# --- the ROM ----------------------------------------------------------------------------------
REDUCED_KIND = "gla_rom"
"""The ``kind`` of a saved :class:`Reduced`."""


@dataclass(frozen=True, repr=False)
class Reduced:
    """A balanced ROM of the strain outputs and the map from full states.

    Attributes
    ----------
    model
        Explicit :class:`DiscreteLTI` of :func:`design_model` (command form: the flap command
        of sample ``k`` acts at ``k + 1``; the gust input over the step from ``k`` is the gust
        of ``k + 1``): inputs ``[flap, gust]``, outputs ``[root bending strain, root torsion
        strain]``, ``order`` states.
    W
        ``(n, r)`` restriction ``x_r = W^T x`` of the full model's descriptor states ``x``.
    input_offset
        ``(n, 2)`` input offset of the restriction (``x_r = W^T (x - offset u)``); ``None`` in
        command form, where the ROM state is ``W^T x``.
    hsv
        Hankel singular values of the full model (decreasing): of the scaled model's band
        Gramians for the ``"weighted"`` balancing, of the flap channel's for ``"flap"``.
    method
        ``"residualise"`` or ``"truncate"``.
    balancing
        ``"weighted"`` or ``"flap"`` (:data:`ROM_BALANCINGS`).
    info
        JSON-ready diagnostics of the reduction: for ``"weighted"`` the Gramians used
        (``"frequency-limited"`` or ``"frequency-limited (modified)"``), the band, the scales
        and the ROM's spectral radius.
    """

    model: DiscreteLTI
    W: np.ndarray
    input_offset: np.ndarray | None
    hsv: np.ndarray
    method: str
    balancing: str = "flap"
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def order(self) -> int:
        return self.model.n_states

    def __repr__(self) -> str:
        lead = np.array2string(np.asarray(self.hsv[:4]), precision=3)
        return (f"Reduced(order {self.order}, {self.method}, {self.balancing} balancing of "
                f"{self.W.shape[0]} states, leading HSVs {lead}, model={self.model!r})")

    def save(self, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
        """Save the ROM with its restriction ``W``, input offset and HSVs as a checksummed
        artifact (:func:`aeroctrl.io.save_artifact`: atomic, no pickle).

        Parameters
        ----------
        path
            Target file (``.npz``).
        meta
            Extra JSON-ready metadata.

        Returns
        -------
        Path
            ``path``.
        """
        from ...io import save_artifact

        arrays, m = self.model.to_arrays(prefix="rom_")
        arrays.update(W=np.asarray(self.W, float), hsv=np.asarray(self.hsv, float))
        if self.input_offset is not None:
            arrays["input_offset"] = np.asarray(self.input_offset, float)
        return save_artifact(path, arrays, {"kind": REDUCED_KIND, "model": m,
                                            "method": self.method, "balancing": self.balancing,
                                            "info": self.info, "user": dict(meta or {})})

    @classmethod
    def load(cls, path: str | Path) -> Reduced:
        """Load a ROM written by :meth:`save` (checksum verified).

        Parameters
        ----------
        path
            The ``.npz`` file.
        """
        from ...errors import ArtifactError
        from ...io import load_artifact

        a, meta = load_artifact(path)
        if meta.get("kind") != REDUCED_KIND:
            raise ArtifactError(f"{path}: holds a {meta.get('kind')!r} artifact, not a "
                                f"gust-alleviation ROM ({REDUCED_KIND!r})")
        return cls(DiscreteLTI.from_arrays(a, meta["model"], prefix="rom_"), a["W"],
                   a.get("input_offset"), a["hsv"], meta["method"], meta["balancing"],
                   dict(meta.get("info", {})))

    def to_mat(self, path: str | Path) -> Path:
        """The ROM for MATLAB (:meth:`aeroctrl.lti.DiscreteLTI.to_mat`: ``A, B, C, D``, ``Ts``
        in s, channel names, scaling) with ``hsv`` and the restriction ``W``.

        Parameters
        ----------
        path
            Target file (``.mat``).
        """
        return self.model.to_mat(path, {"hsv": np.asarray(self.hsv, float),
                                        "W": np.asarray(self.W, float)})

    def reduce_state(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The ROM state ``x_r = W^T x`` of a full descriptor state (``W^T (x - offset u)`` for a
        ROM with an input offset).

        Parameters
        ----------
        x
            ``(n,)`` state of the full-order (descriptor) model.
        u
            ``(2,)`` inputs ``[flap (rad), gust w/V]`` at the same sample.
        """
        if self.input_offset is not None:
            x = x - self.input_offset @ u
        return self.W.T @ x


def strain_model(full: FullOrder) -> DiscreteLTI:
    """The full-order model restricted to the strain outputs (what the ROM approximates).

    Parameters
    ----------
    full
        The pipeline's full-order model (outputs :data:`MODEL_OUTPUTS`; the first
        :data:`ROM_OUTPUTS` are kept).
    """
    m = full.model
    return DiscreteLTI(A=m.A, B=m.B, C=sp.csr_matrix(m.C)[:ROM_OUTPUTS],
                       D=sp.csr_matrix(m.D)[:ROM_OUTPUTS], dt=m.dt, E=m.E,
                       inputs_at_next_step=m.inputs_at_next_step, scaling=m.scaling,
                       input_names=m.input_names, output_names=m.output_names[:ROM_OUTPUTS])


def design_model(full: FullOrder) -> DiscreteLTI:
    """The strain model in command form, the one the ROMs and controllers are designed on.

    The command chosen at sample ``k`` is the flap the plant reaches at ``k + 1`` -- the
    nonlinear plant's timing (:meth:`aeroctrl.coupling.plant.NonlinearPlant.step`) -- so the
    model's inputs at the next step become inputs at the current step
    (:meth:`aeroctrl.lti.DiscreteLTI.command_form`): ``E x[k+1] = A x[k] + B [u[k];
    g[k+1]]``, ``y[k] = C x[k]`` (no feedthrough: the flap deflection is a state). The gust
    column acting over the step from ``k`` is the gust of sample ``k + 1``.

    Parameters
    ----------
    full
        The pipeline's full-order model.
    """
    return strain_model(full).command_form()


def full_order_design(full: FullOrder) -> Reduced:
    """The design model at full order, as a :class:`Reduced` of the full model's states (no
    reduction; a controller spec's ``model.rom_order = 0``): :func:`design_model` made explicit
    (dense ``E^-1 A``, ``E^-1 B``), ``W = I`` (the controller's state is the full descriptor
    state), no Hankel singular values, ``method = "full_order"``.

    Parameters
    ----------
    full
        The pipeline's full-order model.
    """
    model = design_model(full).explicit()
    n = model.n_states
    if n != full.n_states:  # command form adds delay states only for a direct feedthrough
        raise ValueError(f"the design model has {n} states, the full model {full.n_states}")
    return Reduced(model, np.eye(n), None, np.zeros(0), "full_order", "none",
                   {"full_order": True})


def rom_scales(full: FullOrder) -> tuple[np.ndarray, np.ndarray]:
    """Input and output scales of the ``"weighted"`` balancing.

    Inputs by their expected ranges: the flap by its limit :data:`FLAP_RANGE_DEG` (rad), the gust
    input ``w/V`` by the design gust ``U_DESIGN / V``. Outputs by allowable strains, taken as the
    open-loop peaks of the full-order model under the critical design gust (``1 - cos``,
    :data:`CRITICAL_LENGTH`, :data:`U_DESIGN`; thesis 6.3.1: the load the wing must carry),
    over :data:`SCALE_WINDOW_S` -- 0.0220 and 0.0139 1/m (bending, torsion) for the Goland wing
    at M = 8, N = 20.

    Parameters
    ----------
    full
        The pipeline's full-order model (:func:`full_order_model`).

    Returns
    -------
    input_scale
        ``(2,)`` ``[flap (rad), gust (w/V)]``.
    output_scale
        ``(2,)`` ``[root bending strain, root torsion strain]`` (1/m).
    """
    from ...aero.gusts import one_minus_cos

    sm = strain_model(full)
    v, dt = sm.scaling.velocity, sm.time_step_seconds
    steps = int(round(SCALE_WINDOW_S / dt))
    x_ref = float(full.gust_reference)
    gust = one_minus_cos(U_DESIGN, CRITICAL_LENGTH, front=x_ref).samples(steps + 1, dt, v,
                                                                        x=x_ref) / v
    y, _ = sm.simulate(np.column_stack([np.zeros_like(gust), gust]))
    return np.array([np.radians(FLAP_RANGE_DEG), U_DESIGN / v]), np.abs(y).max(axis=0)


def _reduce(full: FullOrder, orders: Sequence[int], method: str, algorithm: str = "dense",
            balancing: str = "weighted") -> list[Reduced]:
    """The strain ROMs of one balancing (:data:`ROM_BALANCINGS`) by the ``"dense"`` or the
    ``"lowrank"`` algorithm (:func:`aeroctrl.rom.reduce`; for the weighted balancing the
    frequency-limited Gramians from impulse responses, :mod:`aeroctrl.rom.frequency_lowrank`)."""
    if balancing == "flap":
        return _reduce_flap(full, orders, method, algorithm)
    if balancing != "weighted":
        raise ValueError(f"balancing = {balancing!r}: allowed values are "
                         + ", ".join(repr(b) for b in ROM_BALANCINGS))
    from ...rom import reduce_orders

    su, sy = rom_scales(full)
    results = reduce_orders(design_model(full), list(orders), method,
                            algorithm="lowrank" if algorithm == "lowrank" else "dense",
                            band=(0.0, ROM_BAND_K), band_method=ROM_BAND_METHOD,
                            input_scale=su, output_scale=sy)
    keys = ("balancing", "band", "input_scale", "output_scale", "rom_spectral_radius")
    return [_flap_balanced(Reduced(rom, np.asarray(proj.W), proj.input_offset,
                                   np.asarray(hsv), method, "weighted",
                                   {"gramians" if k == "balancing" else k: proj.info[k]
                                    for k in keys if k in proj.info}))
            for rom, proj, hsv in results]


def _flap_balanced(red: Reduced) -> Reduced:
    """The same ROM in the balanced coordinates of its own flap -> strains channel.

    A ROM's state coordinates are free (a similarity changes no transfer function), but the
    controller specs weigh the ROM states directly (thesis 6.3.3: unit weights on the balanced
    states), and what that penalises depends on the coordinates. The thesis's ROM states are
    balanced on the flap; so are these: the ordinary Gramians of ``(A_r, b_r_flap, C_r)`` made
    equal and diagonal (square-root method, :func:`aeroctrl.rom.balanced_realisation`). On the
    coarse Goland model (M = 6, N = 8) the unit-weight MPC (H = 100) against the strongly
    coupled nonlinear plant changes the peak torsion strain by -31 % with the same 8-state ROM
    in its frequency-limited balanced coordinates, by -45 % in these, and by -46 % with the
    thesis's flap-only ROM (with the earlier staggered plant: +8, -44 and -44 %). Kept as they
    are if the flap channel of the ROM is not minimal (its balancing would drop states)."""
    from ...rom import ReductionError, balanced_realisation

    m = red.model
    flap = DiscreteLTI(A=m.A, B=np.asarray(m.B)[:, [0]], C=m.C, D=np.asarray(m.D)[:, [0]],
                       dt=m.dt)
    try:
        _, t, t_inv, _ = balanced_realisation(flap)
    except ReductionError:
        return red
    if t.shape[1] < m.n_states:
        return red
    rom = DiscreteLTI(A=t_inv @ m.A @ t, B=t_inv @ m.B, C=m.C @ t, D=m.D, dt=m.dt,
                      scaling=m.scaling, input_names=m.input_names,
                      output_names=m.output_names)
    return Reduced(rom, red.W @ t_inv.T, red.input_offset, red.hsv, red.method, red.balancing,
                   red.info)


def _reduce_flap(full: FullOrder, orders: Sequence[int], method: str,
                 algorithm: str = "dense") -> list[Reduced]:
    """Balance the flap -> strains model (thesis 6.3.2: the flap is the sole input of the
    balancing) and append the gust column of each ROM, consistent with the method: for
    truncation ``W^T B_w``; for residualisation (eqs 6.2-6.3 in full coordinates, see
    :mod:`aeroctrl.rom.core`) ``(I - A_r) W^T Y_w`` and ``D_w + C Y_w - C_r W^T Y_w`` with
    ``Y_w = (I - A)^-1 B_w``, so the ROM's steady gust gain is the full model's exactly."""
    import scipy.sparse.linalg as spla

    from ...rom import reduce_orders

    sm = design_model(full)
    flap = DiscreteLTI(A=sm.A, B=sp.csr_matrix(sm.B)[:, [0]], C=sm.C,
                       D=sp.csr_matrix(sm.D)[:, [0]], dt=sm.dt, E=sm.E, scaling=sm.scaling,
                       input_names=sm.input_names[:1], output_names=sm.output_names)
    results = reduce_orders(flap, list(orders), method, algorithm=algorithm)
    e, f = sp.csc_matrix(sm.E), sp.csc_matrix(sm.A)
    c = sp.csr_matrix(sm.C)
    b_gust = sp.csr_matrix(sm.B)[:, [1]].toarray()[:, 0]
    b_w = spla.splu(e).solve(b_gust)  # standard-form gust column E^-1 B_w
    d_w = sp.csr_matrix(sm.D).toarray()[:, 1]
    y_w = spla.splu(sp.csc_matrix(e - f)).solve(b_gust) if method == "residualise" else None
    out = []
    for rom, proj, hsv in results:
        w = np.asarray(proj.W)
        ar, br, cr = np.asarray(rom.A), np.asarray(rom.B), np.asarray(rom.C)
        dr = np.asarray(rom.D)
        if method == "residualise":
            wy = w.T @ y_w
            brw = (np.eye(ar.shape[0]) - ar) @ wy
            drw = d_w + c @ y_w - cr @ wy
        else:
            brw, drw = w.T @ b_w, d_w
        model = DiscreteLTI(A=ar, B=np.column_stack([br[:, 0], brw]), C=cr,
                            D=np.column_stack([dr[:, 0], drw]), dt=rom.dt, scaling=sm.scaling,
                            input_names=sm.input_names, output_names=sm.output_names)
        out.append(Reduced(model, w, None, np.asarray(hsv), method, "flap"))
    return out


def rom_key(full: FullOrder, order: int, method: str, algorithm: str,
            balancing: str = "weighted") -> tuple[Any, ...]:
    """Cache key parts of a strain ROM: the version, the full model's key, the order, the
    method and the balancing with its settings.

    Parameters
    ----------
    full
        The full-order model.
    order
        ROM order.
    method
        ``"residualise"`` or ``"truncate"``.
    algorithm
        ``"dense"`` or ``"lowrank"`` (the weighted balancing's low-rank ROMs get their own key;
        its dense ones keep the key they had before the low-rank option).
    balancing
        :data:`ROM_BALANCINGS`.
    """
    if balancing == "flap":
        return (ROM_VERSION, full.key, int(order), method, algorithm, "flap")
    settings = {"band_k": [0.0, ROM_BAND_K], "band_method": ROM_BAND_METHOD,
                "flap_range_deg": FLAP_RANGE_DEG, "gust_range_m_s": U_DESIGN,
                "allowable_strains": f"design gust {CRITICAL_LENGTH} m, {SCALE_WINDOW_S} s"}
    if algorithm == "lowrank":
        settings["algorithm"] = "lowrank"
    return (ROM_VERSION, full.key, int(order), method, "dense", balancing, settings)


def rom_artifact_path(full: FullOrder, order: int, method: str = "residualise",
                      algorithm: str = "dense", balancing: str = "weighted",
                      root: str | Path | None = None) -> Path:
    """Where :func:`reduced_models` caches the ROM of these settings.

    Parameters
    ----------
    full, order, method, algorithm, balancing
        As for :func:`rom_key`.
    root
        Root of the cache directory (default the current directory).
    """
    from ...io import artifact_path

    return artifact_path("rom_strains", rom_key(full, order, method, algorithm, balancing),
                         root=root)[0]


def reduced_models(full: FullOrder, orders: Sequence[int], method: str = "residualise", *,
                   algorithm: str = "dense", balancing: str = "weighted", cache: bool = True,
                   root: str | Path | None = None, progress: bool = False,
                   rebuild: bool = False) -> list[Reduced]:
    """Balanced ROMs of several orders from one Gramian computation, each cached.

    Parameters
    ----------
    full
        The pipeline's full-order model (:func:`full_order_model`).
    orders
        ROM orders.
    method
        ``"residualise"`` or ``"truncate"``.
    algorithm
        ``"dense"`` or ``"lowrank"`` (:func:`aeroctrl.rom.reduce`). For the ``"flap"``
        balancing at 2172 states their leading HSVs agree to 2e-9, the low-rank one being
        about 3 times faster. For the ``"weighted"`` one ``"dense"`` is the Schur-form method
        (:mod:`aeroctrl.rom.frequency`, 50-230 s of CPU at 2172 states with one or two BLAS
        threads here) and ``"lowrank"`` the band Gramians from impulse responses
        (:mod:`aeroctrl.rom.frequency_lowrank`, 20-33 s; the leading six band HSVs agree to
        5e-8, the ROMs' responses over k <= 1.5 to 1e-6); the ROMs are cached.
    balancing
        ``"weighted"`` (default): both inputs balanced together, scaled by their expected
        ranges and the outputs by allowable strains (:func:`rom_scales`), on the frequency-limited
        Gramians of ``k <= ROM_BAND_K`` (``ROM_BAND_METHOD``); residualisation keeps both steady
        gains. ``"flap"``: the thesis's flap-only ordinary balancing (see :func:`_reduce_flap`),
        kept for comparison.
    cache, root
        As :func:`aeroctrl.io.cached`; the key is :func:`rom_key`.
    progress
        A progress bar while the reduction runs (``tqdm.auto``; the balancing of the thesis
        size takes minutes, once).
    rebuild
        Reduce and overwrite even if the artifacts exist.

    Returns
    -------
    list of Reduced
        Inputs ``[flap, gust]``, outputs the two root strains.
    """
    from ..._progress import compile_notice, stages

    parts = {r: rom_key(full, r, method, algorithm, balancing) for r in orders}
    todo = [r for r in orders
            if rebuild or not (cache and rom_artifact_path(full, r, method, algorithm, balancing,
                                                root=root).is_file())]
    built: dict[int, Reduced] = {}
    if todo:
        with compile_notice("balanced ROM"), stages(
                [f"{balancing} balancing of {full.n_states} states to orders {todo}"],
                progress, "reduce") as st:
            built = dict(zip(todo, _reduce(full, todo, method, algorithm, balancing),
                             strict=True))
            st.next()
    sc = full.model.scaling

    def encode(red: Reduced) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        rom = red.model
        arrays = {"A": rom.A, "B": rom.B, "C": rom.C, "D": rom.D, "W": red.W, "hsv": red.hsv}
        if red.input_offset is not None:
            arrays["input_offset"] = red.input_offset
        return (arrays,
                {"order": rom.n_states, "method": method, "balancing": red.balancing,
                 "algorithm": algorithm,
                 "full_key": full.key, "dt": rom.dt, "input_names": list(rom.input_names),
                 "output_names": list(rom.output_names), "info": red.info})

    def decode(a: dict[str, np.ndarray], meta: dict[str, Any]) -> Reduced:
        rom = DiscreteLTI(A=a["A"], B=a["B"], C=a["C"], D=a["D"], dt=float(meta["dt"]),
                          scaling=sc, input_names=tuple(meta["input_names"]),
                          output_names=tuple(meta["output_names"]))
        return Reduced(rom, a["W"], a.get("input_offset"), a["hsv"], method,
                       str(meta.get("balancing", balancing)), dict(meta.get("info", {})))

    out = []
    for r in orders:
        def build(r: int = r) -> Reduced:
            return built[r] if r in built else _reduce(full, [r], method, algorithm,
                                                       balancing)[0]

        out.append(cached("rom_strains", parts[r], build, encode, decode, root=root,
                          cache=cache, rebuild=rebuild)[0])
    return out


def reduced_model(full: FullOrder, order: int = 8, method: str = "residualise", *,
                  balancing: str = "weighted", cache: bool = True,
                  root: str | Path | None = None, progress: bool = False,
                  rebuild: bool = False) -> Reduced:
    """The balanced ROM of ``order`` states (see :func:`reduced_models`).

    Parameters
    ----------
    full
        The pipeline's full-order model.
    order
        ROM order (8 for control, thesis 6.3.2).
    method
        ``"residualise"`` or ``"truncate"``.
    balancing
        ``"weighted"`` (default) or ``"flap"`` (:data:`ROM_BALANCINGS`).
    cache, root
        As :func:`reduced_models` (dense algorithm).
    progress
        Progress bar of the reduction (``tqdm.auto``).
    rebuild
        Reduce and overwrite even if the artifact exists.
    """
    return reduced_models(full, [order], method, balancing=balancing, cache=cache,
                          root=root, progress=progress, rebuild=rebuild)[0]


def check_rom_order(order: int, full: FullOrder, key: str = "rom_order",
                    rom: Reduced | None = None) -> None:
    """Check a ROM order against the full-order model (before the reduction) and, with
    ``rom``, against the ROM the reduction gave (after it).

    The balanced reduction keeps at most the numerically minimal order (the Hankel singular
    values above ``n eps sigma_1``, :func:`aeroctrl.rom.core.minimal_order`), which only the
    reduction itself computes: an order above it gives a smaller ROM, refused here.

    Parameters
    ----------
    order
        The requested order.
    full
        The full-order model (its ``n_states``).
    key
        How the order was given, for the message (``"rom_order"``, or
        ``"<spec>: model.rom_order"``).
    rom
        The reduced model of ``order``, or ``None`` (check before reducing).

    Raises
    ------
    CaseError
        One line naming ``key``, the order and the allowed orders.
    """
    n = full.n_states
    if order == 0:  # no reduction
        if rom is not None and rom.order != n:
            raise CaseError(f"{key} = 0 (full order): the model given has {rom.order} states, "
                            f"the full-order model {n}")
        return
    if not 1 <= order < n:
        raise CaseError(f"{key} = {order}: must be 0 (no reduction: the full-order model) or "
                        f"lie between 1 and {n - 1} (the full-order model has {n} states)")
    if rom is not None and rom.order != order:
        raise CaseError(f"{key} = {order}: the balanced reduction of the {n}-state model gives "
                        f"only {rom.order} states (its other Hankel singular values are at "
                        f"round-off); allowed 1 to {rom.order}, or 0 (no reduction)")


def rom_of(full: FullOrder, order: int, key: str, settings: GlaSettings, **kw: Any) -> Reduced:
    """The ROM of ``order`` (0: the full-order design model), its order checked before and
    after the reduction (:func:`check_rom_order`).

    Parameters
    ----------
    full
        The full-order model.
    order
        States of the ROM; 0 for the full-order design model (no reduction).
    key
        How the order was given, for messages (as :func:`check_rom_order`).
    settings
        The workflow's settings (its ``rom_method``).
    **kw
        Passed to :func:`reduced_model` (e.g. ``progress``).

    Returns
    -------
    Reduced
        The reduced (or full-order design) model.
    """
    check_rom_order(order, full, key)
    if order == 0:
        return full_order_design(full)
    rom = reduced_model(full, order, settings.rom_method, **kw)
    check_rom_order(order, full, key, rom)
    return rom


def spec_models(case: Case, spec: Any, settings: GlaSettings | None = None, *,
                full: FullOrder | None = None, rom: Reduced | None = None, cache: bool = True,
                root: str | Path | None = None, progress: bool = False,
                rebuild: bool = False) -> tuple[FullOrder, Reduced]:
    """The full-order model and the ROM of a controller spec (``model.rom_order``), with the
    order checked against the model's real state count before the reduction runs and against
    the ROM it gave after (:func:`check_rom_order`).

    Parameters
    ----------
    case
        The gust case (:func:`gust_case`).
    spec
        A :class:`~aeroctrl.control.spec.ControllerSpec`.
    settings
        :class:`GlaSettings` (its ``rom_method``).
    full, rom
        Models already built (default: built or loaded from the cache).
    cache, root, progress, rebuild
        As :func:`setup`.

    Raises
    ------
    CaseError
        ``model.rom_order`` not below the full-order model's states, or above what the
        balanced reduction gives (one line naming the spec's key).
    """
    settings = settings or GlaSettings()
    full = full or full_order_model(case, settings, cache=cache, root=root, progress=progress,
                                    rebuild=rebuild)
    if rom is None:
        rom = rom_of(full, spec.rom_order, f"{spec.source}: model.rom_order", settings,
                     cache=cache, root=root, progress=progress, rebuild=rebuild)
    return full, rom
