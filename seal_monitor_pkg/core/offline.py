"""Offline analysis of recorded rig runs (rosbag2 bags read with ``rosbags``; no ROS needed).

:func:`analyze_bag` runs the monitor core over a bag's block streams in recorded order,
exactly as the live monitor does (frame logic, data time), and returns the time series,
the alarm events, the spectra over time (for the waterfall) and the live monitor's
events recorded on ``/seal/contact_alarm``. :func:`run_summary` turns that into the
``summary.json`` figures; seal_monitor_pkg.report draws the report.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from seal_sim_pkg.core.analysis import distinct_fraction, spectrum_peaks
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N, SIMULATOR_HARDWARE_ID
from seal_sim_pkg.interface.files import config_dir, output_dir
from seal_sim_pkg.interface.seal import parse_seal_values

from .alarms import LEVEL_NAMES, STALE
from .analyser import SealAnalyser
from .bag import BagRun, read_bag
from .report import write_report
from .settings import (
    INDICATORS,
    NODE_ONLY_PARAMETERS,
    MonitorSettings,
    SettingsError,
    load_monitor_file,
)

__all__ = [
    "BagRun",
    "analyze_bag",
    "analyze_to_dir",
    "live_alarm_events",
    "offline_alarm_events",
    "read_bag",
    "run_summary",
    "settings_for",
]


def settings_for(
    run: BagRun, monitor_config: Path | None = None, overrides: dict[str, Any] | None = None
) -> MonitorSettings:
    """Monitor settings for a bag: the config file, the seal's sigma and C0, then ``overrides``.

    The config file defaults to config/monitor.yaml. Sigma and C0 (the film margin's unit and
    the clearance), with the dam and probe geometry where recorded, are those the live monitor
    reported in the bag (so that the analysis reproduces its events), else those the simulator
    reported (the seal's own), else sigma and C0 must
    come with ``overrides``: a :class:`SettingsError` says so rather than analysing the seal
    with another seal's sigma.
    """
    flat = load_monitor_file(monitor_config or (config_dir() / "monitor.yaml"))
    flat = {k: v for k, v in flat.items() if k not in NODE_ONLY_PARAMETERS}
    seal = recorded_seal(run)
    if seal is None and not {"surface_sigma", "clearance"} <= set(overrides or {}):
        raise SettingsError(
            "the bag records neither the monitor's nor the simulator's surface_sigma and "
            "clearance: give them, e.g. --set surface_sigma=7e-7 --set clearance=5e-6"
        )
    if seal is not None:
        flat.update(seal)
    flat.update(overrides or {})
    return MonitorSettings.from_flat(flat)


def recorded_seal(run: BagRun) -> dict[str, Any] | None:
    """The seal's shared parameters as the live monitor, else the simulator, reported them.

    A dict with at least ``surface_sigma`` and ``clearance`` (m), and the dam and probe geometry
    when the bag has them; None when the bag reports neither.
    """
    sources = [a["values"] for a in run.alarms]
    sources += [d["values"] for d in run.diagnostics if d["hardware_id"] == SIMULATOR_HARDWARE_ID]
    for values in sources:
        seal = parse_seal_values(values)
        if "surface_sigma" in seal and "clearance" in seal:
            return seal
    return None


def analyze_bag(
    run: BagRun, settings: MonitorSettings, waterfall_every_s: float = 0.05
) -> dict[str, Any]:
    """Feed the bag's blocks to the monitor core in recorded order; collect events and spectra."""
    an = SealAnalyser(settings, use_contact_channel="contact" in run.blocks)
    waterfall_t: list[float] = []
    waterfall: list[np.ndarray] = []
    orders = None
    next_w = -math.inf
    for kind, i in run.order:
        channels, rows = run.blocks[kind][i]
        an.feed(kind, channels, rows)
        sp = an.spectrum
        if sp is not None and sp.t >= next_w:
            next_w = sp.t + waterfall_every_s
            sel = sp.orders <= settings.max_order + 1e-9
            orders = sp.orders[sel]
            waterfall_t.append(sp.t)
            waterfall.append(np.hypot(sp.gamma_xi[sel], sp.gamma_eta[sel]) / math.sqrt(2.0))
    return {
        "analyser": an,
        "waterfall_t": np.array(waterfall_t),
        "waterfall_orders": orders if orders is not None else np.empty(0),
        "waterfall": np.array(waterfall) if waterfall else np.empty((0, 0)),
    }


def offline_alarm_events(an: SealAnalyser) -> list[dict[str, Any]]:
    """Overall level changes of the offline analysis (the first 'no data yet' STALE dropped)."""
    out = []
    for t, level, _previous, msg in an.overall_events:
        out.append({"level": LEVEL_NAMES[level], "data_time_s": float(t), "message": msg})
    return out


def live_alarm_events(run: BagRun, include_stalls: bool = False) -> list[dict[str, Any]]:
    """Level changes of the live monitor, from the recorded /seal/contact_alarm.

    The start-up "no data yet" STALE is dropped; so are, unless ``include_stalls``, the
    STALE states of a stalled stream ("no data for ..."): they come from the wall clock
    (e.g. the end of the run), not from the data, and no offline analysis can have them.
    """
    out, prev = [], None
    for a in run.alarms:
        lvl = a["level"]
        if lvl == STALE and a["message"].startswith("no data") and not include_stalls:
            continue
        if lvl == prev:
            continue
        prev = lvl
        v = a["values"]
        out.append(
            {
                "level": LEVEL_NAMES[lvl],
                "data_time_s": float(v.get("data_time_s", "nan")),
                "onset_time_s": float(v.get("onset_time_s", "nan")),
                "message": a["message"],
            }
        )
    return out


def run_summary(run: BagRun, settings: MonitorSettings, result: dict[str, Any]) -> dict[str, Any]:
    """summary.json figures of a recorded run (SI; steady window = the second half)."""
    an: SealAnalyser = result["analyser"]
    _, tilt = run.series("tilt")
    fc, film = run.series("film")
    cc, contact = run.series("contact")
    out: dict[str, Any] = {
        "bag": {
            "storage": run.storage,
            "version": run.version,
            "damaged": run.damaged,
            "undecodable_messages": run.undecodable,
            "topics": {
                k: {"msgtype": v["msgtype"], "count": v["count"]} for k, v in run.topics.items()
            },
        },
        "monitor_settings": {
            "surface_sigma": settings.surface_sigma,
            "clearance": settings.clearance,
        },
        "samples": int(tilt.shape[0]),
    }
    if tilt.shape[0] < 4:
        out["note"] = "no block data in the bag"
        return out
    t = tilt[:, 0]
    t0, t1 = float(t[0]), float(t[-1])
    out["data_time_span_s"] = [t0, t1]
    lo = 0.5 * (t0 + t1)
    out["steady_window_s"] = [lo, t1]
    h = film[:, fc.index("h_min")]
    sel_f = film[:, 0] >= lo
    c0, sig = settings.clearance, settings.surface_sigma
    out["h_min_over_C0"] = {"min": float(h[sel_f].min() / c0), "max": float(h[sel_f].max() / c0)}
    out["h_min_over_sigma_min"] = float(h[sel_f].min() / sig)
    if contact.size:
        f = contact[:, cc.index("f_z")]
        sel_c = contact[:, 0] >= lo
        out["contact_force_max_N"] = float(f[sel_c].max())
        out["contact_time_fraction"] = float(np.mean(f[sel_c] > CONTACT_FORCE_THRESHOLD_N))
        over = np.flatnonzero(f > CONTACT_FORCE_THRESHOLD_N)
        out["contact_onset_s"] = float(contact[over[0], 0]) if over.size else None
    sp = an.spectrum
    if sp is not None:
        out["spectrum_peaks"] = spectrum_peaks(sp.orders, sp.gamma_xi)
    pts = an.poincare_points()
    if len(pts):
        out["poincare"] = {
            "points": pts.tolist(),
            "distinct_fraction": distinct_fraction(pts, scale=an.orbit_size()),
        }
    out["indicators_final"] = {k: an.values.get(k) for k in INDICATORS}
    out["alarm_events"] = offline_alarm_events(an)
    out["indicator_events"] = [
        {
            "indicator": e.indicator,
            "level": LEVEL_NAMES[e.level],
            "data_time_s": e.t,
            "onset_time_s": e.onset_t,
            "reason": e.reason,
        }
        for e in an.events
    ]
    out["live_alarm_events"] = live_alarm_events(run)
    out["live_alarm_events_with_stalls"] = live_alarm_events(run, include_stalls=True)
    return out


def analyze_to_dir(
    bag: str | Path,
    out_dir: str | Path,
    monitor_config: Path | None = None,
    overrides: dict[str, Any] | None = None,
    title: str = "",
    timeline: str = "offline",
) -> dict[str, Any]:
    """``seal-rig analyze``: the monitor core over a bag -> DIR/summary.json and the report.

    ``timeline``: the events the report draws, the offline analysis's (``offline``) or those the
    live monitor published, recorded in the bag (``live``; a scenario's verdict is about them).
    """
    out = output_dir(out_dir)
    run = read_bag(bag)
    settings = settings_for(run, monitor_config, overrides)
    result = analyze_bag(run, settings)
    summary = run_summary(run, settings, result)
    summary["bag_damaged"] = run.damaged
    summary["timeline"] = timeline
    summary["report"] = [str(p) for p in write_report(run, settings, result, summary, out, title)]
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    return summary
