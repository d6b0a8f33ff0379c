"""Runs of the nonlinear plant and what it watches along them: the sampled outputs of a run
and the local incidence of the lattice (the attached-flow range).

:func:`run` steps a :class:`~aeroctrl.coupling.plant.NonlinearPlant` and collects its records
into arrays (the body of :meth:`~aeroctrl.coupling.plant.NonlinearPlant.run`);
:func:`local_incidence_deg` is the angle between the relative flow and the chord line of every
spanwise station of a UVLM state (the body of
:meth:`~aeroctrl.coupling.plant.NonlinearPlant.local_incidence_deg`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..aero.uvlm import UVLMState
from . import kernels as K
from .channels import FLIGHT_OUTPUTS, OUTPUTS
from .model import Aeroelastic

if TYPE_CHECKING:  # pragma: no cover
    from .plant import NonlinearPlant


def run(plant: NonlinearPlant, steps: int,
        inputs: np.ndarray | Callable[[float, np.ndarray], Any] | None = None,
        progress: bool = False) -> dict[str, np.ndarray]:
    """Run ``steps`` samples of ``plant`` from its current state (see
    :meth:`aeroctrl.coupling.plant.NonlinearPlant.run` for the arrays returned).

    Parameters
    ----------
    plant
        The plant (advanced in place).
    steps
        Number of samples.
    inputs
        ``(steps, n_inputs)`` flap commands (rad), or ``(t, y) -> u``; default zero.
    progress
        Show a progress bar.
    """
    recs = [plant.state.output]
    ys = [plant.output()]
    us = []
    fsi = []
    it = range(steps)
    if progress:
        from tqdm.auto import tqdm

        it = tqdm(it, desc="nonlinear plant", unit="step", leave=False)
    for n in it:
        if inputs is None:
            u = np.zeros(plant.n_inputs)
        elif callable(inputs):
            u = np.asarray(inputs(plant.time + plant.dt, ys[-1]), float)
        else:
            u = np.asarray(inputs[n], float)
        ys.append(plant.step(u))
        us.append(np.asarray(u, float).reshape(plant.n_inputs))
        recs.append(plant.state.output)
        fsi.append(plant.state.fsi)
    out = {"time": np.array([r.time for r in recs]), "y": np.array(ys),
           "u": np.array(us).reshape(steps, plant.n_inputs),
           "flaps": np.array([r.flaps for r in recs]),
           "root_strains": np.array([r.root_strains for r in recs]),
           "tip_displacement": np.array([r.tip_displacement for r in recs]),
           "aero_force": np.array([r.aero_force for r in recs])}
    for name in OUTPUTS + (FLIGHT_OUTPUTS if recs[0].flight is not None else ()):
        out[name] = np.array([r.value(name) for r in recs])
    out["incidence_deg"] = np.array([r.incidence_deg for r in recs])
    out["fsi_iterations"] = np.array([f.iterations for f in fsi], dtype=int)
    out["fsi_residual"] = np.array([f.residual for f in fsi], dtype=float)
    return out


def local_incidence_deg(system: Aeroelastic, aero: UVLMState, time: float,
                        relative: np.ndarray | None = None) -> np.ndarray:
    """The local incidence (deg) of every spanwise station of every surface of a UVLM state.

    The angle between the relative flow (atmosphere at ``time``, gusts included, minus the
    lattice velocity, averaged along the chord) and the chord line (leading to trailing edge of
    the lattice, flap included), positive nose-up.

    Parameters
    ----------
    system
        The aeroelastic system (lattice and UVLM atmosphere).
    aero
        UVLM state: its lattice ``zeta`` (Kz, 3) (m) and velocities ``zeta_dot`` (m/s), G.
    time
        Time at which the atmosphere is evaluated (s).
    relative
        ``(Kz, 3)`` the relative velocity ``atmosphere(zeta, time) - zeta_dot`` (m/s) if
        already evaluated (:attr:`~aeroctrl.aero.uvlm.UVLMState.relative_velocity` of a state
        just stepped to ``time``): used as it is, the atmosphere not evaluated again.

    Returns
    -------
    np.ndarray
        ``(n_stations,)`` (deg), surfaces in lattice order.
    """
    zeta, zdot = aero.zeta, aero.zeta_dot
    rel = system.uvlm.atmosphere(zeta, time) - zdot if relative is None else relative
    out = []
    f8 = np.float64
    for sf in system.lattice.surfaces:
        sl = slice(sf.vertex_offset, sf.vertex_offset + sf.vertices)
        shape = (sf.m + 1, sf.n + 1, 3)
        g = zeta[sl].reshape(shape)
        if sf.n > 0:  # one compiled pass, numpy's operations (coupling.kernels)
            v, c_hat, up = K.incidence_axes(np.ascontiguousarray(g, dtype=f8),
                                            np.ascontiguousarray(rel[sl].reshape(shape),
                                                                 dtype=f8))
        else:
            v = rel[sl].reshape(shape).mean(axis=0)
            chord = g[-1] - g[0]
            c_hat = chord / np.linalg.norm(chord, axis=1, keepdims=True)
            up = np.cross(c_hat, np.tile([0.0, 1.0, 0.0], (sf.n + 1, 1)))
            up /= np.linalg.norm(up, axis=1, keepdims=True)
        out.append(np.degrees(np.arctan2(np.einsum("ij,ij->i", v, up),
                                         np.einsum("ij,ij->i", v, c_hat))))
    return np.concatenate(out)

