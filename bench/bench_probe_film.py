"""Accuracy of the film margin from the proximity probes against the model's h_min, per preset.

The monitor can take the minimum film thickness from the three probe gaps (``film_source:
probes``: the plane through the gaps, over the dam with the known coning) instead of the model's
h_min channel. This runs each preset through the simulation core, feeds the same frames to two
monitor cores (one per source) and prints, per preset, the largest difference of the per-frame
film margin (in sigma and in C0) and whether the two reached the same alarm levels.

    .venv/bin/python bench/bench_probe_film.py [--seconds 1.0]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from seal_monitor_pkg.core.analyser import SealAnalyser
from seal_monitor_pkg.core.settings import MonitorSettings
from seal_sim_pkg.core.params import SealParameters, load_parameter_file
from seal_sim_pkg.core.rig import frame_series
from seal_sim_pkg.core.simulation import Simulation
from seal_sim_pkg.interface.contract import TILT_CHANNELS
from seal_sim_pkg.interface.files import preset_path

PRESETS = (
    "set1_no_contact",
    "set1_light_contact",
    "set2_heavy_contact",
    "set1_flat_face",
    "set1_flat_face_paper",
)
LEVELS = ("OK", "WARN", "ERROR", "STALE")


def compare(preset: str, seconds: float, noise_m: float = 0.0) -> dict[str, float | str]:
    """Both film sources on one preset; ``noise_m``: Gaussian noise on the probes and u_z."""
    p = SealParameters.from_mapping(load_parameter_file(preset_path(preset)))
    sim = Simulation(p)
    monitors = {
        src: SealAnalyser(
            MonitorSettings(
                surface_sigma=p.surface_sigma,
                clearance=p.clearance,
                coning=p.coning,
                inner_radius=p.inner_radius,
                outer_radius=p.outer_radius,
                film_source=src,
            )
        )
        for src in ("h_min", "probes")
    }
    diff_sigma, levels_same, frames, fm_min = 0.0, True, 0, math.inf
    rng = np.random.default_rng(1)
    t = 0.0
    while t < seconds - 1e-9:
        t += 0.01
        s = sim.advance(t)
        b = frame_series(s, sim.sample_rate)
        # the probes' noise (u_z, then the probe gaps), as a bench's probes would read
        b.tilt[:, TILT_CHANNELS.index("u_z")] += noise_m * rng.standard_normal(len(b))
        b.film[:, 2:] += noise_m * rng.standard_normal(s.probes.shape)
        for an in monitors.values():
            for kind, chans, rows in b.feeds(("tilt", "film", "contact")):
                an.feed(kind, chans, rows)
        a, b = monitors["h_min"], monitors["probes"]
        if a.quality == "ok" and b.quality == "ok":
            frames += 1
            fm_min = min(fm_min, a.values["film_margin"])
            diff_sigma = max(diff_sigma, abs(a.values["film_margin"] - b.values["film_margin"]))
        if a.overall_level != b.overall_level and levels_same:
            levels_same = False
            print(f"  {preset} t = {b.t:.3f} s: h_min: {a.overall_message}; probes: {b.quality}")
            print("   ", b.probe_status)
    b = monitors["probes"]
    return {
        "preset": preset,
        "frames": frames,
        "max_diff_sigma": diff_sigma,
        "max_diff_C0": diff_sigma * p.surface_sigma / p.clearance,
        "film_margin_min_sigma": fm_min,
        "same_levels": "yes" if levels_same else "no",
        "final_level": LEVELS[b.overall_level],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1.0, help="rig time per preset (s)")
    ap.add_argument(
        "--noise", type=float, default=2.0e-8, help="probe and u_z noise of the second pass (m)"
    )
    args = ap.parse_args()
    for noise in (0.0, args.noise):
        table(args.seconds, noise)


def table(seconds: float, noise: float) -> None:
    """One pass over the presets."""
    print(
        f"film margin from the probes vs from h_min, {seconds:g} s per preset, "
        f"probe and u_z noise {noise * 1e9:g} nm"
    )
    print(
        f"{'preset':24s} {'frames':>6s} {'max |diff| (sigma)':>19s} {'(C0)':>10s} "
        f"{'min h/sigma':>11s} {'same levels':>11s} {'final':>6s}"
    )
    for preset in PRESETS:
        r = compare(preset, seconds, noise)
        print(
            f"{r['preset']:24s} {r['frames']:6d} {r['max_diff_sigma']:19.3g} "
            f"{r['max_diff_C0']:10.3g} {r['film_margin_min_sigma']:11.3g} "
            f"{r['same_levels']:>11s} {r['final_level']:>6s}"
        )


if __name__ == "__main__":
    main()
