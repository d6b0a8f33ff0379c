"""Static aeroelastic equilibrium (thesis section 4.2.1, fig 4.2, eq 4.16).

The steady UVLM on the deformed geometry and the nonlinear static beam are iterated until the
coupled residual settles, with the aerodynamic loads (the dynamic pressure), gravity and the
case's tip loads raised in ``load_steps`` equal increments (the thesis uses 25 for the HALE wing).
One iteration at load factor ``lambda``:

1. lattice of the current beam configuration (:meth:`Interface.lattice_kinematics`);
2. steady UVLM with a planar wake trailing downstream (+x_G) from the deformed trailing edge,
   ``aero.wake_chords`` long (a very long finite wake approximating horseshoe vortices; one
   stretched wake row is used since the steady wake's interior segments carry no net
   circulation -- the result equals that of the case's full wake to round-off);
3. vertex forces ``lambda f`` to follower nodal loads (eqs 4.14-4.15);
4. static beam solve (Newton from the current configuration) under those loads plus ``lambda``
   times gravity and the tip loads.

Convergence (eq 4.16) after each iteration ``k``::

    max(||r_k||_inf / F_ref, ||eta_k - eta_(k-1)||_inf) < eps_1,

where ``r_k = Q_stif - Q_ext`` is the coupled static residual at the new configuration with the
aerodynamic loads of its own geometry (the change of ``Q_stif - Q_ext`` between iterations, the
beam having balanced the previous loads exactly), ``F_ref = max(1 N, ||Q_ext||_inf)`` as in
:func:`aeroctrl.beam.solve_static` (a residual below the round-off level of the elastic forces,
``1e3 eps max|S|``, counts as zero there and here), and ``Delta eta`` the change of the nodal
positions (m) and CRVs (rad).  ``eps_1`` defaults to ``beam.tolerance``.  A load step that does
not converge in ``max_iterations`` raises :class:`~aeroctrl.errors.ConvergenceError` with the
measure history.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from ..aero.gusts import Atmosphere
from ..aero.uvlm import UVLM, UVLMState
from ..beam.assembly import state_residual
from ..beam.model import BeamState, Loads
from ..beam.rotations import crv2rot, quat2rot, rot2crv
from ..beam.static import solve_static
from ..beam.strains import root_loads
from ..errors import ConvergenceError
from .model import Aeroelastic
from .threads import limited_threads


@dataclass(frozen=True)
class StaticSolution:
    """A static aeroelastic equilibrium.

    Attributes
    ----------
    beam
        Equilibrium beam state (zero rates; attitude = the reference ``C_GA``).
    zeta
        (Kz, 3) deformed lattice (m, G).
    forces
        (Kz, 3) aerodynamic vertex forces at the equilibrium (N, G), steady UVLM.
    circulation
        (K,) ring circulation of the steady solution (m^2/s).
    loads
        Beam loads at the equilibrium: aerodynamic follower loads plus the case's tip loads
        (and any ``extra_loads``).
    flaps
        (nf,) flap deflections of the equilibrium (rad).
    gravity
        Whether gravity was included.
    iterations
        Coupled iterations per load step.
    history
        eq 4.16 measure per iteration, all load steps in order.
    """

    beam: BeamState
    zeta: np.ndarray
    forces: np.ndarray
    circulation: np.ndarray
    loads: Loads
    flaps: np.ndarray
    gravity: bool
    iterations: tuple[int, ...]
    history: tuple[float, ...]

    def reference_aero(self, system: Aeroelastic, t: float = 0.0) -> UVLMState:
        """The steady UVLM state on the equilibrium geometry with the system's own wake
        (``system.uvlm``, ``Mw`` rows): the fixed point of the plant's time stepping and the
        reference of linearised UVLM models.

        Parameters
        ----------
        system
            The coupled system this equilibrium was solved for.
        t
            Time at which the atmosphere is evaluated (s).
        """
        return system.uvlm.steady(self.zeta, np.zeros_like(self.zeta), t=t)


def _static_uvlm(system: Aeroelastic) -> tuple[UVLM, float]:
    """A one-row steady UVLM of the system and the far-field length in reference chords."""
    uv = system.uvlm
    s = uv.settings
    atm = uv.atmosphere
    speed = atm.speed if isinstance(atm, Atmosphere) else float(
        np.linalg.norm(atm(np.zeros((1, 3)), 0.0)[0]))
    steady_atm = (Atmosphere(atm.speed, tuple(g for g in atm.gusts if g.shape == "uniform"))
                  if isinstance(atm, Atmosphere) else atm)
    c = system.case.aero.reference_chord
    far = s.wake_rows * speed * s.time_step / c
    return UVLM(system.lattice, replace(s, wake_rows=1, free_wake=False), steady_atm), far


def _dofs(model, state: BeamState) -> np.ndarray:
    return model.dof_vector(np.hstack([state.positions, state.crv]))[:model.n_dof]


def solve_static_aeroelastic(
    system: Aeroelastic,
    *,
    load_steps: int | None = None,
    tolerance: float | None = None,
    max_iterations: int = 100,
    gravity: bool | None = None,
    flaps: Sequence[float] | np.ndarray | None = None,
    relaxation: float = 1.0,
    progress: bool = False,
    threads: int | None = 1,
    attitude: Sequence[float] | np.ndarray | None = None,
    extra_loads: Loads | None = None,
    initial: BeamState | None = None,
    hold_body: bool = False,
) -> StaticSolution:
    """Static aeroelastic equilibrium of a clamped structure (fig 4.2).

    A free-flying structure has no static equilibrium unless trimmed
    (:func:`aeroctrl.coupling.trim.solve_trim`); ``hold_body=True`` solves its flexible
    equilibrium with the A frame held at ``attitude`` (the body node fixed in A, its reaction
    being the resultant that a trim drives to zero).

    Parameters
    ----------
    system
        From :func:`aeroctrl.coupling.model.build_aeroelastic`.
    load_steps
        Equal increments of the loads; default ``beam.load_steps``.
    tolerance
        ``eps_1`` of eq 4.16; default ``beam.tolerance``.
    max_iterations
        Coupled iterations allowed per load step.
    gravity
        Include gravity; default: as the system's beam was built (``flight.gravity``).
    flaps
        (nf,) flap deflections (rad, trailing edge down); default zero.
    relaxation
        Under-relaxation of the aerodynamic loads between iterations, in (0, 1].
    progress
        Show a progress bar over the load steps.
    threads
        Numba and BLAS threads inside the solve (see :mod:`aeroctrl.coupling.threads`);
        ``None`` leaves them as they are.
    attitude
        (4,) quaternion of ``C_GA`` (the A frame's attitude, which sets the incidence and the
        direction of gravity); default the system's (``flight.alpha_deg``).
    extra_loads
        Further beam loads (e.g. a thrust on the body node), stepped with the others; default
        none.
    initial
        Starting configuration (its deformation; attitude from ``attitude``); default
        undeformed.  With ``load_steps=1`` a warm start from a nearby equilibrium.
    hold_body
        Required for a free-flying structure (see above); ignored for a clamped one.

    Returns
    -------
    StaticSolution

    Raises
    ------
    ConvergenceError
        Naming the load step and iteration, with the eq 4.16 history of the failed step (also
        when the beam solve inside fails).
    """
    with limited_threads(threads):
        return _solve(system, load_steps, tolerance, max_iterations, gravity, flaps, relaxation,
                      progress, attitude, extra_loads, initial, hold_body)


def _solve(system: Aeroelastic, load_steps: int | None, tolerance: float | None,
           max_iterations: int, gravity: bool | None, flaps: Sequence[float] | np.ndarray | None,
           relaxation: float, progress: bool, attitude: Sequence[float] | np.ndarray | None,
           extra_loads: Loads | None, initial: BeamState | None,
           hold_body: bool) -> StaticSolution:
    model0 = system.model
    if model0.free_flying and not hold_body:
        raise ValueError("solve_static_aeroelastic: a free-flying structure has no static "
                         "equilibrium without trim; use aeroctrl.coupling.trim.solve_trim, or "
                         "hold_body=True for the flexible equilibrium with the A frame held")
    if not 0.0 < relaxation <= 1.0:
        raise ValueError(f"relaxation = {relaxation}: must lie in (0, 1]")
    iface = system.interface
    n_steps = model0.load_steps if load_steps is None else int(load_steps)
    tol = model0.tolerance if tolerance is None else float(tolerance)
    g_full = np.array(model0.gravity) if gravity is None or gravity else np.zeros(3)
    use_g = bool(np.any(g_full != 0.0))
    b = np.zeros(iface.n_flaps) if flaps is None else np.asarray(flaps, float)
    uv, far = _static_uvlm(system)
    chord = system.case.aero.reference_chord
    state = system.undeformed() if initial is None else initial
    if attitude is not None:
        state = state.replace(quaternion=np.asarray(attitude, float).reshape(4))
    extra = Loads.zeros(model0.n_nodes) if extra_loads is None else extra_loads
    zeta, _ = iface.lattice_kinematics(state, b)
    aero = uv.steady(zeta, far_field_chords=far, chord=chord)
    f = aero.loads.vertex_forces
    # round-off level of the elastic forces, as in aeroctrl.beam.static: a residual below it
    # cannot be resolved (e.g. 2e-4 N for EA = 1e9 N) and counts as zero
    floor = 1e3 * np.finfo(float).eps * float(np.abs(model0.stiffness).max(initial=0.0))
    history: list[float] = []
    iterations: list[int] = []
    steps = range(1, n_steps + 1)
    if progress:
        from tqdm.auto import tqdm

        steps = tqdm(steps, desc="static aeroelastic", unit="load step", leave=False)
    for step in steps:
        lam = step / n_steps
        model = replace(model0, gravity=lam * g_full)
        tip = model0.loads.scaled(lam) + extra.scaled(lam)
        f_used = f
        step_hist: list[float] = []
        eta = _dofs(model, state)
        for it in range(1, max_iterations + 1):
            loads = iface.nodal_loads(state, lam * f_used, b) + tip
            try:
                new = solve_static(model, loads, initial=state, load_steps=1,
                                   tolerance=0.1 * tol, gravity=use_g)
            except ConvergenceError as exc:
                raise ConvergenceError(
                    f"static aeroelastic solve: load step {step}/{n_steps} (load factor "
                    f"{lam:.4g}), iteration {it}: the beam did not converge ({exc})",
                    step_hist) from None
            zeta, _ = iface.lattice_kinematics(new, b)
            aero = uv.steady(zeta, far_field_chords=far, chord=chord)
            f = aero.loads.vertex_forces
            f_next = f_used + relaxation * (f - f_used)
            loads_new = iface.nodal_loads(new, lam * f, b) + tip
            r = state_residual(model, new, loads_new, gravity=use_g)[:model.n_dof]
            q_ext = np.abs(iface.generalised_forces(new, lam * f, b)).max(initial=0.0)
            eta_new = _dofs(model, new)
            r_inf = float(np.abs(r).max(initial=0.0))
            crit = max(r_inf / max(1.0, q_ext) if r_inf > floor else 0.0,
                       float(np.abs(eta_new - eta).max(initial=0.0)))
            step_hist.append(crit)
            state, eta, f_used = new, eta_new, f_next
            if not np.isfinite(crit):
                break
            if crit < tol:
                break
        history.extend(step_hist)
        iterations.append(it)
        if not step_hist[-1] < tol:
            hist = ", ".join(f"{h:.3e}" for h in step_hist)
            raise ConvergenceError(
                f"static aeroelastic solve did not converge: load step {step}/{n_steps} (load "
                f"factor {lam:.4g}) after {it} iterations: eq 4.16 measure {step_hist[-1]:.3e} "
                f">= tolerance {tol:.1e} (history: {hist}); try more load steps, relaxation "
                "< 1, or check for static divergence", step_hist)
    loads = iface.nodal_loads(state, f, b) + model0.loads + extra
    return StaticSolution(beam=state, zeta=zeta, forces=f, circulation=aero.gamma, loads=loads,
                          flaps=b, gravity=use_g, iterations=tuple(iterations),
                          history=tuple(history))


# --- results --------------------------------------------------------------------------------
def spanwise_deflection(system: Aeroelastic, state: BeamState, member: int = 0
                        ) -> dict[str, np.ndarray]:
    """Deflection and twist along a member of the beam.

    Parameters
    ----------
    system
        The coupled system (its undeformed beam and reference attitude).
    state
        Deformed beam state.
    member
        Member index (0: the starboard line).

    Returns
    -------
    dict
        ``span`` (n,) undeformed spanwise ordinate y_G of the nodes (m); ``displacement``
        (n, 3) nodal displacement in G (m); ``twist_deg`` (n,): the component along the
        undeformed reference line of the rotation vector that takes each section from its
        undeformed to its deformed orientation (deg; nose-up positive on the starboard member)
        -- the "twist (Rodrigues parameters)" of thesis fig 5.8.
    """
    m = system.model
    nodes = m.member_nodes[member]
    c_ga = quat2rot(np.ascontiguousarray(state.quaternion))
    c_ga0 = system.rotation
    p0 = m.positions[nodes] @ c_ga0.T
    p = np.asarray(state.origin) + np.asarray(state.positions)[nodes] @ c_ga.T
    twist = np.empty(nodes.size)
    for i, n in enumerate(nodes):
        c0 = crv2rot(np.ascontiguousarray(m.crv[n]))
        c1 = crv2rot(np.ascontiguousarray(state.crv[n]))
        rel = rot2crv(np.ascontiguousarray(c0.T @ c1))  # in the undeformed node frame
        twist[i] = np.degrees(rel[0])
    return {"span": p0[:, 1] - p0[0, 1], "displacement": p - p0, "twist_deg": twist}


def summary(system: Aeroelastic, solution: StaticSolution) -> dict[str, Any]:
    """JSON-ready results of a static equilibrium (the ``aeroctrl static`` keys and more).

    Keys: ``tip_position`` ([x, y, z] of the deformed starboard tip node in G, m),
    ``tip_displacement`` (m), ``tip_twist_deg``, ``root_loads`` (``force`` (N) and ``moment``
    (N m, about the root node) that the wing exerts on its support, G frame; both halves of a
    mirrored wing, which share the root node), ``lift`` (N, the
    aerodynamic force along z_G), ``iterations``, ``load_steps``, ``final_measure``,
    ``span`` and ``vertical_deflection``, ``twist_deg`` along the starboard member.

    Parameters
    ----------
    system
        The coupled system.
    solution
        Its static equilibrium (:func:`solve_static_aeroelastic`).
    """
    m = system.model
    st = solution.beam
    span = spanwise_deflection(system, st)
    tip = system.tip_position(st)
    tip0 = system.rotation @ m.positions[system.tip_node]
    g = solution.gravity
    rl = root_loads(m, st, solution.loads, node=m.root_node(0), gravity=g)
    c = system.rotation
    force = solution.forces.sum(axis=0)
    return {
        "case": system.case.name,
        "tip_position": tip.tolist(),
        "tip_displacement": (tip - tip0).tolist(),
        "tip_twist_deg": float(span["twist_deg"][-1]),
        "root_loads": {"force": (c @ rl[:3]).tolist(), "moment": (c @ rl[3:]).tolist(),
                       "frame": "G", "about": "root node"},
        "lift": float(force[2]),
        "aerodynamic_force": force.tolist(),
        "gravity": bool(g),
        "alpha_deg": system.case.flight.alpha_deg,
        "load_steps": len(solution.iterations),
        "iterations": list(solution.iterations),
        "final_measure": float(solution.history[-1]) if solution.history else 0.0,
        "span": span["span"].tolist(),
        "vertical_deflection": span["displacement"][:, 2].tolist(),
        "twist_deg": span["twist_deg"].tolist(),
    }
