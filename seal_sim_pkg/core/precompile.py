"""Compile the numba kernels into numba's on-disk cache, ahead of the first run.

A fresh install has an empty cache: its first process compiles every kernel it calls (15-60 s
here, longer on a loaded machine) before the simulator streams. ``setup.py`` runs this module at
build time (colcon build, pip install, building a wheel) on the built package, so the cache ships
in ``seal_sim_pkg/core/__pycache__`` beside the installed kernels and the first start loads it.
numba keys its cache on the source file's contents and the CPU, not on the path, so a cache
built in ``build/`` serves the same files installed anywhere on a machine of the same kind; on
another CPU the first run compiles as before. A user can run it by hand too::

    python -m seal_sim_pkg.core.precompile

It exercises what the simulator node, ``seal-rig simulate`` and the linear theory call (the
linear theory's right-hand side is the simulation's ``eval_rhs``): a short run of each fidelity
with proximity probes and the meters, a change of operating point and a reset. Standard numba,
nothing of its internals: every kernel is ``cache=True``, so running them once fills the cache.
"""

from __future__ import annotations

import sys
import time

__all__ = ["main", "precompile"]


def precompile() -> list[str]:
    """Compile (or load) every kernel the rig's processes call; returns the kernels' names."""
    from . import kernels
    from .params import SealParameters
    from .simulation import Simulation

    for fidelity in ("live", "reference"):
        params = SealParameters(fidelity=fidelity)
        sim = Simulation(params)  # the default probes, the meters
        sim.advance(2.0e-3)
        sim.set_controls(shaft_speed=0.9 * params.shaft_speed, speed_ramp_rate=1.0e4)
        sim.advance(4.0e-3)
        sim.reset()
        sim.advance(1.0e-3)
    return sorted(
        name
        for name, value in vars(kernels).items()
        if hasattr(value, "stats") and hasattr(value, "signatures")
    )


def main() -> int:
    """Compile the kernels into numba's cache and say where (``python -m ...precompile``)."""
    from . import kernels

    t0 = time.monotonic()
    names = precompile()
    compiled = [
        n
        for n in names
        if getattr(kernels, n).stats.cache_misses  # compiled here, now cached
    ]
    where = kernels.cache_location()
    print(
        f"seal_rig kernels: {len(compiled)} of {len(names)} compiled, the rest loaded, in "
        f"{time.monotonic() - t0:.1f} s; cache: {where}",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
