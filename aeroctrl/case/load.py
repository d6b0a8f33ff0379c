"""Case files: reading, overrides and the validated :class:`Case`.

A case is a TOML file (see ``models/README.md``) describing the lifting surfaces, the flight
condition, the aerodynamic discretisation and optionally an atmospheric gust and the beam.
:func:`load_case` validates it (unknown keys included) and returns an immutable :class:`Case`
in SI units. Every problem is reported as one :class:`~aeroctrl.errors.CaseError` line naming
the dotted key, the bad value and what is allowed.

Frames: x downstream (chordwise, leading edge to trailing edge), y spanwise (starboard), z up.
The undeformed geometry is pitched nose-up by ``flight.alpha_deg`` about the y axis through the
origin; the free stream is along +x.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import CaseError
from ..io.files import MAX_DEPTH, _depth, read_toml
from ..scaling import Scaling
from .beam import BeamSpec, parse_beam
from .schema import Field, check, check_name, parse_table
from .sections import (
    AERO_FIELDS,
    FLIGHT_FIELDS,
    GUST_FIELDS,
    GUST_MAX_RATIO,
    AeroSettings,
    Flight,
    GustSpec,
    SurfaceSpec,
    TrimSpec,
    _derive_aero,
    _parse_surface,
    _strips,
    parse_trim,
)

TOP_FIELDS: dict[str, Field] = {
    "name": Field("str", doc="case name"),
    "description": Field("str", "", "free text"),
    "flight": Field("table", None, "flight condition [flight] (required with surfaces)"),
    "aero": Field("table", None, "aerodynamic discretisation [aero] (required with surfaces)"),
    "surfaces": Field("tables", [], "lifting surfaces [[surfaces]]"),
    "gust": Field("table", None, "atmospheric gust [gust]"),
    "beam": Field("table", None, "structural model [beam] (see the beam documentation)"),
    "trim": Field("table", None, "level-flight trim of a free-flying case [trim]"),
}












@dataclass(frozen=True)
class Case:
    """A validated case in SI units.

    Attributes
    ----------
    name, description
        As in the file.
    flight, aero, surfaces, gust
        Validated sections; ``flight`` and ``aero`` are ``None`` for a structural-only case
        (no surfaces), ``gust`` is ``None`` when there is none.
    beam
        The validated ``[beam]`` section (:class:`aeroctrl.case.beam.BeamSpec`), or ``None``.
    source
        File the case was read from, or ``"<dict>"``.
    raw
        The input after overrides, used for hashing artifacts.
    trim
        The ``[trim]`` settings (defaults when absent; used by free-flying cases).
    """

    name: str
    description: str
    flight: Flight | None
    aero: AeroSettings | None
    surfaces: tuple[SurfaceSpec, ...]
    gust: GustSpec | None
    beam: BeamSpec | None
    source: str
    raw: Mapping[str, Any] = field(repr=False, compare=False)
    trim: TrimSpec = field(default_factory=TrimSpec)

    @property
    def scaling(self) -> Scaling:
        """The :class:`~aeroctrl.scaling.Scaling` of this case (c_ref, V, rho)."""
        return Scaling(self.aero.reference_chord, self.flight.velocity, self.flight.density)

    @property
    def panels(self) -> int:
        """Number of surface vortex rings K."""
        return sum(self.aero.chordwise_panels * _strips(s) for s in self.surfaces)

    @property
    def wake_rings(self) -> int:
        """Number of wake vortex rings Kw."""
        return sum(self.aero.wake_panels * _strips(s) for s in self.surfaces)

    @property
    def nyquist_reduced_frequency(self) -> float:
        """Highest reduced frequency the wake resolves, ``pi / (2 dzeta_w)`` (eq 2.43)."""
        wake_ring_length = self.flight.velocity * self.aero.time_step / self.aero.reference_chord
        return math.pi / (2.0 * wake_ring_length)

    def digest(self) -> str:
        """SHA-256 of the canonical case content (after overrides), for artifact keys."""
        text = json.dumps(self.raw, sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode()).hexdigest()






def _check_coincident(surfaces: Sequence[SurfaceSpec], source: str) -> None:
    """Refuse two surfaces with the same geometry: their lattices coincide, which makes the
    aerodynamic influence matrix singular."""
    def shape(s: SurfaceSpec) -> tuple[Any, ...]:
        return (s.origin, s.span, s.chord, s.sweep_deg, s.dihedral_deg, s.twist_deg, s.mirror)

    for j, b in enumerate(surfaces):
        for i, a in enumerate(surfaces[:j]):
            if shape(a) == shape(b):
                raise CaseError(f"{source}: surfaces.{j} ({b.name!r}) coincides with "
                                f"surfaces.{i} ({a.name!r}): the same lattice twice makes the "
                                "aerodynamic influence matrix singular; move or remove one")


def parse_override(text: str) -> tuple[str, Any]:
    """Split ``dotted.key=value`` into the key and the TOML-parsed value.

    The value is parsed as a TOML value (numbers, booleans, quoted strings, arrays); anything
    that does not parse is taken as a bare string, so ``--set aero.wake=free`` works.

    Parameters
    ----------
    text
        One ``--set`` argument, ``dotted.key=value``.

    Raises
    ------
    CaseError
        Without ``=`` or with an empty key.
    """
    if "=" not in text:
        raise CaseError(f"--set {text!r}: expected dotted.key=value, e.g. aero.chordwise_panels=8")
    key, value = (part.strip() for part in text.split("=", 1))
    if not key:
        raise CaseError(f"--set {text!r}: empty key")
    try:
        parsed = tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value
    return key, parsed


def apply_overrides(raw: dict[str, Any], overrides: Mapping[str, Any] | Sequence[str]) -> None:
    """Apply dotted-key overrides in place; list elements are addressed by index.

    Parameters
    ----------
    raw
        The parsed case mapping, modified in place (missing tables are created).
    overrides
        ``{"dotted.key": value}`` or ``["dotted.key=value", ...]`` (:func:`parse_override`).

    Raises
    ------
    CaseError
        For a list index out of range or a key below a non-table value.
    """
    items = overrides.items() if isinstance(overrides, Mapping) else map(parse_override, overrides)
    for key, value in items:
        node: Any = raw
        parts = key.split(".")
        for depth, part in enumerate(parts[:-1]):
            where = ".".join(parts[: depth + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise CaseError(f"override {key}: {where}: no element {part} "
                                    f"(the list has {len(node)})")
                node = node[int(part)]
            elif isinstance(node, dict):
                if part not in node:
                    node[part] = {}
                node = node[part]
            else:
                raise CaseError(f"override {key}: {where} is not a table")
        last = parts[-1]
        if isinstance(node, list):
            if not last.isdigit() or int(last) >= len(node):
                raise CaseError(f"override {key}: no element {last} (the list has {len(node)})")
            node[int(last)] = value
        elif isinstance(node, dict):
            node[last] = value
        else:
            raise CaseError(f"override {key}: parent of {last!r} is not a table")


def _plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays (given in a dict or an override) as the Python
    numbers and lists TOML gives, so that the validation and the case's digest see one form."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    return value


def load_case(
    case: str | Path | Mapping[str, Any],
    overrides: Mapping[str, Any] | Sequence[str] = (),
) -> Case:
    """Read, override and validate a case.

    Parameters
    ----------
    case
        Path of a TOML case file, or the already-parsed mapping.
    overrides
        ``{"aero.chordwise_panels": 8}`` or ``["aero.chordwise_panels=8", ...]``: dotted keys
        (list elements by index, e.g. ``surfaces.0.span``) set before validation.

    Returns
    -------
    Case
        The validated case in SI units.

    Raises
    ------
    CaseError
        One line naming the file, the dotted key, the bad value and the allowed values.
    """
    if isinstance(case, Mapping):
        if _depth(case) > MAX_DEPTH:
            raise CaseError(f"<dict>: nested {_depth(case)} levels deep; a case nests at most "
                            f"{MAX_DEPTH}")
        raw, source = copy.deepcopy(dict(case)), "<dict>"
    else:
        raw, source = read_toml(case), str(case)
    apply_overrides(raw, overrides)
    raw = _plain(raw)
    top = parse_table(raw, TOP_FIELDS, "", source)
    check_name(top["name"], source, "name")
    if not top["surfaces"]:
        if top["beam"] is None:
            raise CaseError(f"{source}: a case needs [[surfaces]] (aerodynamics), [beam] "
                            "(structure) or both; found neither")
        for key in ("flight", "aero", "gust", "trim"):
            check(top[key] is None, source, key, "[...]",
                  "only allowed together with [[surfaces]]")
        return Case(top["name"], top["description"], None, None, (), None,
                    parse_beam(top["beam"], source, ()), source, raw)
    for key in ("flight", "aero"):
        if top[key] is None:
            raise CaseError(f"{source}: missing table [{key}] (required with [[surfaces]])")
    flight = Flight(**parse_table(top["flight"], FLIGHT_FIELDS, "flight", source))
    aero_in = parse_table(top["aero"], AERO_FIELDS, "aero", source)
    surfaces = tuple(
        _parse_surface(t, i, aero_in["spanwise_panels"], aero_in["chordwise_panels"], source)
        for i, t in enumerate(top["surfaces"])
    )
    names = [s.name for s in surfaces]
    dup = {n for n in names if names.count(n) > 1}
    check(not dup, source, "surfaces.name", sorted(dup), "surface names must be unique")
    _check_coincident(surfaces, source)
    aero = _derive_aero(aero_in, surfaces, flight, source)
    gust = None
    if top["gust"] is not None:
        g = parse_table(top["gust"], GUST_FIELDS, "gust", source)
        top_w = GUST_MAX_RATIO * flight.velocity
        check(abs(g["amplitude"]) <= top_w, source, "gust.amplitude", g["amplitude"],
              f"must lie in [-{top_w:.6g}, {top_w:.6g}] m/s: at most {GUST_MAX_RATIO} x "
              f"flight.velocity = {flight.velocity:.6g} m/s (a gust incidence of at most "
              f"{math.degrees(math.atan(GUST_MAX_RATIO)):.1f} deg)")
        if g["length"] is None and g["shape"] != "uniform":
            raise CaseError(f"{source}: missing key gust.length (required for shape = "
                            f"{g['shape']!r})")
        if g["front"] is None:
            g["front"] = min(s.origin[0] for s in surfaces)
        gust = GustSpec(**g)
    return Case(
        name=top["name"],
        description=top["description"],
        flight=flight,
        aero=aero,
        surfaces=surfaces,
        gust=gust,
        beam=None if top["beam"] is None else parse_beam(
            top["beam"], source, surfaces,
            [f"surfaces.{i}.spanwise_panels" if "spanwise_panels" in t
             else "aero.spanwise_panels" for i, t in enumerate(top["surfaces"])]),
        source=source,
        raw=raw,
        trim=parse_trim(top["trim"], surfaces, source),
    )




