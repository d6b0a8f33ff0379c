"""Thread limits for the coupled solvers' many small kernels and factorisations.

The coupled loops call Numba kernels and LAPACK on small arrays thousands of times; on a
loaded 2-core machine the parallel versions spend most of their time synchronising (a 160 x 160
LU took 6 ms with two OpenBLAS threads against 0.4 ms with one, and a Goland UVLM step 200 ms
against 8 ms).  :func:`limited_threads` sets Numba's thread count and, when ``threadpoolctl``
is installed, BLAS's, for the duration of a block, and restores them afterwards.

The plant enters the block once per step, so its cost counts: it sets and restores the BLAS
libraries' counts through threadpoolctl's library controllers directly (what
``ThreadpoolController.limit(limits=n, user_api="blas")`` does, without reading every
library's full information on each entry), and leaves a count that already has its value
alone.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import Any


@lru_cache(maxsize=1)
def _blas_controller() -> Any:
    """A threadpoolctl controller (enumerates the loaded BLAS libraries once), or None."""
    try:
        from threadpoolctl import ThreadpoolController
    except ImportError:  # optional: without it BLAS keeps its own thread count
        return None
    return ThreadpoolController()


@lru_cache(maxsize=1)
def _blas_libraries() -> tuple[tuple[Any, ...], Any] | None:
    """The BLAS library controllers of :func:`_blas_controller` and threadpoolctl's count of
    the limits the calling threads hold (which releases a process-wide OpenBLAS pool when the
    last is lifted, as its own limiter does), or None to use ``ThreadpoolController.limit``
    (no threadpoolctl, or one without these parts)."""
    ctl = _blas_controller()
    if ctl is None:
        return None
    try:
        from threadpoolctl import CONTROLLING_THREAD_OWNERSHIP as ownership
    except ImportError:  # an older threadpoolctl: its limiter
        return None
    libs = tuple(lib for lib in ctl.lib_controllers if lib.user_api == "blas")
    if not all(callable(getattr(lib, "set_num_threads", None)) for lib in libs):
        return None
    return libs, ownership


@contextmanager
def limited_threads(n: int | None) -> Iterator[None]:
    """Run the block with at most ``n`` Numba and BLAS threads.

    Parameters
    ----------
    n
        Thread limit (at least 1, at most Numba's configured count); ``None`` changes nothing.
    """
    if n is None:
        yield
        return
    import numba

    old = numba.get_num_threads()
    target = max(1, min(int(n), numba.config.NUMBA_NUM_THREADS))
    if target != old:
        numba.set_num_threads(target)
    try:
        direct = _blas_libraries()
        if direct is None:
            ctl = _blas_controller()
            if ctl is None:
                yield
            else:
                with ctl.limit(limits=int(n), user_api="blas"):
                    yield
            return
        libs, ownership = direct
        counts = [lib.num_threads for lib in libs]
        if all(c == int(n) for c in counts):  # nothing to set, nothing to restore
            yield
            return
        ownership.increment()
        try:
            for lib in libs:
                lib.set_num_threads(int(n))
            yield
        finally:
            for lib, c in zip(libs, counts, strict=True):
                lib.set_num_threads(c)
            ownership.decrement()
    finally:
        if target != old:
            numba.set_num_threads(old)
