"""numba's start-up without scipy.linalg: 0.2 s of CPU less in every process that runs kernels.

The first compilation or cache load in a process initialises numba's CPU target, which imports
``numba.np.arraymath``; that module checks once, at its import, that a BLAS is there for
``np.dot`` and the like (``_HAVE_BLAS = _check_blas()``), by importing ``scipy.linalg`` (its
``cython_blas``; ``scipy.linalg`` itself pulls in ``scipy._lib``'s array-API layer and
``numpy.f2py``). That import is 0.2-0.3 s of the 0.45-0.6 s of CPU a 3-revolution ``seal-rig
simulate`` spent loading the kernels from numba's cache (docs/performance.md, "Start-up"); the
kernels use no BLAS (no ``np.dot``, ``@`` or ``np.linalg``).

:func:`defer_blas_check` makes that one check at arraymath's import answer from whether scipy
is installed (``import scipy``, which numba does anyway, is cheap), without importing
``scipy.linalg``; every later call (numba compiling ``np.dot`` or ``np.linalg`` for some other
code in the process) runs numba's own check as before, and numba's BLAS wrappers import
``scipy.linalg.cython_blas`` themselves when they first run. Nothing here if numba's layout is
not the one this was written against (numba 0.6x): the import then costs what it costs.
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Callable

__all__ = ["defer_blas_check"]


def defer_blas_check() -> bool:
    """Install the deferred check (before numba's CPU target starts); True if installed."""
    if "numba.np.arraymath" in sys.modules:  # too late: the check has run
        return False
    try:
        import numba.np.linalg as nplinalg
    except ImportError:
        return False
    real: Callable[[], None] | None = getattr(nplinalg, "ensure_blas", None)
    if real is None or getattr(real, "_seal_rig_deferred", False):
        return False
    first = [True]

    def ensure_blas() -> None:
        if first[0]:  # arraymath's check at its import
            first[0] = False
            if importlib.util.find_spec("scipy") is None:
                raise ImportError("scipy 0.16+ is required for linear algebra")
            return
        assert real is not None
        real()

    ensure_blas._seal_rig_deferred = True  # type: ignore[attr-defined]
    nplinalg.ensure_blas = ensure_blas
    return True
