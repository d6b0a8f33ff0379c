"""Prescribed lattice kinematics: vertex positions and velocities as functions of time.

Any object with ``rigid: bool`` and ``__call__(t) -> (zeta (Kz, 3), zeta_dot (Kz, 3))`` (m, m/s)
drives the nonlinear UVLM. ``rigid = True`` promises that the lattice only moves as a rigid
body, so that the surface AIC matrix (invariant under rigid motions) is factorised once.

Sign conventions: pitch ``alpha`` positive nose-up (a right-handed rotation about +y, which
moves aft points down); plunge is the vertical displacement ``z`` positive up (Garrick's ``h``
is positive down, so ``z = -h``); flap deflection positive trailing edge down.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..case.sections import ControlSurface
from ..lattice import Lattice, SurfaceSections, cross3


@dataclass(frozen=True)
class Signal:
    """A scalar time history with its rate: ``value(t)`` and ``rate(t)`` (units per s)."""

    value: Callable[[float], float]
    rate: Callable[[float], float]


def constant(value: float) -> Signal:
    """A constant signal (zero rate).

    Parameters
    ----------
    value
        The constant, in the signal's units (rad for angles, m for displacements).
    """
    return Signal(lambda t: value, lambda t: 0.0)


def harmonic(amplitude: float, omega: float, phase: float = 0.0, mean: float = 0.0,
             kind: str = "sin") -> Signal:
    """``mean + amplitude * sin(omega t + phase)`` (or ``cos`` with ``kind="cos"``).

    Parameters
    ----------
    amplitude, mean
        In the signal's units (rad for angles, m for displacements).
    omega
        Angular frequency (rad/s).
    phase
        Phase (rad).
    kind
        ``"sin"`` or ``"cos"``.
    """
    if kind == "sin":
        return Signal(lambda t: mean + amplitude * np.sin(omega * t + phase),
                      lambda t: amplitude * omega * np.cos(omega * t + phase))
    if kind == "cos":
        return Signal(lambda t: mean + amplitude * np.cos(omega * t + phase),
                      lambda t: -amplitude * omega * np.sin(omega * t + phase))
    raise ValueError(f"harmonic kind {kind!r}: allowed values are sin, cos")


def rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of a right-handed rotation about an axis (Rodrigues' formula).

    Parameters
    ----------
    axis
        ``(3,)`` unit rotation axis (not normalised here).
    angle
        Rotation angle (rad), right-handed about ``axis``.

    Returns
    -------
    numpy.ndarray
        ``(3, 3)`` rotation matrix.
    """
    a = np.asarray(axis, dtype=float)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


@dataclass(frozen=True)
class Static:
    """A lattice at rest."""

    lattice: Lattice
    rigid: bool = True

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        v = self.lattice.vertices
        return v, np.zeros_like(v)


@dataclass(frozen=True)
class Prescribed:
    """Arbitrary kinematics from user callables ``positions(t)`` and ``velocities(t)``, each
    returning ``(Kz, 3)`` (m, m/s). Set ``rigid=True`` only for rigid-body motions."""

    positions: Callable[[float], np.ndarray]
    velocities: Callable[[float], np.ndarray]
    rigid: bool = False

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.positions(t), float), np.asarray(self.velocities(t), float)


@dataclass(frozen=True)
class FlapHinge:
    """Hinge geometry of one control surface on the undeformed lattice.

    Attributes
    ----------
    vertices
        ``(P,)`` global indices of the vertices aft of the hinge within the flap's span.
    points
        ``(P, 3)`` hinge-line point of each vertex's column (m).
    axes
        ``(P, 3)`` unit hinge axis at each vertex's column (pointing to starboard).
    """

    vertices: np.ndarray
    points: np.ndarray
    axes: np.ndarray


