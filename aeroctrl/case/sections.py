"""The flight, aerodynamic, surface, control-surface and gust sections of a case file.

Each section is a table of :class:`~aeroctrl.case.schema.Field` definitions (types, defaults,
bounds, units in the ``doc``) and a frozen dataclass of the validated values in SI units.
Frames: x downstream (chordwise, leading edge to trailing edge), y spanwise (starboard), z up.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..errors import CaseError
from .schema import Field, check, check_name, parse_table

MAX_STATIONS = 1000
"""Most chord or twist stations of a surface (the lattice interpolates between them)."""

FLIGHT_FIELDS: dict[str, Field] = {
    "velocity": Field("float", doc="free-stream speed V (m/s)", positive=True, low=1e-3,
                      high=1e5),
    "density": Field("float", doc="air density rho (kg/m^3)", positive=True, low=1e-9,
                     high=1e5),
    "alpha_deg": Field(
        "float", 0.0, "angle of attack, geometry pitched nose-up about y (deg)", low=-90, high=90
    ),
    "gravity": Field("bool", False, "include gravity on the structure (true/false)"),
    "gravity_acceleration": Field("float", 9.80665, "magnitude of g (m/s^2)", positive=True),
}


AERO_FIELDS: dict[str, Field] = {
    "chordwise_panels": Field("int", doc="chordwise vortex rings per surface M", positive=True),
    "spanwise_panels": Field(
        "int", doc="spanwise vortex rings per surface (per side if mirrored) N", positive=True
    ),
    "wake_chords": Field("float", 10.0, "wake length in reference chords", positive=True),
    "time_step": Field(
        "float", None, "time step (s); default c_ref / (M V): wake rings as long as surface rings",
        positive=True,
    ),
    "chordwise_spacing": Field("str", "uniform", "chordwise panel spacing",
                               choices=("uniform", "cosine")),
    "spanwise_spacing": Field("str", "uniform", "spanwise panel spacing",
                              choices=("uniform", "cosine")),
    "wake": Field("str", "prescribed", "wake geometry model: convected with the atmosphere "
                  "(prescribed) or also with the induced velocity (free, roll-up)",
                  choices=("prescribed", "free")),
    "force_method": Field("str", "joukowski", "force calculation (thesis 2.2)",
                          choices=("joukowski", "katz_plotkin")),
    "reference_chord": Field("float", None, "reference chord c_ref (m); default: root chord of "
                             "the first surface", positive=True),
    "reference_area": Field("float", None, "reference area S (m^2); default: planform area "
                            "projected on the x-y plane", positive=True),
    "moment_reference": Field("vector3", (0.0, 0.0, 0.0), "point about which CM is taken (m)"),
    "vortex_cutoff": Field("float", 1e-6, "Biot-Savart cut-off radius as a fraction of c_ref",
                           positive=True, high=0.5),
    "free_wake_core": Field("float", 0.02, "vortex core radius of the velocities that convect "
                            "a free wake, as a fraction of c_ref", nonnegative=True, high=1.0),
    "wake_far_field_tolerance": Field("float", None, "treecode tolerance of the wake's induced "
                                      "velocities (relative; absent: exact Biot-Savart sums)",
                                      positive=True, high=0.1),
}


SURFACE_FIELDS: dict[str, Field] = {
    "name": Field("str", doc="surface name"),
    "span": Field("float", doc="spanwise extent root to tip, projected on y (m)", positive=True,
                  low=1e-6, high=1e6),
    "chord": Field("floats", doc="streamwise chord (m): one value, or values at equally spaced "
                   "stations root to tip, linear between them", positive=True, low=1e-6,
                   high=1e6),
    "origin": Field("vector3", (0.0, 0.0, 0.0), "root leading-edge point (m)"),
    "sweep_deg": Field("float", 0.0, "sweep of the elastic axis, positive aft (deg)",
                       low=-80, high=80),
    "dihedral_deg": Field("float", 0.0, "dihedral of the elastic axis, positive up (deg)",
                          low=-80, high=80),
    "twist_deg": Field("floats", (0.0,), "twist about the elastic axis, nose-up positive "
                       "(deg): one value or equally spaced stations root to tip"),
    "elastic_axis": Field("float", 0.25, "elastic axis, fraction of chord from the leading edge",
                          low=0.0, high=1.0),
    "mirror": Field("bool", False, "reflect about the x-z plane through the origin: the lattice "
                    "spans -span..span (true/false)"),
    "spanwise_panels": Field("int", None, "spanwise rings of this surface (per side if "
                             "mirrored); default aero.spanwise_panels", positive=True),
    "control_surfaces": Field("tables", [], "trailing-edge control surfaces ([[...]])"),
}


GANGING = ("symmetric", "antisymmetric", "starboard", "port")
"""Allowed ``ganging`` of a control surface (a surface without mirror has its starboard side
only: ``symmetric`` or ``starboard``)."""

_SIDES = {"symmetric": (1, -1), "antisymmetric": (1, -1), "starboard": (1,), "port": (-1,)}


CONTROL_SURFACE_FIELDS: dict[str, Field] = {
    "name": Field("str", doc="control surface name (the input's name)"),
    "hinge": Field("float", doc="hinge line, fraction of chord from the leading edge",
                   low=0.0, high=1.0),
    "span_start": Field("float", doc="inboard edge, fraction of span", low=0.0, high=1.0),
    "span_end": Field("float", doc="outboard edge, fraction of span", low=0.0, high=1.0),
    "ganging": Field("str", "symmetric", "how the sides of a mirrored surface share the one "
                     "input: both trailing edges down (symmetric, an elevator), starboard down "
                     "and port up (antisymmetric, an aileron), or one side only",
                     choices=GANGING),
}


TRIM_FIELDS: dict[str, Field] = {
    "elevator": Field("strs", None, "control surfaces deflected together as the elevator of "
                      "the level-flight trim (names; symmetric ganging); default: every "
                      "symmetric control surface"),
    "thrust": Field("bool", True, "solve for a thrust (positive forward, along -x_A) at the "
                    "A origin that balances the drag (false: drag ignored; only the vertical "
                    "force and the pitching moment are balanced)"),
    "tolerance": Field("float", 1e-8, "trim convergence: resultant force over the weight and "
                       "moment over weight x reference chord", positive=True, high=1e-2),
    "max_iterations": Field("int", 20, "Newton iterations of the trim", positive=True,
                            high=1000),
}


GUST_MAX_RATIO = 1.0
"""Largest ``|gust.amplitude| / flight.velocity``: a gust no faster than the flight (an incidence
change ``atan(w / V)`` of at most 45 deg). Gusts well below it are already beyond attached
flow, where the UVLM and the linear models' small-disturbance input ``w / V`` lose their
meaning, but the thesis flies one such stress case (the extended Goland wing, 17.07 m/s at
28 m/s: 0.61, 31 deg, section 6.3.4), so the bound refuses only the nonsensical; the Goland
design gust is 17.07 m/s at 140 m/s (0.12, 7 deg)."""


GUST_FIELDS: dict[str, Field] = {
    "shape": Field("str", doc="vertical gust profile",
                   choices=("uniform", "one_minus_cos", "sinusoidal")),
    "amplitude": Field("float", doc="peak vertical velocity, positive up (m/s); |amplitude| "
                       f"<= {GUST_MAX_RATIO} flight.velocity (a gust incidence atan(w/V) of at "
                       f"most {math.degrees(math.atan(GUST_MAX_RATIO)):.1f} deg)"),
    "length": Field("float", None, "gust length (1-cos) or wavelength (sinusoidal) (m); "
                    "required unless shape = 'uniform'", positive=True),
    "front": Field("float", None, "x of the gust front at t = 0 (m); default: the most "
                   "upstream leading edge"),
}


@dataclass(frozen=True)
class Flight:
    """Flight condition (SI units); see :data:`FLIGHT_FIELDS`."""

    velocity: float
    density: float
    alpha_deg: float = 0.0
    gravity: bool = False
    gravity_acceleration: float = 9.80665

    @property
    def dynamic_pressure(self) -> float:
        """``0.5 rho V^2`` (Pa)."""
        return 0.5 * self.density * self.velocity**2


@dataclass(frozen=True)
class AeroSettings:
    """Aerodynamic discretisation; see :data:`AERO_FIELDS`. Derived values are filled in."""

    chordwise_panels: int
    spanwise_panels: int
    wake_chords: float
    time_step: float
    wake_panels: int
    chordwise_spacing: str
    spanwise_spacing: str
    wake: str
    force_method: str
    reference_chord: float
    reference_area: float
    moment_reference: tuple[float, float, float]
    vortex_cutoff: float
    free_wake_core: float
    wake_far_field_tolerance: float | None = None


@dataclass(frozen=True)
class ControlSurface:
    """A trailing-edge control surface; deflection positive trailing edge down (on the
    starboard side for ``ganging = "antisymmetric"``, whose port side deflects the other way)."""

    name: str
    hinge: float
    span_start: float
    span_end: float
    ganging: str = "symmetric"

    @property
    def sides(self) -> tuple[int, ...]:
        """Sides the surface deflects: ``+1`` starboard (eta > 0), ``-1`` port (eta < 0)."""
        return _SIDES[self.ganging]

    def side_sign(self, side: int) -> float:
        """Deflection per unit input on a side: 1, -1 (the port side of an antisymmetric
        surface) or 0 (a side it does not cover).

        Parameters
        ----------
        side
            ``+1`` starboard (eta > 0) or ``-1`` port (eta < 0).
        """
        if side not in self.sides:
            return 0.0
        return -1.0 if (self.ganging == "antisymmetric" and side < 0) else 1.0


@dataclass(frozen=True)
class SurfaceSpec:
    """One lifting surface as given in the case file (SI units, angles in degrees)."""

    name: str
    span: float
    chord: tuple[float, ...]
    origin: tuple[float, float, float]
    sweep_deg: float
    dihedral_deg: float
    twist_deg: tuple[float, ...]
    elastic_axis: float
    mirror: bool
    spanwise_panels: int
    control_surfaces: tuple[ControlSurface, ...] = ()

    def chord_at(self, eta: float) -> float:
        """Chord (m) at a spanwise station (piecewise linear between the given stations).

        Parameters
        ----------
        eta
            Spanwise fraction in [0, 1], root to tip.
        """
        return _piecewise(self.chord, eta)

    def twist_at(self, eta: float) -> float:
        """Twist (deg, nose-up positive) at a spanwise station (piecewise linear).

        Parameters
        ----------
        eta
            Spanwise fraction in [0, 1], root to tip.
        """
        return _piecewise(self.twist_deg, eta)

    @property
    def planform_area(self) -> float:
        """Area projected on the x-y plane (m^2), both sides if mirrored (exact for the
        piecewise-linear chord: the trapezoidal rule over its stations)."""
        c = self.chord
        if len(c) == 1:
            area = c[0]
        else:
            area = (sum(c) - 0.5 * (c[0] + c[-1])) / (len(c) - 1)
        return area * self.span * (2.0 if self.mirror else 1.0)


@dataclass(frozen=True)
class TrimSpec:
    """Level-flight trim settings of a free-flying case; see :data:`TRIM_FIELDS`."""

    elevator: tuple[str, ...] | None = None
    thrust: bool = True
    tolerance: float = 1e-8
    max_iterations: int = 20


def parse_trim(table: Mapping[str, Any] | None, surfaces: Sequence[SurfaceSpec],
               source: str) -> TrimSpec:
    """Validate a ``[trim]`` table (``None``: the defaults).

    Parameters
    ----------
    table
        The table as read, or ``None``.
    surfaces
        The validated surfaces (the elevator names must be symmetric control surfaces).
    source
        Case file name for messages.
    """
    t = parse_table({} if table is None else table, TRIM_FIELDS, "trim", source)
    if t["elevator"] is not None:
        sym = [c.name for s in surfaces for c in s.control_surfaces if c.ganging == "symmetric"]
        names = list(t["elevator"])
        check(len(names) > 0, source, "trim.elevator", names, "name at least one control "
              "surface")
        for n in names:
            check(n in sym, source, "trim.elevator", n, "allowed values are the symmetric "
                  f"control surfaces: {', '.join(sym) if sym else '(none)'}")
        t["elevator"] = tuple(names)
    return TrimSpec(**t)


@dataclass(frozen=True)
class GustSpec:
    """A vertical atmospheric gust convected with the free stream."""

    shape: str
    amplitude: float
    length: float | None
    front: float


def _strips(s: SurfaceSpec) -> int:
    return s.spanwise_panels * (2 if s.mirror else 1)


def _piecewise(values: Sequence[float], eta: float) -> float:
    if len(values) == 1:
        return values[0]
    x = min(max(eta, 0.0), 1.0) * (len(values) - 1)
    i = min(int(x), len(values) - 2)
    return values[i] + (x - i) * (values[i + 1] - values[i])


def _parse_surface(
    table: Mapping[str, Any], index: int, default_n: int, m: int, source: str
) -> SurfaceSpec:
    where = f"surfaces.{index}"
    s = parse_table(table, SURFACE_FIELDS, where, source)
    check_name(s["name"], source, f"{where}.name")
    for key in ("chord", "twist_deg"):
        check(len(s[key]) <= MAX_STATIONS, source, f"{where}.{key}", list(s[key]),
              f"at most {MAX_STATIONS} stations")
    if s["spanwise_panels"] is None:
        s["spanwise_panels"] = default_n
    controls = []
    for j, ct in enumerate(s["control_surfaces"]):
        cw = f"{where}.control_surfaces.{j}"
        c = parse_table(ct, CONTROL_SURFACE_FIELDS, cw, source)
        check_name(c["name"], source, f"{cw}.name")
        check(0.0 < c["hinge"] < 1.0, source, f"{cw}.hinge", c["hinge"],
              "must lie strictly between 0 (leading edge) and 1 (trailing edge)")
        check(c["span_start"] < c["span_end"], source, f"{cw}.span_end", c["span_end"],
              f"must exceed span_start = {c['span_start']}")
        check(s["mirror"] or c["ganging"] in ("symmetric", "starboard"), source,
              f"{cw}.ganging", c["ganging"], f"{where} is not mirrored (one starboard side): "
              "allowed values are symmetric, starboard")
        controls.append(ControlSurface(**c))
    for a, b in ((a, b) for a in controls for b in controls if a is not b):
        if (a.span_start < b.span_end and b.span_start < a.span_end
                and set(a.sides) & set(b.sides)):
            raise CaseError(f"{source}: {where}.control_surfaces: {a.name!r} and {b.name!r} "
                            "overlap in span; control surfaces of a surface must not overlap")
    cnames = [c.name for c in controls]
    check(len(set(cnames)) == len(cnames), source, f"{where}.control_surfaces.name", cnames,
          "control surface names must be unique")
    # Every hinge and span edge becomes a lattice line; each part needs at least one panel.
    chord_breaks = {c.hinge for c in controls}
    check(m >= len(chord_breaks) + 1, source, "aero.chordwise_panels", m,
          f"must be at least {len(chord_breaks) + 1} to place the hinge lines of {where}")
    span_breaks = {c.span_start for c in controls} | {c.span_end for c in controls}
    span_breaks -= {0.0, 1.0}
    check(s["spanwise_panels"] >= len(span_breaks) + 1, source, f"{where}.spanwise_panels",
          s["spanwise_panels"],
          f"must be at least {len(span_breaks) + 1} to place the control-surface edges")
    s["control_surfaces"] = tuple(controls)
    return SurfaceSpec(**s)


def _derive_aero(a: dict[str, Any], surfaces: Sequence[SurfaceSpec], flight: Flight,
                 source: str) -> AeroSettings:
    c_ref = a["reference_chord"] or surfaces[0].chord[0]
    s_ref = a["reference_area"] or sum(s.planform_area for s in surfaces)
    dt = a["time_step"] or c_ref / (a["chordwise_panels"] * flight.velocity)
    wake_panels = max(1, round(a["wake_chords"] * c_ref / (flight.velocity * dt)))
    check(wake_panels <= 100_000, source, "aero.wake_chords", a["wake_chords"],
          f"gives {wake_panels} wake rows; at most 100000 are allowed (raise aero.time_step)")
    return AeroSettings(
        chordwise_panels=a["chordwise_panels"],
        spanwise_panels=a["spanwise_panels"],
        wake_chords=a["wake_chords"],
        time_step=dt,
        wake_panels=wake_panels,
        chordwise_spacing=a["chordwise_spacing"],
        spanwise_spacing=a["spanwise_spacing"],
        wake=a["wake"],
        force_method=a["force_method"],
        reference_chord=c_ref,
        reference_area=s_ref,
        moment_reference=a["moment_reference"],
        vortex_cutoff=a["vortex_cutoff"],
        free_wake_core=a["free_wake_core"],
        wake_far_field_tolerance=a["wake_far_field_tolerance"],
    )
