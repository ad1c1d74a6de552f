"""One offline run and its summary: what ``seal-rig simulate`` writes and a sweep records.

Both go through :func:`summary_of_run`, so a sweep's record of a case holds the very figures
``seal-rig simulate`` writes to summary.json for the same parameters.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..core.analysis import summarize
from ..core.params import SealParameters
from ..core.simulation import Series, Simulation

__all__ = ["TIMING_KEYS", "summary_of_run"]

#: summary.json entries that measure the machine, not the seal (they differ between two runs of
#: one case)
TIMING_KEYS = ("wall_time_s", "real_time_factor")


def summary_of_run(
    params: SealParameters,
    title: str = "",
    progress: Callable[[float, float], None] | None = None,
) -> tuple[dict[str, Any], Series, Simulation]:
    """Run ``params`` to its ``tau_end``; return the summary.json content, the series, the run.

    The summary is :func:`seal_sim_pkg.core.analysis.summarize` plus ``config`` (``title``),
    ``parameters`` (every parameter) and ``solver`` (step counters).
    """
    sim = Simulation(params)
    series = sim.run(progress=progress)
    summary = summarize(series, params, sim.derived, sim.status, sim.wall_time_s)
    summary["config"] = title
    summary["parameters"] = params.as_dict()
    summary["solver"] = sim.counters
    return summary, series, sim