def flap_hinge(lattice: Lattice, sections: Mapping[str, SurfaceSections], surface: str,
               control: ControlSurface) -> FlapHinge:
    """Vertices that rotate with a control surface and their hinge line.

    Parameters
    ----------
    lattice
        The undeformed lattice.
    sections
        Section geometry of each surface, by surface name (as built with the lattice).
    surface
        Name of the surface carrying the control surface.
    control
        The control surface: hinge chord fraction and spanwise extent in ``|eta|`` on the
        sides its ``ganging`` names (both sides of a mirrored surface unless ``starboard`` or
        ``port``).

    Returns
    -------
    FlapHinge
        Vertices aft of the hinge in the flap's columns, their hinge points and axes (an
        antisymmetric surface's port axes point to port: a positive input moves the starboard
        trailing edge down and the port one up; its root column, shared by the two sides, does
        not rotate).
    """
    grid = lattice.surface(surface)
    sec = sections[surface]
    aft = np.nonzero(sec.chord_fraction > control.hinge + 1e-12)[0]
    eta = np.abs(sec.eta)
    inside = (eta >= control.span_start - 1e-12) & (eta <= control.span_end + 1e-12)
    sign = np.where(sec.eta > 1e-12, control.side_sign(1),
                    np.where(sec.eta < -1e-12, control.side_sign(-1),
                             1.0 if control.ganging != "antisymmetric" else 0.0))
    cols = np.nonzero(inside & (sign != 0.0))[0]
    hinge = sec.point(np.arange(sec.eta.size), control.hinge)
    tangent = np.gradient(hinge, axis=0) if hinge.shape[0] > 1 else np.array([[0.0, 1.0, 0.0]])
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    tangent *= sign[:, None]
    ii, jj = np.meshgrid(aft, cols, indexing="ij")
    return FlapHinge(np.asarray(grid.vertex(ii.ravel(), jj.ravel())), hinge[jj.ravel()],
                     tangent[jj.ravel()])


@dataclass(frozen=True)
class PitchPlungeFlap:
    """Rigid pitch about a pivot line parallel to y, vertical plunge, and flap rotations.

    The flap rotation is applied first (in the undeformed geometry), then the pitch about
    ``pivot`` and the plunge: ``zeta = R(alpha) (F(beta) zeta_0 - p) + p + z e_z``.

    Parameters
    ----------
    lattice
        Undeformed lattice (its vertices are ``zeta_0``).
    pivot
        A point of the pitch axis (m); the axis is parallel to y.
    pitch, plunge
        Signals of ``alpha`` (rad, nose-up) and ``z`` (m, up); ``None`` for none.
    flaps
        ``FlapHinge`` and its deflection signal ``beta`` (rad, trailing edge down), by name.
    """

    lattice: Lattice
    pivot: np.ndarray
    pitch: Signal | None = None
    plunge: Signal | None = None
    flaps: Mapping[str, tuple[FlapHinge, Signal]] = field(default_factory=dict)

    @property
    def rigid(self) -> bool:
        return not self.flaps

    def __call__(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        z0 = self.lattice.vertices
        pos = z0.copy()
        vel = np.zeros_like(z0)
        for hinge, beta in self.flaps.values():
            b, bdot = beta.value(t), beta.rate(t)
            rel = z0[hinge.vertices] - hinge.points
            new = np.empty_like(rel)
            for p in range(rel.shape[0]):  # axes differ per column only on curved hinges
                new[p] = rotation(hinge.axes[p], b) @ rel[p]
            pos[hinge.vertices] = hinge.points + new
            vel[hinge.vertices] = bdot * cross3(hinge.axes, new)
        p = np.asarray(self.pivot, dtype=float)
        if self.pitch is not None:
            a, adot = self.pitch.value(t), self.pitch.rate(t)
            r = rotation(np.array([0.0, 1.0, 0.0]), a)
            rel = pos - p
            pos = rel @ r.T + p
            vel = vel @ r.T + adot * cross3(np.array([0.0, 1.0, 0.0]), pos - p)
        if self.plunge is not None:
            pos[:, 2] += self.plunge.value(t)
            vel[:, 2] += self.plunge.rate(t)
        return pos, vel
