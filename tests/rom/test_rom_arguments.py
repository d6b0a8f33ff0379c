"""Bad tolerances of the balanced reduction (aeroctrl.rom.reduce, hankel_singular_values) are
one-line errors naming the argument and the allowed values, before any Lyapunov solve."""

from __future__ import annotations

import numpy as np
import pytest

from aeroctrl.lti import DiscreteLTI
from aeroctrl.rom import hankel_singular_values, reduce
from aeroctrl.sim.synthetic import modal_model


def test_bad_margins_and_tolerances_are_refused():
    import scipy.linalg as sla

    m = modal_model(3, seed=1)
    # a model with one unstable pole z = 1.01 (the case a negative margin broke in Slycot's
    # many-line message) besides the stable modes
    a = sla.block_diag(np.asarray(m.A), [[1.01]])
    b = np.vstack([np.asarray(m.B), np.ones((1, 2))])
    c = np.hstack([np.asarray(m.C), np.ones((2, 1))])
    unstable = DiscreteLTI(a, b, c, m.D, m.dt)
    for kw, words in (({"margin": -1.0}, "margin = -1.0: allowed values are numbers in [0, 1)"),
                      ({"margin": 1.0}, "margin = 1.0"),
                      ({"margin": np.nan}, "margin = nan"),
                      ({"tol": np.nan}, "tol = nan: allowed values are finite numbers > 0"),
                      ({"tol": -1.0}, "tol = -1.0"),
                      ({"tol": "1e-8"}, "tol = '1e-8'")):
        for call in (lambda kw=kw: reduce(unstable, 4, **kw),
                     lambda kw=kw: hankel_singular_values(unstable, **kw)):
            with pytest.raises(ValueError) as exc:
                call()
            text = str(exc.value)
            assert "\n" not in text and words in text, text
    # margin = 0 is allowed: the unstable pole is kept exactly (to round-off of the Schur
    # reordering)
    from aeroctrl.rom.core import RomWarning

    with pytest.warns(RomWarning, match=r"1 unstable pole.*kept exactly"):
        rom = reduce(unstable, 4, margin=0.0).rom
    z = np.sort(np.abs(np.linalg.eigvals(np.asarray(rom.A))))[::-1]
    assert z[0] == pytest.approx(1.01, rel=1e-10)
