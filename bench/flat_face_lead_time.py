"""Could a condition monitor have shut the flat-faced seal down before it failed? (Fig. 8)

    .venv/bin/python bench/flat_face_lead_time.py [--fidelity live] [--seconds 3.0]

Runs the flat face in both readings of Eq. 15 (presets ``set1_flat_face_paper``, tilt_free, and
``set1_flat_face``, narrow_seal) offline (seal_sim_pkg.Simulation) in 10 ms chunks -- the blocks
the simulator node streams -- and feeds them to the monitor core (SealAnalyser, the core the
``monitor`` node runs, at its defaults with the case's sigma and C0; clean signals), as
bench/indicator_baselines.py does. Prints the data time of the monitor's first WARN and first
ERROR (and the indicators behind them) against the failure events in the simulated truth:
the first impact above 1 kN, the first contact above 1 N, and the face lifting open by more than
10 C0 (u_z > 10 C0: the leakage failure). Lead time = event time - alarm time, in revolutions and
seconds; negative means the alarm came after the event. An alarm is known at the end of the
10 ms frame that shows it (data time; the live node adds ~6 ms of processing, docs/alarms.md).
"""

from __future__ import annotations

import argparse
import math
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_monitor_pkg.core.alarms import ALERT, DANGER
from seal_monitor_pkg.core.analyser import SealAnalyser
from seal_monitor_pkg.core.settings import MonitorSettings
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.core.simulation import Series, Simulation

BLOCK_S = 0.01


def monitored_run(p: SealParameters, seconds: float) -> tuple[Series, list, list]:
    """The run in 10 ms blocks, each fed to the monitor core.

    Returns the series, the alarm events and the indicator values after each frame.
    """
    sim = Simulation(p)
    an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
    parts, events, values, t = [], [], [], 0.0
    k = 0
    while t < seconds - 1e-9:
        k += 1
        t = k * BLOCK_S
        s = sim.advance(t)
        parts.append(s)
        for kind, channels, rows in frame_series(s, sim.sample_rate).feeds(
            ("tilt", "film", "contact")
        ):
            events += an.feed(kind, channels, rows)
        values.append((t, dict(an.values)))
    return Series.concatenate(parts), events, values


def first_t(t: np.ndarray, mask: np.ndarray) -> float:
    i = np.flatnonzero(mask)
    return float(t[i[0]]) if i.size else math.inf


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--fidelity", default="live")
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    print(
        "| preset (hydrostatic_model) | first WARN: t (s), indicators | first ERROR: t (s), "
        "indicators | first F > 1 N (s) | first F > 1 kN (s) | first u_z > 10 C0 (s) | "
        "lead WARN -> 1 kN: rev / ms | lead ERROR -> 1 kN: rev / ms | "
        "lead WARN -> u_z > 10 C0: rev / ms | before WARN: film_margin min, nonsync max, "
        "poincare_scatter max |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name in ("set1_flat_face_paper", "set1_flat_face"):
        p = SealParameters.from_file(preset_path(name), {"fidelity": args.fidelity})
        s, events, values = monitored_run(p, args.seconds)
        rev = 2 * math.pi / p.shaft_speed

        def first_alarm(level: int, events: list = events) -> tuple[float, str]:
            hits = [e for e in events if e.level >= level and e.previous < level]
            if not hits:
                return math.inf, "-"
            t0 = min(e.t for e in hits)
            names = sorted({e.indicator for e in hits if e.t == t0})
            return t0, ", ".join(names)

        t_warn, w_names = first_alarm(ALERT)
        t_err, e_names = first_alarm(DANGER)
        t_1n = first_t(s.t, s.contact_f_z > 1.0)
        t_1kn = first_t(s.t, s.contact_f_z > 1e3)
        t_lift = first_t(s.t, s.u_z > 10 * p.clearance)

        def lead(t_event: float, t_alarm: float, rev: float = rev) -> str:
            if not (math.isfinite(t_event) and math.isfinite(t_alarm)):
                return "-"
            d = t_event - t_alarm
            return f"{d / rev:+.1f} / {1e3 * d:+.1f}"

        before = [v for t, v in values if t < t_warn - 1e-9]

        def extreme(key: str, fn=max, before: list = before) -> str:
            vals = [v[key] for v in before if math.isfinite(v.get(key, math.nan))]
            return f"{fn(vals):.3g}" if vals else "-"

        print(
            f"| {name} ({p.hydrostatic_model}) | {t_warn:.3f}, {w_names} | {t_err:.3f}, {e_names} "
            f"| {t_1n:.4f} | {t_1kn:.4f} | {t_lift:.4f} | {lead(t_1kn, t_warn)} | "
            f"{lead(t_1kn, t_err)} | {lead(t_lift, t_warn)} | "
            f"{extreme('film_margin', min)}, {extreme('nonsync_fraction')}, "
            f"{extreme('poincare_scatter')} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
