"""The case with its gust and the plants of the gust-load alleviation pipeline: the 1-cos or
sampled gust of a case, turbulence fields, the nonlinear plant and the map from the plant's state
to the ROM's (:class:`StateMap`, thesis 6.3.3). The runs that fly them are
:mod:`aeroctrl.workflows.gla.runs`."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ...aero.gusts import SampledGust, VerticalGust, gust_series
from ...case.load import Case, load_case
from ...errors import CaseError
from ..models import FullOrder
from .models import (
    PLANT_OUTPUTS,
    GlaSettings,
    Reduced,
)


# --- gusts ------------------------------------------------------------------------------------
def gust_case(case: str | Path | Case | Mapping[str, Any], length: float | None = None,
              amplitude: float | None = None, overrides: Any = None) -> Case:
    """The case with a '1 - cos' ``[gust]`` of ``length`` (m) and ``amplitude`` (m/s).

    Giving a ``length`` makes the gust '1 - cos' whatever the case's ``gust.shape`` (a
    sinusoidal gust becomes a '1 - cos' one of that length); without a length the case's gust
    is kept as it is (its shape too), with the amplitude changed if one is given.

    Parameters
    ----------
    case
        Path of a case file, a loaded case or its mapping; it must have a ``[gust]``.
    length
        Gust length ``L_g`` (m, > 0); default the case's ``gust.length``.
    amplitude
        Design gust velocity (m/s, positive up); ``None`` keeps the case's
        ``gust.amplitude``.
    overrides
        Further ``--set`` overrides: a mapping ``{dotted.key: value}`` or a list of
        ``"key=value"``.
    """
    over: list[str] = []
    if isinstance(overrides, Mapping):
        over += [f"{k}={_toml(v)}" for k, v in overrides.items()]
    elif overrides:
        over += list(overrides)
    if length is not None:
        if not length > 0:
            raise CaseError(f"--gust-length = {length}: must be a positive length (m)")
        over.append(f"gust.length={float(length)!r}")
        over.append("gust.shape=one_minus_cos")
    if amplitude is not None:
        over.append(f"gust.amplitude={float(amplitude)!r}")
    if isinstance(case, Case):
        if not over:
            return case
        import copy

        case = copy.deepcopy(dict(case.raw))
    c = load_case(case, over)
    if c.gust is None:
        raise CaseError(f"{c.source}: gust: the case has no [gust] section; add a "
                        "'one_minus_cos' [gust] (see models/goland_gla.toml)")
    return c


def _toml(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return v
    return repr(v) if not isinstance(v, list | tuple) else "[" + ",".join(_toml(x) for x in v) + "]"


# --- plants and state maps --------------------------------------------------------------------
class StateMap:
    """Full-state feedback from the nonlinear plant: the ROM's state of the plant's state.

    Thesis 6.3.3 ("full-state feedback through the balancing transformation"): at each sample
    the plant's circulations, wake and beam deviations are expressed in the full-order model's
    coordinates (:class:`aeroctrl.coupling.coordinates.LinearStateMap`), the gust lag states are
    filled from the known gust history and the flap history from the plant's flaps, and the ROM
    state is ``x_r = W^T x`` (:meth:`Reduced.reduce_state`). Called as ``measure(plant, y)`` by
    :func:`aeroctrl.sim.run_closed_loop` (``measure=StateMap(full, rom, gust)``);
    :meth:`Setup.closed_loop` builds it for you.

    The models must be those of the plant's case (same flight speed, density, chord, sample
    time and lattice and beam sizes): the first call checks, and a mismatch is an error (a
    map built at 140 m/s used on a 120 m/s plant would feed the controller a wrong state).

    Parameters
    ----------
    full, rom
        The models (:func:`~aeroctrl.workflows.gla.models.full_order_model`,
        :func:`~aeroctrl.workflows.gla.models.reduced_model`).
    gust
        ``(N,)`` gust ``w/V`` at the reference line per sample, the one the plant flies
        (:func:`aeroctrl.aero.gusts.gust_input`; :attr:`Setup.gust`).
    """

    def __init__(self, full: FullOrder, rom: Reduced, gust: np.ndarray) -> None:
        from ...coupling.coordinates import LinearStateMap

        self.full, self.rom = full, rom
        self.linear = LinearStateMap(full.blocks, full.n_states, full.model.scaling, gust)
        self.gust = self.linear.gust
        self._checked: int | None = None

    def check(self, plant: Any) -> None:
        """Raise a one-line ``ValueError`` if the plant is not the one the models describe.

        Parameters
        ----------
        plant
            A :class:`~aeroctrl.coupling.plant.NonlinearPlant`.
        """
        sc = self.full.model.scaling
        psc = plant.system.case.scaling
        for name, unit, mine, theirs in (("flight speed", "m/s", sc.velocity, psc.velocity),
                                         ("density", "kg/m^3", sc.density, psc.density),
                                         ("reference chord", "m", sc.chord, psc.chord)):
            if abs(mine - theirs) > 1e-9 * abs(mine):
                raise ValueError(f"StateMap: the plant's {name} is {theirs:g} {unit}, the "
                                 f"models' {mine:g} {unit}; build the models (and the map) from "
                                 "the plant's case")
        dt = self.full.model.time_step_seconds
        if abs(plant.dt - dt) > 1e-9 * dt:
            raise ValueError(f"StateMap: the plant's sample time is {plant.dt * 1e3:.6g} ms, "
                             f"the models' {dt * 1e3:.6g} ms; build them from the plant's case")
        b = self.full.blocks
        na = b["aero"][1] + (b["eta_dot"][1] - b["eta"][0])
        got = plant.linear_state(self.linear.layout).size
        if got != na:
            raise ValueError(f"StateMap: the plant has {got} aerodynamic and structural states, "
                             f"the full model {na}: they come from different discretisations "
                             "(panels, wake length, beam elements); build them from one case")

    def full_state(self, plant: Any) -> tuple[np.ndarray, np.ndarray]:
        """``(x, u)``: the plant's full descriptor state and the inputs at this sample.

        Parameters
        ----------
        plant
            The nonlinear plant (its current state and flap history).
        """
        if self._checked != id(plant):
            self.check(plant)
            self._checked = id(plant)
        return self.linear.full_state(plant)

    def __call__(self, plant: Any, y: np.ndarray) -> np.ndarray:
        x, u = self.full_state(plant)
        return self.rom.reduce_state(x, u)

    def reset(self) -> None:
        self.linear.reset()


GustLike = VerticalGust | SampledGust | np.ndarray


def gust_field(case: Case, gust: GustLike | None, x_ref: float | None = None
               ) -> VerticalGust | SampledGust | None:
    """The gust field a run flies: the case's ``[gust]`` (``None``), a field, or a time series.

    Parameters
    ----------
    case
        The case (flight speed, time step, surfaces).
    gust
        ``None``; a :class:`~aeroctrl.aero.gusts.VerticalGust` or
        :class:`~aeroctrl.aero.gusts.SampledGust` (e.g. :func:`turbulence`); or ``(N,)``
        vertical velocity (m/s, positive up) felt at the gust reference line at ``t = k dt``.
    x_ref
        The gust reference line (m); default the most upstream leading edge.
    """
    if gust is None or isinstance(gust, VerticalGust | SampledGust):
        return gust
    x = float(min(sf.origin[0] for sf in case.surfaces)) if x_ref is None else float(x_ref)
    return gust_series(np.asarray(gust, float), case.aero.time_step, case.flight.velocity, x)


def nonlinear_plant(case: Case, settings: GlaSettings | None = None,
                    gust: GustLike | None = None) -> Any:
    """The nonlinear plant of the case (its ``[gust]``, or ``gust`` instead) with the case's
    Newmark damping and outputs :data:`PLANT_OUTPUTS` (deviations from the reference).

    Parameters
    ----------
    case
        The case with its gust.
    settings
        :class:`GlaSettings` (its ``coupling``; default strong).
    gust
        A gust field or a time series (:func:`gust_field`) replacing the case's ``[gust]``.
    """
    from ...aero.gusts import Atmosphere
    from ...coupling import NonlinearPlant, PlantSettings
    from ...coupling.model import build_aeroelastic

    coupling = (settings or GlaSettings()).coupling
    ps = PlantSettings(newmark_damping=case.beam.newmark_damping, outputs=PLANT_OUTPUTS,
                       coupling=coupling)
    field_ = gust_field(case, gust)
    if field_ is None:
        return NonlinearPlant.from_case(case, ps)
    atm = Atmosphere(case.flight.velocity, (field_,))
    return NonlinearPlant(build_aeroelastic(case, atmosphere=atm), ps)


def turbulence(case: Case, duration: float | None = None, kind: str = "von_karman", *,
               sigma: float | None = None, severity: str = "moderate",
               altitude: float | None = None, length_scale: float | None = None,
               seed: int = 0, ramp: float = 20.0) -> SampledGust:
    """Continuous turbulence for a case's wing (:func:`aeroctrl.aero.gusts.turbulence`):
    spanwise uniform, frozen, starting at the gust reference line (the most upstream leading
    edge) at ``t = 0``, sampled every half step of flight.

    Parameters
    ----------
    case
        The case (flight speed, density, time step, surfaces).
    duration
        Simulated time it must cover (s); default :data:`~aeroctrl.workflows.gla.models.DURATION`.
    kind
        ``"von_karman"`` (default) or ``"dryden"``.
    sigma
        Intensity ``sigma_w`` (m/s); default MIL-F-8785C's for ``severity`` at ``altitude``.
    severity
        ``"light"``, ``"moderate"`` (default) or ``"severe"``.
    altitude
        Altitude (m); default the ISA altitude of the case's density (1.02 kg/m^3: 1.87 km).
    length_scale
        Scale length (m); default the standard's (762 m von Karman, 533.4 m Dryden).
    seed
        Random seed.
    ramp
        Fade-in length (m) at the front (default 20 m, 0.14 s at 140 m/s): without it the
        field enters the wing as a sharp-edged gust, which the linear models' gust-lag
        states resolve only to a sample (in weak turbulence the nonlinear and full-order
        linear plants then differ by 4-8 % of the peak strains in the first 0.1 s, against
        0.3-0.9 % with the ramp).
    """
    from ...aero import gusts as g
    from .models import DURATION

    v, dt = case.flight.velocity, case.aero.time_step
    if sigma is None:
        h = g.isa_altitude(case.flight.density) if altitude is None else altitude
        sigma = g.turbulence_intensity(h, severity)
    duration = DURATION if duration is None else float(duration)
    if not (np.isfinite(duration) and duration > 0):
        raise CaseError(f"turbulence: duration = {duration}: must be a finite number of "
                        "seconds > 0 (or None for the gust runs' default)")
    x_ref = float(min(sf.origin[0] for sf in case.surfaces))
    chord = max(2.0 * case.scaling.chord, 1.0)
    return g.turbulence(kind, sigma, v * (duration + 4 * dt) + 10.0 * chord, 0.5 * v * dt,
                        length_scale=length_scale, seed=seed, front=x_ref, ramp=ramp)
