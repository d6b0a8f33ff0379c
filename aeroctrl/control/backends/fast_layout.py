"""The packed-array layout of the ``fast`` backend (:mod:`aeroctrl.control.backends.fast`).

All constants, work space and the parameter vector of a solve live in one float array ``F``
and one integer array ``I``; the header of ``I`` holds the sizes and the offsets of every
block. These are the header's slots, the integer work slots, and the accepted-plan tolerance,
shared by the dual iteration (:mod:`~aeroctrl.control.backends.fast`) and the primal check of a
structured warm start (:mod:`~aeroctrl.control.backends.fast_primal`).
"""

from __future__ import annotations

# header of the integer data: sizes and offsets
_NV, _NC, _NT, _MAXIT = 0, 1, 2, 3
_F_UU0, _F_UTH, _F_C0, _F_CTH, _F_L0, _F_U0, _F_LV, _F_UV, _F_G, _F_KT, _F_TOL = range(4, 15)
_I_LPTR, _I_LIDX, _I_UPTR, _I_UIDX, _I_FWD = range(15, 20)
_W_LAM, _W_LST, _W_MW, _W_BL, _W_BU, _W_VUN, _W_V, _W_LF, _W_DF, _W_Z, _W_C = range(20, 31)
_W_UOUT = 31           # work slot of the limited first move (m)
_M, _UPREV, _F_LIM = 32, 33, 34  # m, theta offset of u_prev, [u_min, u_max, du] (3 m floats)
_F_WORK, _I_WORK, _F_THETA = 35, 36, 37  # where the work arrays and theta start
_F_H, _F_AM, _I_BVAR = 38, 39, 40  # Hessian, constraint matrix, simple-bound variable per row
_W_HFF, _W_D = 41, 42  # work: reduced Hessian (nv * nv), step d = v - v_unc (nv)
_NPLAN = 43  # entries of the input plan (H m) at the start of v
_I_BVAR2, _F_BC, _I_VPTR, _I_VROWS = 44, 45, 46, 47  # structured rows: second variable,
# coefficients (2 nc), the structured rows of each variable (CSR)
_W_SC = 48  # work: +-1 pattern of the free trees (nv)
_X0, _NX = 49, 50  # theta offset and size of the state block (lean entry fast_qp_step)
_UNIT_ROWS = 51  # 1 when every row is a unit simple bound v_i (A v_unc is v_unc gathered)
_HEADER = 52
PLAN_TOLERANCE = 1e-6
"""A plan is accepted only if it meets every hard input and rate bound to ``PLAN_TOLERANCE
(1 + |u|)`` (model units): at extreme parameter scales (``|x| ~ 1e10``) the round-off of the
exact solution can exceed the bounds, which is then reported as ``Status.INACCURATE``."""
_PRIMAL_TRIES = 4  # primal-dual active-set steps from a simple-bound warm start
# integer work: [nW, iterations, status, at_limit, warm, advance, finish, primal, W (nv+1),
# S (nv+1), inW (nc), oldW (nv+1), oldS (nv+1), tree (nv), parent row (nv), order (nv),
# free-tree starts (nv+1)]
_IW_NW, _IW_IT, _IW_ST, _IW_SAT, _IW_WARM, _IW_ADV, _IW_FIN, _IW_PRIMAL = range(8)
_IW_W = 8
