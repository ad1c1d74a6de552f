"""The monitor core alone on a recorded stream: how many times real time, and where it goes.

    .venv/bin/python bench/bench_monitor_core.py [--config set2_heavy_contact] [--seconds 20] \
        [--repeats 5] [--profile]

The simulator's blocks (10 ms, ``live``) are formed first (frame_series, as the node sends
them); then a new :class:`SealAnalyser` takes every block of the run, in one process, on one
core, ``--repeats`` times. Printed: CPU time per 10 ms frame and the multiple of real time (rig
time over CPU time of the analysis), median and range; the baseline in the same process is the
same stream through the analyser with the order tracker that re-reads its whole order-domain
buffer every frame (:class:`~seal_monitor_pkg.core.tracking.BufferSpectra`), so the ratio is
that of the spectra alone. ``--profile``: cProfile's top functions of one pass.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))


def blocks(config: str, seconds: float) -> tuple[list, object]:
    from seal_sim_pkg.core.params import SealParameters, preset_path
    from seal_sim_pkg.core.rig import frame_series
    from seal_sim_pkg.core.simulation import Simulation

    p = SealParameters.from_file(preset_path(config), {"fidelity": "live"})
    sim = Simulation(p)
    feeds = []
    for k in range(1, round(seconds / 0.01) + 1):
        s = sim.advance(k * 0.01)
        feeds += list(frame_series(s, sim.sample_rate).feeds(("tilt", "film", "contact")))
    return feeds, p


def one_pass(feeds: list, p: object, tracker: str) -> tuple[float, object]:
    from seal_monitor_pkg.core.analyser import SealAnalyser
    from seal_monitor_pkg.core.settings import MonitorSettings

    an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
    if tracker == "buffer":
        from seal_monitor_pkg.core.tracking import BufferSpectra

        an.tracker = BufferSpectra(an.settings)
    c0 = time.process_time()
    for kind, channels, rows in feeds:
        an.feed(kind, channels, rows)
    return time.process_time() - c0, an


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="set2_heavy_contact")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    a = ap.parse_args()
    feeds, p = blocks(a.config, a.seconds)
    n_frames = len(feeds) // 3
    one_pass(feeds[:300], p, "segments")  # warm-up (caches of layouts, imports)
    one_pass(feeds[:300], p, "buffer")
    cpu: dict[str, list[float]] = {"segments": [], "buffer": []}
    for _ in range(a.repeats):  # interleaved: the load changes alike for both
        for tracker in cpu:
            cpu[tracker].append(one_pass(feeds, p, tracker)[0])
    print(f"{a.config}, {a.seconds:g} s of rig time, {n_frames} frames, {a.repeats} repeats")
    for tracker, values in cpu.items():
        med = statistics.median(values)
        print(
            f"  {tracker:8s}: {1e3 * med / n_frames:.3f} ms CPU a frame "
            f"[{1e3 * min(values) / n_frames:.3f}-{1e3 * max(values) / n_frames:.3f}], "
            f"x{a.seconds / med:.1f} real time [{a.seconds / max(values):.1f}-"
            f"{a.seconds / min(values):.1f}]"
        )
    print(
        "  buffer / segments (CPU): "
        f"{statistics.median(cpu['buffer']) / statistics.median(cpu['segments']):.2f}"
    )
    if a.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        one_pass(feeds, p, "segments")
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    return 0


if __name__ == "__main__":
    sys.exit(main())
