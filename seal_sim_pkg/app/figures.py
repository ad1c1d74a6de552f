"""The figures of a run as data: which figures, from which columns of the series.

No matplotlib here: :mod:`seal_sim_pkg.app.plots` draws them, in the process of the run or in
the workers of ``seal-rig simulate`` (:class:`seal_sim_pkg.app.cli.FigureWorkers`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..core.simulation import Series

__all__ = ["RUN_FIGURES", "figure_columns"]

#: the figures of :func:`plot_run`, in drawing order, with the series columns each one draws
RUN_FIGURES: dict[str, tuple[str, ...]] = {
    "h_min": ("t", "h_min"),
    "spectrum": ("t", "gamma_xi"),
    "orbit": ("t", "shaft_angle", "gamma_xi", "gamma_eta"),
    "contact_force": ("t", "contact_f_z"),
    "meters": (
        "t",
        "friction_torque",
        "contact_friction_torque",
        "friction_power",
        "leakage",
        "face_temperature",
        "coning",
    ),
}


def figure_columns(series: Series, figure: str) -> dict[str, np.ndarray]:
    """The columns of ``series`` that figure ``figure`` of :data:`RUN_FIGURES` draws."""
    return {name: getattr(series, name) for name in RUN_FIGURES[figure]}
