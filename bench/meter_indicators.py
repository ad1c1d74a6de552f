"""The meter indicators (torque_rise, temperature_rate) over the scenario catalogue, offline.

    .venv/bin/python bench/meter_indicators.py [--scenarios a,b] [--alert-torque X] ...

For every scenario of config/scenarios (or those named): its seal (preset + ``set``) run offline
(seal_sim_pkg.Simulation in 10 ms chunks, the simulator node's blocks) with its timeline's
operating changes applied at their data times (instrument faults and runner calls left out: they
do not touch the meters), every block fed to the monitor core (SealAnalyser at its defaults with
the seal's sigma and C0, the meter stream included). Per scenario: the largest value of each
meter indicator in frames without contact (true contact: axial asperity force > 1 mN in the
frame, in the 20 revolutions before it or in the 0.05 s after it: the catalogue's scoring, which
takes an alarm that leads the contact by that much for a detection), and in frames with contact;
the first WARN / ERROR of each meter indicator, its latency after the first contact, and its
alarms without contact. This is the table of docs/alarms.md, "The meters".
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_monitor_pkg.core.analyser import SealAnalyser
from seal_monitor_pkg.core.settings import MonitorSettings
from seal_sim_pkg.core.params import PARAMETER_SPECS, SealParameters, preset_path
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.core.scenario import catalogue, load_scenario
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N

METER_INDICATORS = ("torque_rise", "temperature_rate")
GRACE_REVS = 20.0
LEAD_S = 0.05  # an alarm this long before a contact is no false alarm (the catalogue's rule)
BLOCK_S = 0.01


def run_scenario(name: str, monitor: dict[str, float]) -> dict:
    sc = load_scenario(name)
    values = {k: v for k, v in sc.set.items() if k in PARAMETER_SPECS}
    p = SealParameters.from_file(preset_path(sc.preset), values)
    sim = Simulation(p)
    settings = MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance).replace(
        **monitor
    )
    an = SealAnalyser(settings)
    steps = list(sc.schedule)
    t = 0.0
    frames: list[tuple[float, bool, float, dict[str, float]]] = []  # (t_end, contact, rev, values)
    first_contact = None
    cpu0 = time.process_time()
    while t < sc.duration_s - 1e-9:
        while steps and steps[0].at <= t + 1e-12:
            st = steps.pop(0)
            sim.set_controls(**st.set)
        t = min(sc.duration_s, t + BLOCK_S)
        s = sim.advance(t)
        if not len(s):
            continue
        for kind, channels, rows in frame_series(s, sim.sample_rate, sim.meter_stride).feeds():
            an.feed(kind, channels, rows)
        in_contact = bool(s.contact_f_z.max() > CONTACT_FORCE_THRESHOLD_N)
        if in_contact and first_contact is None:
            first_contact = float(s.t[int(np.argmax(s.contact_f_z > CONTACT_FORCE_THRESHOLD_N))])
        rev = 2 * math.pi / max(float(np.mean(s.shaft_speed)), 1.0)
        values = {k: an.values.get(k, math.nan) for k in METER_INDICATORS}
        frames.append((float(s.t[-1]), in_contact, rev, values))
    # near contact, as the catalogue's scoring counts it: from 0.05 s before a contacting frame
    # to GRACE_REVS revolutions after it
    contact_t = [f[0] for f in frames if f[1]]
    per: dict[str, dict[str, float]] = {
        k: {"quiet_max": -math.inf, "contact_max": -math.inf} for k in METER_INDICATORS
    }
    j = 0
    last = -math.inf
    for t_end, in_c, rev, values in frames:
        while j < len(contact_t) and contact_t[j] < t_end:
            last = contact_t[j]
            j += 1
        ahead = j < len(contact_t) and contact_t[j] - t_end <= LEAD_S
        near = in_c or ahead or t_end - last <= GRACE_REVS * rev
        for name, v in values.items():
            if math.isfinite(v):
                key = "contact_max" if near else "quiet_max"
                per[name][key] = max(per[name][key], v)
    events = [e for e in an.events if e.indicator in METER_INDICATORS]
    out = {
        "scenario": sc.name,
        "duration_s": sc.duration_s,
        "first_contact_s": first_contact,
        "cpu_s": time.process_time() - cpu0,
        "per": per,
        "events": [(e.indicator, e.level, e.t) for e in events],
    }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", default="")
    ap.add_argument("--set", action="append", default=[], help="monitor setting NAME=VALUE")
    args = ap.parse_args()
    monitor = {}
    for item in args.set:
        k, v = item.split("=", 1)
        monitor[k] = float(v)
    names = args.scenarios.split(",") if args.scenarios else [p.stem for p in catalogue()]
    print(
        "| scenario | first contact (s) | torque_rise max, no contact / contact | "
        "temperature_rate max (K/s), no contact / contact | meter alarms (indicator level at t) "
        "| CPU s |"
    )
    print("|---|---|---|---|---|---|")
    for name in names:
        r = run_scenario(name, monitor)
        fc = "-" if r["first_contact_s"] is None else f"{r['first_contact_s']:.3f}"

        def fmt(x: float) -> str:
            return "-" if not math.isfinite(x) else f"{x:.3g}"

        tr, te = r["per"]["torque_rise"], r["per"]["temperature_rate"]
        ev = ", ".join(f"{i} {lv} at {t:.2f}" for i, lv, t in r["events"]) or "none"
        print(
            f"| {r['scenario']} | {fc} | {fmt(tr['quiet_max'])} / {fmt(tr['contact_max'])} | "
            f"{fmt(te['quiet_max'])} / {fmt(te['contact_max'])} | {ev} | {r['cpu_s']:.1f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
