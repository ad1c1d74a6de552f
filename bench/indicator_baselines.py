"""Monitor indicator values on the presets (the table in docs/alarms.md).

    .venv/bin/python bench/indicator_baselines.py [--seconds 2.0] [--presets a,b]

Runs each preset offline (seal_sim_pkg.Simulation, 10 ms chunks = the node's blocks),
feeds the blocks to the monitor core (SealAnalyser at its defaults with the case's sigma
and C0) and prints, over the second half of the run, the median and the 5-95 % range of
every indicator, plus the analyser's cost per frame (this process, one core).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_monitor_pkg.core.analyser import SealAnalyser
from seal_monitor_pkg.core.settings import INDICATORS, MonitorSettings
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.core.simulation import Simulation

PRESETS = (
    "set1_no_contact",
    "set1_light_contact",
    "set2_heavy_contact",
    "set1_flat_face",
    "set1_flat_face_paper",
)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=2.0)
    ap.add_argument("--presets", default=",".join(PRESETS))
    args = ap.parse_args()
    print(
        "| preset | "
        + " | ".join(f"{k} median [p5, p95]" for k in INDICATORS)
        + " | analyser ms / frame |"
    )
    print("|---|" + "---|" * (len(INDICATORS) + 1))
    for case in args.presets.split(","):
        p = SealParameters.from_file(preset_path(case))
        sim = Simulation(p)
        an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
        vals, t, busy = [], 0.0, 0.0
        while t < args.seconds - 1e-9:
            t += 0.01
            b = frame_series(sim.advance(t), sim.sample_rate)
            w0 = time.perf_counter()
            for kind, channels, rows in b.feeds(("tilt", "film", "contact")):
                an.feed(kind, channels, rows)
            busy += time.perf_counter() - w0
            vals.append(dict(an.values))
        cells = []
        for k in INDICATORS:
            a = np.array([v.get(k, np.nan) for v in vals[len(vals) // 2 :]])
            cells.append(
                f"{np.nanmedian(a):.3g} "
                f"[{np.nanpercentile(a, 5):.3g}, {np.nanpercentile(a, 95):.3g}]"
            )
        print(f"| {case} | " + " | ".join(cells) + f" | {1e3 * busy / len(vals):.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
