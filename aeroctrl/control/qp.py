"""The MPC problem of thesis eqs 6.5-6.9 and its two quadratic programs, condensed and sparse.

:class:`MPCProblem` holds the problem data on the standard-form model (inputs at the current
step)::

    x[i+1] = A x[i] + B u[i] + Bw w[i] + e          i = 0 .. H-1,   x[0] = x(k)
    y[i]   = C x[i] + D u[i] + Dw w[i]
    J = sum_{i<H} |z[i] - z_ref|^2_Wz + |u[i] - u_ref|^2_R  +  |x[H] - x_ref|^2_P  + slack terms
    z[i] = Cz x[i] + Dz u[i] + Dzw w[i]   (the weighted states and/or outputs)

with hard input bounds, hard input-rate bounds ``|u[i] - u[i-1]| <= du`` (``u[-1]`` the input
applied at the previous step), soft output and state bounds (one slack per bounded channel,
shared along the horizon, with an exact linear and a quadratic penalty) and an optional hard
terminal polyhedron ``F x[H] <= 1`` (eq 6.9). ``w`` are the disturbance inputs (the gust: known
over the horizon with gust preview, else zero) and ``e`` a constant additive state offset (the
prediction-enhancement or disturbance-observer estimate).

Everything that changes from step to step enters through one parameter vector ``theta``
(:class:`ThetaLayout`): the state, the previous input, the offset, the constant references and
the preview. Both QPs are *parametric* and affine in it (:class:`ParametricQP`)::

    min_v 1/2 v' P v + q' v      q = q0 + Q theta
    s.t.  l <= A v <= u          l = l0 + L theta,  u = u0 + U theta

so that they are built once and only vectors change per step. The condensed QP has the decision
``v = [u_0 .. u_{H-1}, s]`` (dense Hessian, states eliminated, eq 6.6 substituted); the sparse
one ``v = [u_0 .. u_{H-1}, x_1 .. x_H, s]`` keeps the dynamics as equality rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

INF = np.inf


@dataclass(frozen=True)
class ThetaLayout:
    """Where each per-step parameter lives in ``theta`` (slices into a 1-D array).

    Blocks: ``x`` the initial state (n), ``u_prev`` the previously applied input (m),
    ``offset`` the constant state offset ``e`` (n), ``x_ref`` (n), ``u_ref`` (m), ``y_ref``
    (p, the weighted outputs' reference), ``preview`` the disturbance over the horizon
    (``H * nw``, time-major; empty without preview).
    """

    x: slice
    u_prev: slice
    offset: slice
    x_ref: slice
    u_ref: slice
    y_ref: slice
    preview: slice
    size: int

    @classmethod
    def of(cls, n: int, m: int, p: int, horizon: int, nw: int, preview: bool) -> ThetaLayout:
        """The layout of a problem's sizes, blocks in the order of the class docstring.

        Parameters
        ----------
        n, m, p
            Numbers of states, controlled inputs and outputs.
        horizon
            ``H``.
        nw
            Number of disturbance inputs.
        preview
            Whether the disturbance over the horizon is a block (``H * nw`` entries).
        """
        sizes = [("x", n), ("u_prev", m), ("offset", n), ("x_ref", n), ("u_ref", m),
                 ("y_ref", p), ("preview", horizon * nw if preview else 0)]
        out, k = {}, 0
        for name, s in sizes:
            out[name] = slice(k, k + s)
            k += s
        return cls(size=k, **out)


@dataclass(frozen=True)
class MPCProblem:
    """Data of the MPC problem (standard-form model, weights, horizon, constraints).

    Shapes: ``n`` states, ``m`` controlled inputs, ``nw`` disturbance inputs, ``p`` outputs.
    Units are those of the model (inputs in rad for a flap); ``du`` is per sample step.

    Attributes
    ----------
    A, B, Bw, C, D, Dw
        ``(n, n)``, ``(n, m)``, ``(n, nw)``, ``(p, n)``, ``(p, m)``, ``(p, nw)``.
    horizon
        ``H >= 1``.
    Q
        ``(n, n)`` state weight or ``None``.
    Qy
        ``(p, p)`` output weight or ``None``.
    R
        ``(m, m)`` positive definite input weight.
    P
        ``(n, n)`` terminal weight.
    u_min, u_max
        ``(m,)`` hard input bounds (``-inf``/``inf`` where absent) or ``None``.
    du_max
        ``(m,)`` hard bound on ``|u[i] - u[i-1]|`` per step, or ``None``.
    y_min, y_max, x_min, x_max
        ``(p,)``/``(n,)`` soft bounds on the predicted outputs (steps ``1..H-1``) and states
        (steps ``1..H``), ``+-inf`` where absent, or ``None``.
    soft_linear, soft_quadratic
        Penalty ``soft_linear * s + soft_quadratic / 2 * s^2`` per slack ``s >= 0``.
    terminal_F
        ``(nf, n)`` hard terminal polyhedron ``F x[H] <= 1`` or ``None``.
    preview
        Whether ``theta`` carries the disturbance over the horizon.
    """

    A: np.ndarray
    B: np.ndarray
    Bw: np.ndarray
    C: np.ndarray
    D: np.ndarray
    Dw: np.ndarray
    horizon: int
    Q: np.ndarray | None
    Qy: np.ndarray | None
    R: np.ndarray
    P: np.ndarray
    u_min: np.ndarray | None = None
    u_max: np.ndarray | None = None
    du_max: np.ndarray | None = None
    y_min: np.ndarray | None = None
    y_max: np.ndarray | None = None
    x_min: np.ndarray | None = None
    x_max: np.ndarray | None = None
    soft_linear: float = 1.0e3
    soft_quadratic: float = 1.0e3
    terminal_F: np.ndarray | None = None
    preview: bool = False
    layout: ThetaLayout = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "layout", ThetaLayout.of(
            self.n, self.m, self.p, self.horizon, self.nw, self.preview))

    # --- sizes --------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    @property
    def nw(self) -> int:
        return self.Bw.shape[1]

    @property
    def p(self) -> int:
        return self.C.shape[0]

    @property
    def has_input_bounds(self) -> bool:
        return self.u_max is not None or self.u_min is not None

    # --- cost outputs z = Cz x + Dz u + Dzw w, reference z_ref = Zx x_ref + Zy y_ref ---------
    def cost_outputs(self) -> tuple[np.ndarray, ...]:
        """``Cz, Dz, Dzw, Wz, Zx, Zy``: the weighted outputs (states on top of outputs)."""
        n, m, nw, p = self.n, self.m, self.nw, self.p
        cz, dz, dzw, wz, zx, zy = [], [], [], [], [], []
        if self.Q is not None:
            cz.append(np.eye(n))
            dz.append(np.zeros((n, m)))
            dzw.append(np.zeros((n, nw)))
            wz.append(self.Q)
            zx.append(np.eye(n))
            zy.append(np.zeros((n, p)))
        if self.Qy is not None:
            cz.append(self.C)
            dz.append(self.D)
            dzw.append(self.Dw)
            wz.append(self.Qy)
            zx.append(np.zeros((p, n)))
            zy.append(np.eye(p))
        if not cz:
            return (np.zeros((0, n)), np.zeros((0, m)), np.zeros((0, nw)), np.zeros((0, 0)),
                    np.zeros((0, n)), np.zeros((0, p)))
        import scipy.linalg as sla

        return (np.vstack(cz), np.vstack(dz), np.vstack(dzw), sla.block_diag(*wz),
                np.vstack(zx), np.vstack(zy))

    def soft_channels(self) -> list[tuple[str, int, float, float]]:
        """``(kind, index, low, high)`` of each softly bounded output (``"y"``) or state
        (``"x"``) channel, in slack order."""
        out = []
        for kind, lo, hi, size in (("y", self.y_min, self.y_max, self.p),
                                   ("x", self.x_min, self.x_max, self.n)):
            if lo is None and hi is None:
                continue
            lo = np.full(size, -INF) if lo is None else np.asarray(lo, float)
            hi = np.full(size, INF) if hi is None else np.asarray(hi, float)
            for c in range(size):
                if np.isfinite(lo[c]) or np.isfinite(hi[c]):
                    out.append((kind, c, float(lo[c]), float(hi[c])))
        return out

    @property
    def n_slack(self) -> int:
        return len(self.soft_channels())

    # --- direct evaluation (independent of the QP matrices) -----------------------------------
    def simulate(self, plan: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Predicted states ``(H+1, n)`` and outputs ``(H, p)`` of a plan.

        Parameters
        ----------
        plan
            ``(H, m)`` inputs ``u_0 .. u_{H-1}``.
        theta
            ``(layout.size,)`` parameters (:class:`ThetaLayout`).
        """
        lay, h = self.layout, self.horizon
        w = self.preview_of(theta)
        e = theta[lay.offset]
        x = np.zeros((h + 1, self.n))
        x[0] = theta[lay.x]
        y = np.zeros((h, self.p))
        for i in range(h):
            y[i] = self.C @ x[i] + self.D @ plan[i] + self.Dw @ w[i]
            x[i + 1] = self.A @ x[i] + self.B @ plan[i] + self.Bw @ w[i] + e
        return x, y

    def preview_of(self, theta: np.ndarray) -> np.ndarray:
        """The disturbance ``(H, nw)`` of ``theta`` (zeros without preview).

        Parameters
        ----------
        theta
            ``(layout.size,)`` parameters.
        """
        if not self.preview:
            return np.zeros((self.horizon, self.nw))
        return theta[self.layout.preview].reshape(self.horizon, self.nw)

    def slacks(self, plan: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """The smallest slacks ``(n_slack,)`` that make the soft bounds hold for a plan.

        Parameters
        ----------
        plan
            ``(H, m)`` inputs.
        theta
            ``(layout.size,)`` parameters.
        """
        x, y = self.simulate(plan, theta)
        out = []
        for kind, c, lo, hi in self.soft_channels():
            series = y[1:, c] if kind == "y" else x[1:, c]
            if series.size == 0:
                out.append(0.0)
                continue
            out.append(max(0.0, float(np.max(series - hi)), float(np.max(lo - series))))
        return np.array(out)

    def cost(self, plan: np.ndarray, theta: np.ndarray, slack: np.ndarray | None = None
             ) -> float:
        """The objective of eq 6.5 (plus slack penalties) of a plan, evaluated by simulating
        the prediction model: independent of the condensing.

        Parameters
        ----------
        plan
            ``(H, m)`` (or ``(H m,)``) inputs.
        theta
            ``(layout.size,)`` parameters.
        slack
            ``(n_slack,)`` slacks (negative entries count as zero); default the smallest
            feasible ones (:meth:`slacks`).
        """
        plan = np.asarray(plan, float).reshape(self.horizon, self.m)
        lay = self.layout
        cz, dz, dzw, wz, zx, zy = self.cost_outputs()
        x, _ = self.simulate(plan, theta)
        w = self.preview_of(theta)
        zref = zx @ theta[lay.x_ref] + zy @ theta[lay.y_ref]
        uref = theta[lay.u_ref]
        j = 0.0
        for i in range(self.horizon):
            r = cz @ x[i] + dz @ plan[i] + dzw @ w[i] - zref
            du = plan[i] - uref
            j += r @ wz @ r + du @ self.R @ du
        rh = x[-1] - theta[lay.x_ref]
        j += rh @ self.P @ rh
        if self.n_slack:
            s = self.slacks(plan, theta) if slack is None else np.maximum(slack, 0.0)
            j += self.soft_linear * s.sum() + 0.5 * self.soft_quadratic * (s @ s)
        return float(j)


@dataclass(frozen=True)
class ParametricQP:
    """``min 1/2 v'Pv + q'v  s.t.  l <= Av <= u`` with ``q, l, u`` affine in ``theta``.

    Attributes
    ----------
    P
        ``(nv, nv)`` symmetric positive (semi)definite, dense (condensed) or sparse CSC.
    q0, Q
        ``(nv,)``, ``(nv, ntheta)``.
    A
        ``(nc, nv)`` dense or sparse CSC.
    l0, L, u0, U
        ``(nc,)``, ``(nc, ntheta)`` (``l0``/``u0`` may hold ``-inf``/``inf``; ``L``/``U`` are
        zero on those rows).
    n_plan
        The first ``n_plan = H m`` variables are the input plan ``u_0 .. u_{H-1}``.
    var_shift, con_shift
        ``(nv,)``/``(nc,)``: for warm starting one step later, variable (constraint) ``k`` of
        the new problem takes the value (multiplier) of ``var_shift[k]`` of the old one, ``-1``
        for none.
    box_rows
        Rows of ``A`` that are the plain input bounds (``u_min <= u_i <= u_max``), or empty.
    """

    P: np.ndarray | sp.csc_matrix
    q0: np.ndarray
    Q: np.ndarray | sp.csc_matrix
    A: np.ndarray | sp.csc_matrix
    l0: np.ndarray
    L: np.ndarray | sp.csc_matrix
    u0: np.ndarray
    U: np.ndarray | sp.csc_matrix
    n_plan: int
    var_shift: np.ndarray
    con_shift: np.ndarray
    box_rows: np.ndarray

    @property
    def n_variables(self) -> int:
        return self.P.shape[0]

    @property
    def n_constraints(self) -> int:
        return self.A.shape[0]

    def vectors(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q, l, u`` at ``theta``.

        Parameters
        ----------
        theta
            ``(ntheta,)`` parameters.
        """
        return (self.q0 + self.Q @ theta, self.l0 + self.L @ theta, self.u0 + self.U @ theta)

    def objective(self, v: np.ndarray, theta: np.ndarray) -> float:
        """``1/2 v'Pv + q'v`` (without the constant of eq 6.5).

        Parameters
        ----------
        v
            ``(nv,)`` decision vector.
        theta
            ``(ntheta,)`` parameters.
        """
        q = self.q0 + self.Q @ theta
        return float(0.5 * v @ (self.P @ v) + q @ v)


# --- prediction matrices ----------------------------------------------------------------------
def _predictions(pr: MPCProblem) -> dict[str, np.ndarray]:
    """``x_i = Phi_i x0 + Gam_i U + GamW_i W + GamE_i e`` for ``i = 0..H`` (stacked blocks)."""
    n, m, nw, h = pr.n, pr.m, pr.nw, pr.horizon
    phi = np.zeros(((h + 1) * n, n))
    gam = np.zeros(((h + 1) * n, h * m))
    gamw = np.zeros(((h + 1) * n, h * nw))
    game = np.zeros(((h + 1) * n, n))
    phi[:n] = np.eye(n)
    for i in range(1, h + 1):
        r, rp = slice(i * n, (i + 1) * n), slice((i - 1) * n, i * n)
        phi[r] = pr.A @ phi[rp]
        gam[r] = pr.A @ gam[rp]
        gam[r, (i - 1) * m:i * m] = pr.B
        gamw[r] = pr.A @ gamw[rp]
        gamw[r, (i - 1) * nw:i * nw] = pr.Bw
        game[r] = pr.A @ game[rp] + np.eye(n)
    return {"phi": phi, "gam": gam, "gamw": gamw, "game": game}


def condensed_bytes(n: int, m: int, nw: int, horizon: int, cost_outputs: int = 0) -> float:
    """A lower bound of the peak memory :func:`condense` allocates (bytes, float64).

    At the Hessian's copy into ``P`` these are alive together: the prediction blocks ``Gam``
    and ``GamW`` (``(H+1) n x H (m + nw)``), the residual map's blocks, their stack and its
    weighted copy (three times ``(H (nz + m) + n) x H m``), the Hessian and ``P`` (at least
    ``(H m)^2`` each). Parameter maps and constraint rows come on top.

    Parameters
    ----------
    n, m, nw
        States, commanded inputs and disturbance inputs of the controller's model.
    horizon
        Prediction horizon ``H`` (steps).
    cost_outputs
        Weighted outputs ``nz`` per step: ``n`` with a state weight, plus ``p`` with an output
        weight (:meth:`MPCProblem.cost_outputs`).
    """
    h, n, m, nw, nz = float(horizon), float(n), float(m), float(nw), float(cost_outputs)
    nu = h * m
    return 8.0 * ((h + 1.0) * n * h * (m + nw) + 3.0 * (h * (nz + m) + n) * nu
                  + 2.0 * nu * nu)


def condense(pr: MPCProblem) -> ParametricQP:
    """The condensed QP in ``v = [u_0 .. u_{H-1}, s]`` (dense ``P`` and ``A``).

    Parameters
    ----------
    pr
        The MPC problem.
    """
    n, m, nw, h = pr.n, pr.m, pr.nw, pr.horizon
    lay, nt = pr.layout, pr.layout.size
    pred = _predictions(pr)
    cz, dz, dzw, wz, zx, zy = pr.cost_outputs()
    nu = h * m

    def state_rows(i: int) -> slice:
        return slice(i * n, (i + 1) * n)

    def theta_map_state(i: int) -> np.ndarray:
        """``(n, ntheta)``: the part of ``x_i`` that the parameters give."""
        t = np.zeros((n, nt))
        r = state_rows(i)
        t[:, lay.x] = pred["phi"][r]
        t[:, lay.offset] = pred["game"][r]
        if pr.preview:
            t[:, lay.preview] = pred["gamw"][r]
        return t

    # residual r = Mu U + Mt theta, weights blockdiag(Wz.., R.., P)
    blocks_u, blocks_t, weights = [], [], []
    for i in range(h):
        mu = cz @ pred["gam"][state_rows(i)]
        mu[:, i * m:(i + 1) * m] += dz
        mt = cz @ theta_map_state(i)
        if pr.preview:
            mt[:, lay.preview.start + i * nw:lay.preview.start + (i + 1) * nw] += dzw
        mt[:, lay.x_ref] -= zx
        mt[:, lay.y_ref] -= zy
        blocks_u.append(mu)
        blocks_t.append(mt)
        weights.append(wz)
    for i in range(h):
        mu = np.zeros((m, nu))
        mu[:, i * m:(i + 1) * m] = np.eye(m)
        mt = np.zeros((m, nt))
        mt[:, lay.u_ref] = -np.eye(m)
        blocks_u.append(mu)
        blocks_t.append(mt)
        weights.append(pr.R)
    mt = theta_map_state(h)
    mt[:, lay.x_ref] -= np.eye(n)
    blocks_u.append(pred["gam"][state_rows(h)])
    blocks_t.append(mt)
    weights.append(pr.P)
    mu_all = np.vstack(blocks_u)
    mt_all = np.vstack(blocks_t)
    w_all = sp.block_diag(weights, format="csr")
    wmu = np.asarray(w_all @ mu_all)
    hess = 2.0 * (mu_all.T @ wmu)
    hess = 0.5 * (hess + hess.T)
    qth = 2.0 * (wmu.T @ mt_all)

    soft = pr.soft_channels()
    ns = len(soft)
    nv = nu + ns
    P = np.zeros((nv, nv))
    P[:nu, :nu] = hess
    P[nu:, nu:] = pr.soft_quadratic * np.eye(ns)
    q0 = np.zeros(nv)
    q0[nu:] = pr.soft_linear
    Q = np.zeros((nv, nt))
    Q[:nu] = qth

    rows_a, rows_l0, rows_lt, rows_u0, rows_ut, shifts = [], [], [], [], [], []
    box_rows: list[int] = []
    count = 0

    def add(a, l0, lt, u0, ut, shift):
        nonlocal count
        rows_a.append(a)
        rows_l0.append(l0)
        rows_lt.append(lt)
        rows_u0.append(u0)
        rows_ut.append(ut)
        shifts.append(shift)
        count += a.shape[0]

    # 1. input bounds
    if pr.has_input_bounds:
        lo = np.full(m, -INF) if pr.u_min is None else np.asarray(pr.u_min, float)
        hi = np.full(m, INF) if pr.u_max is None else np.asarray(pr.u_max, float)
        a = np.zeros((nu, nv))
        a[:, :nu] = np.eye(nu)
        start = count
        shift = np.array([start + k + m if k < nu - m else -1 for k in range(nu)])
        add(a, np.tile(lo, h), np.zeros((nu, nt)), np.tile(hi, h), np.zeros((nu, nt)), shift)
        box_rows = list(range(start, start + nu))
    # 2. input-rate bounds, u_{-1} = u_prev
    if pr.du_max is not None:
        du = np.asarray(pr.du_max, float)
        a = np.zeros((nu, nv))
        a[:, :nu] = np.eye(nu) - np.eye(nu, k=-m)
        lt = np.zeros((nu, nt))
        lt[:m, lay.u_prev] = np.eye(m)
        start = count
        shift = np.array([start + k + m if k < nu - m else -1 for k in range(nu)])
        add(a, np.tile(-du, h), lt, np.tile(du, h), lt.copy(), shift)
    # 3. soft bounds on outputs (steps 1..H-1) and states (steps 1..H): one block of rows per
    #    channel and bound, consecutive in the step
    for j, (kind, c, lo, hi) in enumerate(soft):
        steps = list(range(1, h) if kind == "y" else range(1, h + 1))
        k = len(steps)
        au = np.zeros((k, nu))
        at = np.zeros((k, nt))
        for r, i in enumerate(steps):
            if kind == "y":
                au[r] = pr.C[c] @ pred["gam"][state_rows(i)]
                au[r, i * m:(i + 1) * m] += pr.D[c]
                at[r] = pr.C[c] @ theta_map_state(i)
                if pr.preview:
                    at[r, lay.preview.start + i * nw:lay.preview.start + (i + 1) * nw] += pr.Dw[c]
            else:
                au[r] = pred["gam"][state_rows(i)][c]
                at[r] = theta_map_state(i)[c]
        for bound, sign in ((hi, -1.0), (lo, 1.0)):  # y - s <= hi ;  y + s >= lo
            if not np.isfinite(bound) or k == 0:
                continue
            a = np.zeros((k, nv))
            a[:, :nu] = au
            a[:, nu + j] = sign
            start = count
            shift = np.array([start + r + 1 if r < k - 1 else -1 for r in range(k)])
            if sign < 0:
                add(a, np.full(k, -INF), np.zeros((k, nt)), np.full(k, bound), -at, shift)
            else:
                add(a, np.full(k, bound), -at, np.full(k, INF), np.zeros((k, nt)), shift)
    # 4. slacks are non-negative
    if ns:
        a = np.zeros((ns, nv))
        a[:, nu:] = np.eye(ns)
        start = count
        add(a, np.zeros(ns), np.zeros((ns, nt)), np.full(ns, INF), np.zeros((ns, nt)),
            np.arange(start, start + ns))
    # 5. terminal polyhedron F x_H <= 1
    if pr.terminal_F is not None:
        f = np.atleast_2d(np.asarray(pr.terminal_F, float))
        nf = f.shape[0]
        a = np.zeros((nf, nv))
        a[:, :nu] = f @ pred["gam"][state_rows(h)]
        start = count
        add(a, np.full(nf, -INF), np.zeros((nf, nt)), np.ones(nf), -f @ theta_map_state(h),
            np.arange(start, start + nf))

    if rows_a:
        A = np.vstack(rows_a)
        l0, u0 = np.concatenate(rows_l0), np.concatenate(rows_u0)
        L, U = np.vstack(rows_lt), np.vstack(rows_ut)
        con_shift = np.concatenate(shifts).astype(np.int64)
    else:
        A = np.zeros((0, nv))
        l0 = u0 = np.zeros(0)
        L = U = np.zeros((0, nt))
        con_shift = np.zeros(0, np.int64)
    var_shift = np.concatenate([np.minimum(np.arange(nu) + m, nu - m + np.arange(nu) % m),
                                nu + np.arange(ns)]).astype(np.int64)
    return ParametricQP(P=P, q0=q0, Q=Q, A=A, l0=l0, L=L, u0=u0, U=U, n_plan=nu,
                        var_shift=var_shift, con_shift=con_shift,
                        box_rows=np.asarray(box_rows, np.int64))


def sparse_qp(pr: MPCProblem) -> ParametricQP:
    """The sparse QP in ``v = [u_0 .. u_{H-1}, x_1 .. x_H, s]`` (dynamics as equalities).

    Same optimal plan as :func:`condense` (sparse CSC ``P``, ``A``, ``Q``, ``L``, ``U``).

    Parameters
    ----------
    pr
        The MPC problem.
    """
    n, m, nw, h = pr.n, pr.m, pr.nw, pr.horizon
    lay, nt = pr.layout, pr.layout.size
    cz, dz, dzw, wz, zx, zy = pr.cost_outputs()
    nu, nx = h * m, h * n
    soft = pr.soft_channels()
    ns = len(soft)
    nv = nu + nx + ns

    def uvar(i: int) -> slice:
        return slice(i * m, (i + 1) * m)

    def xvar(i: int) -> slice:  # x_i, i >= 1
        return slice(nu + (i - 1) * n, nu + i * n)

    def wcols(i: int) -> slice:
        return slice(lay.preview.start + i * nw, lay.preview.start + (i + 1) * nw)

    # residuals
    mu_rows, mt_rows, weights = [], [], []
    for i in range(h):
        mu = sp.lil_matrix((cz.shape[0], nv))
        mt = np.zeros((cz.shape[0], nt))
        if i == 0:
            mt[:, lay.x] = cz
        else:
            mu[:, xvar(i)] = cz
        mu[:, uvar(i)] = dz
        if pr.preview:
            mt[:, wcols(i)] += dzw
        mt[:, lay.x_ref] -= zx
        mt[:, lay.y_ref] -= zy
        mu_rows.append(mu.tocsr())
        mt_rows.append(mt)
        weights.append(wz)
    for i in range(h):
        mu = sp.lil_matrix((m, nv))
        mu[:, uvar(i)] = np.eye(m)
        mt = np.zeros((m, nt))
        mt[:, lay.u_ref] = -np.eye(m)
        mu_rows.append(mu.tocsr())
        mt_rows.append(mt)
        weights.append(pr.R)
    mu = sp.lil_matrix((n, nv))
    mu[:, xvar(h)] = np.eye(n)
    mt = np.zeros((n, nt))
    mt[:, lay.x_ref] = -np.eye(n)
    mu_rows.append(mu.tocsr())
    mt_rows.append(mt)
    weights.append(pr.P)
    mu_all = sp.vstack(mu_rows, format="csr")
    mt_all = np.vstack(mt_rows)
    w_all = sp.block_diag(weights, format="csr")
    P = (2.0 * (mu_all.T @ w_all @ mu_all)).tolil()
    for k in range(ns):
        P[nu + nx + k, nu + nx + k] = pr.soft_quadratic
    P = sp.csc_matrix(P)
    Q = sp.csc_matrix(2.0 * (mu_all.T @ (w_all @ mt_all)))
    q0 = np.zeros(nv)
    q0[nu + nx:] = pr.soft_linear

    rows = []  # (A rows (sparse), l0, L (dense), u0, U (dense), shift)
    count = 0

    def add(a, l0, lt, u0, ut, shift):
        nonlocal count
        rows.append((sp.csr_matrix(a), l0, lt, u0, ut, np.asarray(shift, np.int64)))
        count += a.shape[0]

    # dynamics: x_{i+1} - A x_i - B u_i = Bw w_i + e  (+ A x0 for i = 0)
    start = count
    a = sp.lil_matrix((nx, nv))
    bt = np.zeros((nx, nt))
    for i in range(h):
        r = slice(i * n, (i + 1) * n)
        a[r, xvar(i + 1)] = np.eye(n)
        a[r, uvar(i)] = -pr.B
        if i > 0:
            a[r, xvar(i)] = -pr.A
        else:
            bt[r, lay.x] = pr.A
        bt[r, lay.offset] = np.eye(n)
        if pr.preview:
            bt[r, wcols(i)] = pr.Bw
    shift = [start + k + n if k < nx - n else -1 for k in range(nx)]
    add(a, np.zeros(nx), bt, np.zeros(nx), bt.copy(), shift)
    if pr.has_input_bounds:
        lo = np.full(m, -INF) if pr.u_min is None else np.asarray(pr.u_min, float)
        hi = np.full(m, INF) if pr.u_max is None else np.asarray(pr.u_max, float)
        a = sp.lil_matrix((nu, nv))
        a[:, :nu] = sp.identity(nu)
        start = count
        add(a, np.tile(lo, h), np.zeros((nu, nt)), np.tile(hi, h), np.zeros((nu, nt)),
            [start + k + m if k < nu - m else -1 for k in range(nu)])
    if pr.du_max is not None:
        du = np.asarray(pr.du_max, float)
        a = sp.lil_matrix((nu, nv))
        a[:, :nu] = sp.identity(nu) - sp.eye(nu, k=-m)
        lt = np.zeros((nu, nt))
        lt[:m, lay.u_prev] = np.eye(m)
        start = count
        add(a, np.tile(-du, h), lt, np.tile(du, h), lt.copy(),
            [start + k + m if k < nu - m else -1 for k in range(nu)])
    for j, (kind, c, lo, hi) in enumerate(soft):
        steps = range(1, h) if kind == "y" else range(1, h + 1)
        for bound, sign in ((hi, -1.0), (lo, 1.0)):
            if not np.isfinite(bound):
                continue
            start = count
            a = sp.lil_matrix((len(steps), nv))
            for r, i in enumerate(steps):
                if kind == "y":
                    a[r, xvar(i)] = pr.C[c][None, :]
                    a[r, uvar(i)] = pr.D[c][None, :]
                else:
                    a[r, xvar(i).start + c] = 1.0
                a[r, nu + nx + j] = sign
            at = np.zeros((len(steps), nt))
            if kind == "y" and pr.preview:
                for r, i in enumerate(steps):
                    at[r, wcols(i)] = pr.Dw[c]
            k = len(steps)
            shift = [start + r + 1 if r < k - 1 else -1 for r in range(k)]
            if sign < 0:
                add(a, np.full(k, -INF), np.zeros((k, nt)), np.full(k, bound), -at, shift)
            else:
                add(a, np.full(k, bound), -at, np.full(k, INF), np.zeros((k, nt)), shift)
    if ns:
        a = sp.lil_matrix((ns, nv))
        a[:, nu + nx:] = sp.identity(ns)
        start = count
        add(a, np.zeros(ns), np.zeros((ns, nt)), np.full(ns, INF), np.zeros((ns, nt)),
            np.arange(start, start + ns))
    if pr.terminal_F is not None:
        f = np.atleast_2d(np.asarray(pr.terminal_F, float))
        nf = f.shape[0]
        a = sp.lil_matrix((nf, nv))
        a[:, xvar(h)] = f
        start = count
        add(a, np.full(nf, -INF), np.zeros((nf, nt)), np.ones(nf), np.zeros((nf, nt)),
            np.arange(start, start + nf))

    A = sp.vstack([r[0] for r in rows], format="csc")
    l0 = np.concatenate([r[1] for r in rows])
    L = sp.csc_matrix(np.vstack([r[2] for r in rows]))
    u0 = np.concatenate([r[3] for r in rows])
    U = sp.csc_matrix(np.vstack([r[4] for r in rows]))
    con_shift = np.concatenate([r[5] for r in rows])
    # new variable k takes old variable var_shift[k]: u_i <- u_{i+1}, x_i <- x_{i+1}
    vs_u = np.minimum(np.arange(nu) + m, nu - m + np.arange(nu) % m)
    vs_x = nu + np.minimum(np.arange(nx) + n, nx - n + np.arange(nx) % n)
    var_shift = np.concatenate([vs_u, vs_x, nu + nx + np.arange(ns)]).astype(np.int64)
    return ParametricQP(P=P, q0=q0, Q=Q, A=A, l0=l0, L=L, u0=u0, U=U, n_plan=nu,
                        var_shift=var_shift, con_shift=con_shift.astype(np.int64),
                        box_rows=np.zeros(0, np.int64))
