"""The ``[beam]`` table of a case file: keys, validation and the immutable :class:`BeamSpec`.

This module imports nothing from aeroctrl but :mod:`aeroctrl.case.schema` and
:mod:`aeroctrl.errors` (:mod:`aeroctrl.case.load` imports it).  Every value is checked here and
returned in SI units; errors are one :class:`~aeroctrl.errors.CaseError` line naming the dotted
key ``beam.xxx``, the value and what is allowed.

Reference line
--------------
Exactly one of

* ``surface = "<name>"``: the elastic axis of that surface, from the root point
  ``origin + (elastic_axis * chord_root, 0, 0)`` to the tip at ``y = y_root + span`` with
  ``x = x_root + y tan(sweep)``, ``z = z_root + y tan(dihedral)``; the surface twist rotates the
  cross-sections (nose-up positive).  A mirrored surface gives two members sharing the root
  node: the starboard one and its image about the x-z plane through the origin (``beam.mirror``,
  default the surface's ``mirror``).  With a clamped root the two halves are independent
  cantilevers; with ``boundary = "free_flying"`` or ``"free"`` they are joined at the root.
* ``start`` and ``end``: a straight line (m).
* ``points``: a polyline of at least two points (m); if it has exactly as many points as the
  line has nodes they are used as the nodes (initially curved beams).

Material frame B (thesis fig 3.1): ``x_B`` along the reference line from root to tip, ``z_B``
the component of ``beam.normal`` (default z_A) normal to it -- for a surface, the normal of the
chord plane -- then rotated by the twist about the line, ``y_B = z_B x x_B``.  For a starboard
wing ``y_B`` points to the leading edge, as in SHARPy.  ``EI2``/``GA2`` refer to bending about /
shear along ``y_B`` (flapwise for a wing), ``EI3``/``GA3`` to ``z_B`` (edgewise).

Section properties are either one number (constant) or ``[root, tip]`` (linear in arc length).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import CaseError
from .schema import Field, check, convert, parse_table

if TYPE_CHECKING:  # pragma: no cover
    from .sections import SurfaceSpec

_PROP = dict(positive=True, length=(1, 2))

MAX_NODES = 20_000
"""Most nodes of a member after its root node: 10000 three-noded or 20000 two-noded
elements."""

BEAM_FIELDS: dict[str, Field] = {
    "surface": Field("str", None, "follow the elastic axis of this surface (its name)"),
    "start": Field("vector3", None, "root point of a straight reference line (m)"),
    "end": Field("vector3", None, "tip point of a straight reference line (m)"),
    "points": Field("floats", None, "polyline [[x, y, z], ...] root to tip (m); checked by "
                    "parse_beam"),
    "normal": Field("vector3", (0.0, 0.0, 1.0), "direction of z_B for explicit lines (-)"),
    "twist_deg": Field("floats", (0.0,), "twist of the sections about the line, explicit "
                       "lines: one value or equally spaced stations root to tip (deg)"),
    "mirror": Field("bool", None, "also model the image of the surface beam about the x-z "
                    "plane; default: the surface's mirror flag"),
    "elements": Field("int", None, "number of elements per member; for a surface beam the "
                      "default follows the surface's spanwise panels (one node per lattice "
                      "section: spanwise_panels / (nodes_per_element - 1))", positive=True),
    "nodes_per_element": Field("int", 3, "2 (linear) or 3 (quadratic) nodes per element",
                               low=2, high=3),
    "EA": Field("floats", doc="axial stiffness EA (N), value or [root, tip]", **_PROP),
    "GA": Field("floats", None, "shear stiffness in both directions (N), value or [root, tip]",
                **_PROP),
    "GA2": Field("floats", None, "shear stiffness along y_B (N)", **_PROP),
    "GA3": Field("floats", None, "shear stiffness along z_B (N)", **_PROP),
    "GJ": Field("floats", doc="torsional stiffness GJ (N m^2)", **_PROP),
    "EI": Field("floats", None, "bending stiffness about both y_B and z_B (N m^2)", **_PROP),
    "EI2": Field("floats", None, "bending stiffness about y_B, flapwise for a wing (N m^2)",
                 **_PROP),
    "EI3": Field("floats", None, "bending stiffness about z_B, edgewise for a wing (N m^2)",
                 **_PROP),
    "mass_per_length": Field("floats", (0.0,), "mass per unit length (kg/m); 0 for a static-"
                             "only model", nonnegative=True, length=(1, 2)),
    "I1": Field("floats", (0.0,), "sectional inertia about x_B at the reference line, "
                "torsional (kg m)", nonnegative=True, length=(1, 2)),
    "I2": Field("floats", None, "sectional inertia about y_B at the reference line (kg m); "
                "default I1/2", nonnegative=True, length=(1, 2)),
    "I3": Field("floats", None, "sectional inertia about z_B at the reference line (kg m); "
                "default I1/2", nonnegative=True, length=(1, 2)),
    "centre_of_mass": Field("float", None, "mass centroid, fraction of the local chord from "
                            "the leading edge (surface lines)", low=0.0, high=1.0),
    "centre_of_mass_direction": Field("str", "chord_normal", "direction of the centroid "
                                      "offset of beam.centre_of_mass: chord_normal (along -y_B, "
                                      "normal to the reference line in the chord plane) or "
                                      "streamwise (along +x_A, projected on the untwisted "
                                      "section frame)",
                                      choices=("chord_normal", "streamwise")),
    "mass_offset": Field("vector3", None, "mass centroid offset from the reference line in the "
                         "material frame B (m)"),
    "lumped_masses": Field("tables", [], "point masses [[beam.lumped_masses]]"),
    "stiffness_quadrature": Field("str", "reduced", "Gauss points of the elastic terms: reduced "
                                  "(nodes - 1: free of shear locking) or full (nodes: the "
                                  "element of the thesis tables 5.1/5.2 for 3-noded elements)",
                                  choices=("reduced", "full")),
    "boundary": Field("str", "clamped", "clamped root; free (no support, A frame inertial); "
                      "free_flying (root attached to the moving body frame A)",
                      choices=("clamped", "free", "free_flying")),
    "tip_force": Field("vector3", (0.0, 0.0, 0.0), "dead force at each tip, A frame (N)"),
    "tip_moment": Field("vector3", (0.0, 0.0, 0.0), "dead moment at each tip, A frame (N m)"),
    "tip_follower_force": Field("vector3", (0.0, 0.0, 0.0),
                                "follower force at each tip, material frame B (N)"),
    "tip_follower_moment": Field("vector3", (0.0, 0.0, 0.0),
                                 "follower moment at each tip, material frame B (N m)"),
    "load_steps": Field("int", 10, "load steps of the static solution", positive=True),
    "tolerance": Field("float", 1e-5, "static convergence tolerance eps1 of eq 4.16",
                       positive=True),
    "max_iterations": Field("int", 50, "Newton iterations allowed per load step",
                            positive=True),
    "newmark_damping": Field("float", 0.0, "algorithmic damping alpha of the Newmark scheme "
                             "(eq 3.27, theta1 = 1/2 + alpha; 0: trapezoidal rule), used by the "
                             "nonlinear plant and the linear models alike (-)",
                             nonnegative=True, high=0.5),
}

LUMPED_MASS_FIELDS: dict[str, Field] = {
    "mass": Field("float", doc="mass (kg)", nonnegative=True),
    "span_fraction": Field("float", doc="position along the member, fraction of its length "
                           "(snapped to the nearest node)", low=0.0, high=1.0),
    "member": Field("int", 0, "member index (0: the first/starboard line, 1: its image)",
                    nonnegative=True),
    "offset": Field("vector3", (0.0, 0.0, 0.0), "centroid offset from the node, in the frame "
                    "of offset_frame (m)"),
    "offset_frame": Field("str", "material", "frame of the offset: material (B at the node) or "
                          "body (A: e.g. [0.1, 0, 0] is 0.1 m aft on either member)",
                          choices=("material", "body")),
    "inertia": Field("vector3", (0.0, 0.0, 0.0), "principal inertias about the centroid "
                     "along x_B, y_B, z_B (kg m^2)", nonnegative=True),
}


@dataclass(frozen=True)
class LineSpec:
    """One member's reference line.

    Attributes
    ----------
    name
        Member name.
    points
        Polyline root to tip, ((x, y, z), ...) in m (A frame).
    normal
        Hint for z_B (unit not required).
    twist_deg
        Twist stations root to tip (deg), rotation about ``twist_axis_sign * x_B``.
    twist_axis_sign
        +1 or -1 (the image of a starboard surface twists about -x_B so that nose-up stays
        positive).
    mass_offset
        Centroid offset at root and tip in the material frame, ((3,), (3,)) m.
    parent_root
        True when the root is shared with the root node of member 0 (mirror image).
    """

    name: str
    points: tuple[tuple[float, float, float], ...]
    normal: tuple[float, float, float]
    twist_deg: tuple[float, ...]
    twist_axis_sign: float
    mass_offset: tuple[tuple[float, float, float], tuple[float, float, float]]
    parent_root: bool = False


@dataclass(frozen=True)
class LumpedMassSpec:
    """A point mass (kg) at a fraction of a member's length, offset (m) and inertia (kg m^2).

    ``offset_frame`` is ``"material"`` (``offset`` in B at the node) or ``"body"`` (in A).
    """

    member: int
    span_fraction: float
    mass: float
    offset: tuple[float, float, float]
    inertia: tuple[float, float, float]
    offset_frame: str = "material"


@dataclass(frozen=True)
class BeamSpec:
    """A validated ``[beam]`` section in SI units.

    Attributes
    ----------
    lines
        The members' reference lines (1, or 2 for a mirrored surface).
    elements, nodes_per_element
        Discretisation of each member.
    EA, GA2, GA3, GJ, EI2, EI3
        Stiffnesses (root, tip) in N or N m^2.
    mass_per_length
        (root, tip) kg/m.
    I1, I2, I3
        (root, tip) sectional inertias at the reference line about x_B, y_B, z_B (kg m).
    lumped_masses
        Point masses.
    boundary
        ``"clamped"``, ``"free"`` or ``"free_flying"``.
    stiffness_quadrature
        ``"reduced"`` or ``"full"`` Gauss integration of the elastic terms.
    tip_force, tip_moment, tip_follower_force, tip_follower_moment
        Loads at every member tip (N, N m): dead in A, follower in B.
    load_steps, tolerance, max_iterations
        Static solver settings (eq 4.16).
    newmark_damping
        Newmark algorithmic damping ``alpha`` of the dynamic solutions (eq 3.27), shared by the
        nonlinear plant and the linear models of the case.
    source
        File name for messages.
    """

    lines: tuple[LineSpec, ...]
    elements: int
    nodes_per_element: int
    EA: tuple[float, float]
    GA2: tuple[float, float]
    GA3: tuple[float, float]
    GJ: tuple[float, float]
    EI2: tuple[float, float]
    EI3: tuple[float, float]
    mass_per_length: tuple[float, float]
    I1: tuple[float, float]
    I2: tuple[float, float]
    I3: tuple[float, float]
    lumped_masses: tuple[LumpedMassSpec, ...]
    boundary: str
    stiffness_quadrature: str
    tip_force: tuple[float, float, float]
    tip_moment: tuple[float, float, float]
    tip_follower_force: tuple[float, float, float]
    tip_follower_moment: tuple[float, float, float]
    load_steps: int
    tolerance: float
    max_iterations: int
    newmark_damping: float = 0.0
    source: str = "<dict>"

    @property
    def has_mass(self) -> bool:
        """Whether the model has any mass (needed for modes and dynamics)."""
        return max(self.mass_per_length) > 0.0 or any(m.mass > 0 for m in self.lumped_masses)


def _show(values: tuple[float, ...]) -> str:
    return str(values[0]) if len(values) == 1 else str(list(values))


def _pair(values: tuple[float, ...]) -> tuple[float, float]:
    return (values[0], values[0]) if len(values) == 1 else (values[0], values[1])


def _either(b: dict[str, Any], both: str, one: str, two: str, source: str
            ) -> tuple[tuple[float, float], tuple[float, float]]:
    if b[both] is not None:
        for k in (one, two):
            if b[k] is not None:
                raise CaseError(f"{source}: beam.{k} = {_show(b[k])}: give either beam.{both} or "
                                f"beam.{one} and beam.{two}, not both")
        return _pair(b[both]), _pair(b[both])
    for k in (one, two):
        if b[k] is None:
            raise CaseError(f"{source}: missing key beam.{k} (or beam.{both} for both "
                            "directions)")
    return _pair(b[one]), _pair(b[two])


def _streamwise_in_b(root: Sequence[float], tip: Sequence[float]) -> tuple[float, float, float]:
    """Components of x_A in the untwisted material frame of the line root -> tip (z_B ~ z_A)."""
    t = [b - a for a, b in zip(root, tip, strict=True)]
    nt = math.sqrt(sum(x * x for x in t))
    xb = [x / nt for x in t]
    zb = [-xb[2] * xb[0], -xb[2] * xb[1], 1.0 - xb[2] * xb[2]]  # z_A minus its x_B part
    nz = math.sqrt(sum(x * x for x in zb))
    zb = [x / nz for x in zb]
    yb = [zb[1] * xb[2] - zb[2] * xb[1], zb[2] * xb[0] - zb[0] * xb[2],
          zb[0] * xb[1] - zb[1] * xb[0]]
    return (xb[0], yb[0], zb[0])


def _points(raw: Any, source: str) -> tuple[tuple[float, float, float], ...]:
    key = "beam.points"
    if not isinstance(raw, list | tuple) or len(raw) < 2:
        raise CaseError(f"{source}: {key} = {raw!r}: must be a list of at least two [x, y, z] "
                        "points (m)")
    pts = tuple(convert(p, Field("vector3"), f"{key}.{i}", source) for i, p in enumerate(raw))
    for i in range(1, len(pts)):
        d = math.dist(pts[i], pts[i - 1])
        check(d > 0.0, source, f"{key}.{i}", list(pts[i]), "consecutive points must differ")
    return pts


def parse_beam(table: Mapping[str, Any], source: str,
               surfaces: Sequence[SurfaceSpec] = (), panel_keys: Sequence[str] = ()
               ) -> BeamSpec:
    """Validate a ``[beam]`` table and return the :class:`BeamSpec` (SI units).

    Parameters
    ----------
    table
        The parsed TOML table.
    source
        File name used in error messages.
    surfaces
        The case's validated surfaces (for ``beam.surface``).
    panel_keys
        Per surface, the key that set its spanwise panels (``"aero.spanwise_panels"`` or
        ``"surfaces.N.spanwise_panels"``), named when a surface beam's element count, which
        follows them, is too large; default ``surfaces.N.spanwise_panels``.

    Raises
    ------
    CaseError
        One line naming ``beam.<key>``, the value and what is allowed.
    """
    if not isinstance(table, Mapping):
        raise CaseError(f"{source}: beam: must be a table")
    raw_points = table.get("points")
    tbl = {k: v for k, v in table.items() if k != "points"}
    b = parse_table(tbl, BEAM_FIELDS, "beam", source)
    geometry = [k for k in ("surface", "start", "points") if
                (raw_points is not None if k == "points" else b[k] is not None)]
    if len(geometry) != 1:
        raise CaseError(f"{source}: beam: {', '.join('beam.' + g for g in geometry) or 'none'} "
                        "given: exactly one of beam.surface, beam.start/beam.end or beam.points "
                        "must define the reference line")
    if b["start"] is not None and b["end"] is None:
        raise CaseError(f"{source}: missing key beam.end (tip of the line from beam.start)")
    if b["end"] is not None and b["start"] is None:
        raise CaseError(f"{source}: missing key beam.start (root of the line to beam.end)")
    check(b["centre_of_mass"] is None or b["mass_offset"] is None, source, "beam.mass_offset",
          b["mass_offset"], "give either beam.centre_of_mass or beam.mass_offset, not both")
    check(b["centre_of_mass"] is not None or b["centre_of_mass_direction"] == "chord_normal",
          source, "beam.centre_of_mass_direction", b["centre_of_mass_direction"],
          "applies to beam.centre_of_mass only (give it, or drop this key)")
    ga2, ga3 = _either(b, "GA", "GA2", "GA3", source)
    ei2, ei3 = _either(b, "EI", "EI2", "EI3", source)
    i1 = _pair(b["I1"])
    i2 = _pair(b["I2"]) if b["I2"] is not None else (0.5 * i1[0], 0.5 * i1[1])
    i3 = _pair(b["I3"]) if b["I3"] is not None else (0.5 * i1[0], 0.5 * i1[1])
    mpl = _pair(b["mass_per_length"])

    lines: list[LineSpec] = []
    if b["surface"] is not None:
        names = [s.name for s in surfaces]
        if b["surface"] not in names:
            allowed = ", ".join(repr(n) for n in names) or "none defined"
            raise CaseError(f"{source}: beam.surface = {b['surface']!r}: no such surface "
                            f"(surfaces: {allowed})")
        check(b["twist_deg"] == (0.0,), source, "beam.twist_deg", list(b["twist_deg"]),
              "a surface beam takes the twist of its surface (surfaces.twist_deg)")
        index = names.index(b["surface"])
        s = surfaces[index]
        if b["elements"] is None:
            # one beam node per spanwise lattice station (the coupling's rigid sections)
            per = b["nodes_per_element"] - 1
            if s.spanwise_panels % per:
                raise CaseError(
                    f"{source}: beam.elements: omitted, and it cannot follow surface "
                    f"{s.name!r}: its {s.spanwise_panels} spanwise panels are not a multiple of "
                    f"{per} ({b['nodes_per_element']}-noded elements with one node per lattice "
                    "station); give beam.elements, an even spanwise_panels, or "
                    "nodes_per_element = 2")
            b["elements"] = s.spanwise_panels // per
            key = (panel_keys[index] if index < len(panel_keys)
                   else f"surfaces.{index}.spanwise_panels")
            check(b["elements"] <= MAX_NODES // per, source, key, s.spanwise_panels,
                  f"the beam following surface {s.name!r} would have {b['elements']} "
                  f"{per + 1}-noded elements; at most {MAX_NODES // 2} three-noded or "
                  f"{MAX_NODES} two-noded elements per member (or give beam.elements)")
        x0 = s.origin[0] + s.elastic_axis * s.chord[0]
        root = (x0, s.origin[1], s.origin[2])
        tip = (x0 + s.span * math.tan(math.radians(s.sweep_deg)), s.origin[1] + s.span,
               s.origin[2] + s.span * math.tan(math.radians(s.dihedral_deg)))
        streamwise = b["centre_of_mass_direction"] == "streamwise"
        if b["centre_of_mass"] is not None:
            d_root = (b["centre_of_mass"] - s.elastic_axis) * s.chord[0]
            d_tip = (b["centre_of_mass"] - s.elastic_axis) * s.chord[-1]
            # aft along the chord is -y_B on the starboard member, +y_B on its image;
            # streamwise: x_A in the untwisted section frame (x_B, y_B, z_B)
            ax = _streamwise_in_b(root, tip) if streamwise else (0.0, -1.0, 0.0)
            off = (tuple(d_root * a for a in ax), tuple(d_tip * a for a in ax))
        else:
            o = b["mass_offset"] or (0.0, 0.0, 0.0)
            off = (o, o)
        lines.append(LineSpec(s.name, (root, tip), (0.0, 0.0, 1.0), tuple(s.twist_deg), 1.0,
                              off))
        mirror = s.mirror if b["mirror"] is None else b["mirror"]
        if mirror:
            y0 = s.origin[1]
            tip_m = (tip[0], 2.0 * y0 - tip[1], tip[2])
            if b["centre_of_mass"] is not None:
                # the image's y_B is the mirror of -y_B: the chordwise component changes sign
                off_m = tuple((o[0], -o[1], o[2]) for o in off)
            else:
                o = off[0]
                off_m = ((o[0], -o[1], o[2]), (o[0], -o[1], o[2]))
            lines.append(LineSpec(s.name + "_image", (root, tip_m), (0.0, 0.0, 1.0),
                                  tuple(s.twist_deg), -1.0, off_m, parent_root=True))
    else:
        if b["elements"] is None:
            raise CaseError(f"{source}: missing key beam.elements (required unless the beam "
                            "follows a surface, beam.surface)")
        check(b["mirror"] is None or not b["mirror"], source, "beam.mirror", b["mirror"],
              "only a surface beam (beam.surface) can be mirrored")
        check(b["centre_of_mass"] is None, source, "beam.centre_of_mass", b["centre_of_mass"],
              "needs a surface beam (beam.surface); use beam.mass_offset (m) for explicit lines")
        pts = (b["start"], b["end"]) if b["start"] is not None else _points(raw_points, source)
        check(math.dist(pts[0], pts[-1]) > 0 or len(pts) > 2, source, "beam.end", list(pts[-1]),
              "must differ from beam.start")
        o = b["mass_offset"] or (0.0, 0.0, 0.0)
        lines.append(LineSpec("beam", tuple(pts), b["normal"], tuple(b["twist_deg"]), 1.0,
                              (o, o)))
        nrm = math.sqrt(sum(x * x for x in b["normal"]))
        check(nrm > 0, source, "beam.normal", list(b["normal"]), "must be a non-zero vector")

    # eq 3.18 must be positive definite: J - m (|xi|^2 I - xi xi^T) > 0 at root and tip
    for line in lines:
        for r in range(2):
            xi = line.mass_offset[r]
            x2 = sum(x * x for x in xi)
            for k, (jk, key) in enumerate(((i1[r], "I1"), (i2[r], "I2"), (i3[r], "I3"))):
                need = mpl[r] * (x2 - xi[k] ** 2)
                if mpl[r] > 0 and not jk > need:
                    shown = b[key] if b[key] is not None else f"{jk} (default I1/2)"
                    raise CaseError(
                        f"{source}: beam.{key} = {_show(shown) if b[key] is not None else shown}"
                        f": the sectional inertia at the reference line must exceed the "
                        f"centroid-offset term m (|xi|^2 - xi_{k + 1}^2) = {need:.6g} kg m at the "
                        f"{'root' if r == 0 else 'tip'} (eq 3.18 must be positive definite)")
    lumped = []
    for i, lt in enumerate(b["lumped_masses"]):
        where = f"beam.lumped_masses.{i}"
        lm = parse_table(lt, LUMPED_MASS_FIELDS, where, source)
        check(lm["member"] < len(lines), source, f"{where}.member", lm["member"],
              f"must be below the number of members ({len(lines)})")
        lumped.append(LumpedMassSpec(lm["member"], lm["span_fraction"], lm["mass"],
                                     lm["offset"], lm["inertia"], lm["offset_frame"]))
    n_nodes = b["elements"] * (b["nodes_per_element"] - 1) + 1
    check(n_nodes <= MAX_NODES + 1, source, "beam.elements", b["elements"],
          f"at most {MAX_NODES // 2} three-noded or {MAX_NODES} two-noded elements per member")
    return BeamSpec(
        lines=tuple(lines), elements=b["elements"], nodes_per_element=b["nodes_per_element"],
        EA=_pair(b["EA"]), GA2=ga2, GA3=ga3, GJ=_pair(b["GJ"]), EI2=ei2, EI3=ei3,
        mass_per_length=mpl, I1=i1, I2=i2, I3=i3, lumped_masses=tuple(lumped),
        boundary=b["boundary"], stiffness_quadrature=b["stiffness_quadrature"],
        tip_force=b["tip_force"], tip_moment=b["tip_moment"],
        tip_follower_force=b["tip_follower_force"],
        tip_follower_moment=b["tip_follower_moment"], load_steps=b["load_steps"],
        tolerance=b["tolerance"], max_iterations=b["max_iterations"],
        newmark_damping=b["newmark_damping"], source=source,
    )
