"""Discrete design gusts (thesis section 6.3.1, eq 6.11).

The '1 - cos' gust of eq 6.11, ``U_g = U_design/2 (1 - cos(2 pi d / L_g))`` for ``0 <= d <= L_g``
with ``d`` the distance into the gust, is a frozen vertical gust convected with the free stream
(:class:`aeroctrl.aero.gusts.VerticalGust`, shape ``"one_minus_cos"``, amplitude ``U_design``):
the wing meets it as it travels downstream, so each section feels it with its own delay.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..aero.gusts import VerticalGust
from ..lattice import Lattice


def one_minus_cos(u_design: float, length: float, *, lattice: Lattice | None = None,
                  front: float | None = None, delay: float = 0.0,
                  speed: float | None = None) -> VerticalGust:
    """The '1 - cos' design gust of eq 6.11.

    Parameters
    ----------
    u_design
        Design gust velocity ``U_design`` (m/s), the peak vertical velocity, positive up
        (17.07 m/s in thesis section 6.3).
    length
        Gust length ``L_g`` (m).
    lattice
        The undeformed lattice: by default the gust front starts at its most upstream point,
        so the gust enters the wing at ``t = 0``.
    front
        x of the gust front at ``t = 0`` (m); overrides ``lattice``.
    delay
        Time (s) before the front reaches the leading edge (moves the front upstream by
        ``speed * delay``; needs ``speed``).
    speed
        Free-stream speed (m/s), for ``delay``.

    Returns
    -------
    VerticalGust
    """
    if not length > 0:
        raise ValueError(f"gust length = {length}: must be positive (m)")
    x0 = front if front is not None else (float(lattice.vertices[:, 0].min())
                                          if lattice is not None else 0.0)
    if delay:
        if speed is None:
            raise ValueError("one_minus_cos: a delay needs the free-stream speed")
        x0 -= speed * delay
    return VerticalGust("one_minus_cos", float(u_design), float(length), float(x0))


def design_gusts(u_design: float, lengths: Sequence[float], **kwargs: object
                 ) -> tuple[VerticalGust, ...]:
    """A family of '1 - cos' gusts of the same design velocity (e.g. lengths 10-80 m of
    thesis fig 6.6); keyword arguments as :func:`one_minus_cos`."""
    return tuple(one_minus_cos(u_design, float(length), **kwargs) for length in lengths)


def gust_duration(length: float, speed: float) -> float:
    """Time (s) the gust takes to pass a point: ``L_g / V``."""
    return float(length) / float(speed)

