"""The monitor core alone on a recorded stream: how many times real time, and where it goes.

    .venv/bin/python bench/bench_monitor_core.py [--config set2_heavy_contact] [--seconds 20] \
        [--repeats 5] [--profile] [--stages] [--baseline-tree DIR]

The simulator's blocks (10 ms, ``live``) are formed first (frame_series, as the node sends
them); then a new :class:`SealAnalyser` takes every block of the run, in one process, on one
core, ``--repeats`` times. Printed: CPU time per 10 ms frame and the multiple of real time (rig
time over CPU time of the analysis), median and range; the baseline in the same process is the
monitor as it is (``frame``: :class:`~seal_monitor_pkg.core.tracking.OrderTracker`, the
spectra formed every frame over the segments ending at the frame), against the spectra formed
as segments complete (``segment``: :class:`~seal_monitor_pkg.core.tracking.SegmentSpectra`),
with how far the second's indicators and alarm events are from the first's.
``--profile``: cProfile's top functions of one pass of the monitor as it is. ``--stages``: the
CPU of each stage of a pass (their methods timed by the thread's CPU clock; nested stages are in
their callers' figures too). ``--baseline-tree DIR``: the monitor of another source tree
(``git archive main | tar -x -C DIR``) loaded into this process beside this one's, the two
alternated on the same blocks (the load changes alike for both), with the ratio and whether their
indicators and alarm events are equal frame by frame.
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
        # every stream, the meters at their own rate (every meter_stride-th sample), as the node
        feeds += list(frame_series(s, sim.sample_rate, sim.meter_stride).feeds())
    return feeds, p


def one_pass(
    feeds: list, p: object, tracker: str, trace: list | None = None, monitor: tuple | None = None
) -> float:
    """CPU s of one pass; ``trace`` gets (data time, indicator values) per frame and events.

    ``monitor``: (SealAnalyser, MonitorSettings) of another tree (:func:`monitor_of`).
    """
    from seal_monitor_pkg.core.analyser import SealAnalyser
    from seal_monitor_pkg.core.settings import MonitorSettings

    if monitor is not None:
        SealAnalyser, MonitorSettings = monitor
    an = SealAnalyser(MonitorSettings(surface_sigma=p.surface_sigma, clearance=p.clearance))
    if tracker == "segment":
        from seal_monitor_pkg.core.tracking import SegmentSpectra

        an.tracker = SegmentSpectra(an.settings)
    c0 = time.process_time()
    if trace is None:
        for kind, channels, rows in feeds:
            an.feed(kind, channels, rows)
        return time.process_time() - c0
    for kind, channels, rows in feeds:
        for ev in an.feed(kind, channels, rows):
            trace.append(("event", ev.indicator, ev.level, ev.t))
        if kind == "contact":
            trace.append(("frame", dict(an.values)))
    return time.process_time() - c0


def deviations(a: list, b: list) -> list[str]:
    """How the second trace's indicators and events differ from the first's."""
    out = []
    fa = [x[1] for x in a if x[0] == "frame"]
    fb = [x[1] for x in b if x[0] == "frame"]
    for name in ("nonsync_fraction", "harmonic_count", "poincare_scatter"):
        d = [
            abs(x[name] - y[name])
            for x, y in zip(fa, fb, strict=False)
            if name in x and name in y and x[name] == x[name] and y[name] == y[name]
        ]
        ref = max((abs(x[name]) for x in fa if name in x and x[name] == x[name]), default=0.0)
        if d:
            out.append(
                f"{name}: largest difference {max(d):.4g} (values up to {ref:.4g}), "
                f"frames differing {sum(v > 1e-12 * max(ref, 1e-300) for v in d)} of {len(d)}"
            )
    ea = [x[1:] for x in a if x[0] == "event"]
    eb = [x[1:] for x in b if x[0] == "event"]
    out.append(f"alarm events: {len(ea)} and {len(eb)}")
    for x, y in zip(ea, eb, strict=False):
        if x != y:
            out.append(
                f"  {x[0]} -> level {x[1]} at {x[2]:.3f} s / {y[0]} -> {y[1]} at {y[2]:.3f} s"
            )
    return out


def monitor_of(tree: str) -> tuple:
    """(SealAnalyser, MonitorSettings) of the source tree ``tree``, beside this tree's.

    Its packages are imported afresh (this tree's modules set aside and put back after), so the
    two trees' classes live in one process; the blocks are formed before, by this tree.
    """
    import importlib

    ours = {n: m for n, m in sys.modules.items() if n.split(".")[0] in PACKAGES}
    for name in ours:
        del sys.modules[name]
    saved = sys.path[:]
    sys.path.insert(0, os.path.abspath(tree))
    try:
        analyser = importlib.import_module("seal_monitor_pkg.core.analyser")
        settings = importlib.import_module("seal_monitor_pkg.core.settings")
        if not analyser.__file__.startswith(os.path.abspath(tree)):
            raise SystemExit(f"--baseline-tree {tree}: its seal_monitor_pkg was not imported")
        return analyser.SealAnalyser, settings.MonitorSettings
    finally:
        sys.path[:] = saved
        for name in [n for n in sys.modules if n.split(".")[0] in PACKAGES]:
            del sys.modules[name]
        sys.modules.update(ours)


PACKAGES = ("seal_monitor_pkg", "seal_sim_pkg")

#: the stages --stages times: (module, class or None, method or function)
STAGES = (
    ("pipeline", "CheckedFrames", "_check"),
    ("checks", "QualityCheck", "check"),
    ("tracking", "ShaftAngle", "track"),
    ("checks", "ProbeCheck", "check"),
    ("meters", "MeterPairing", "add_block"),
    ("meters", "MeterPairing", "_read"),
    ("meters", "MeterPairing", "_torque_rise"),
    ("analyser", "SealAnalyser", "_frame"),
    ("tracking", "OrderTracker", "add"),
    ("tracking", "OrderTracker", "indicators"),
    ("tracking", "OrderTracker", "_poincare_scatter"),
    ("alarm_logic", "AlarmLogic", "update"),
    ("alarm_logic", "AlarmLogic", "update_overall"),
)


def stage_shares(feeds: list, p: object, repeats: int) -> list[tuple[str, float]]:
    """(stage, CPU s a pass) of each of :data:`STAGES`, and the pass itself ("all")."""
    import functools
    import importlib

    spent: dict[str, float] = {}
    clock = time.thread_time

    def timed(name: str, f):
        @functools.wraps(f)
        def run(*args, **kwargs):
            c0 = clock()
            try:
                return f(*args, **kwargs)
            finally:
                spent[name] = spent.get(name, 0.0) + clock() - c0

        return run

    patched = []
    for module, cls, method in STAGES:
        owner = getattr(importlib.import_module(f"seal_monitor_pkg.core.{module}"), cls)
        if method in vars(owner):
            patched.append((owner, method, vars(owner)[method]))
            setattr(owner, method, timed(f"{cls}.{method}", vars(owner)[method]))
    try:
        total = sum(one_pass(feeds, p, "frame") for _ in range(repeats))
    finally:
        for owner, method, f in patched:
            setattr(owner, method, f)
    return [("all", total / repeats)] + [(k, v / repeats) for k, v in spent.items()]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default="set2_heavy_contact")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--profile", action="store_true")
    ap.add_argument("--stages", action="store_true")
    ap.add_argument("--baseline-tree", default=None)
    a = ap.parse_args()
    feeds, p = blocks(a.config, a.seconds)
    n_frames = sum(kind == "tilt" for kind, _, _ in feeds)
    if a.baseline_tree:
        return against_tree(feeds, p, a, n_frames)
    try:
        from seal_monitor_pkg.core.tracking import SegmentSpectra  # noqa: F401
    except ImportError:  # a tree without it (--tree of before): the monitor as it is only
        modes = ["frame"]
    else:
        modes = ["frame", "segment"]
    one_pass(feeds[:300], p, "frame")  # warm-up (caches of layouts, imports)
    if len(modes) > 1:
        one_pass(feeds[:300], p, "segment")
    cpu: dict[str, list[float]] = {m: [] for m in modes}
    for _ in range(a.repeats):  # interleaved: the load changes alike for both
        for tracker in cpu:
            cpu[tracker].append(one_pass(feeds, p, tracker))
    print(f"{a.config}, {a.seconds:g} s of rig time, {n_frames} frames, {a.repeats} repeats")
    for tracker, values in cpu.items():
        med = statistics.median(values)
        print(
            f"  {tracker:8s}: {1e3 * med / n_frames:.3f} ms CPU a frame "
            f"[{1e3 * min(values) / n_frames:.3f}-{1e3 * max(values) / n_frames:.3f}], "
            f"x{a.seconds / med:.1f} real time [{a.seconds / max(values):.1f}-"
            f"{a.seconds / min(values):.1f}]"
        )
    if len(modes) == 1:
        return 0
    print(
        "  segment / frame (CPU): "
        f"{statistics.median(cpu['segment']) / statistics.median(cpu['frame']):.2f}"
    )
    ta: list = []
    tb: list = []
    one_pass(feeds, p, "frame", ta)
    one_pass(feeds, p, "segment", tb)
    print("  segment against frame:")
    for line in deviations(ta, tb):
        print("   ", line)
    if a.profile:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.enable()
        one_pass(feeds, p, "frame")
        prof.disable()
        pstats.Stats(prof).sort_stats("tottime").print_stats(25)
    if a.stages:
        print_stages(feeds, p, a.repeats, n_frames)
    return 0


def print_stages(feeds: list, p: object, repeats: int, n_frames: int) -> None:
    """The CPU of each stage a frame, and its share of the pass (--stages)."""
    shares = stage_shares(feeds, p, repeats)
    total = shares[0][1]
    print("  stages (CPU a frame, share of the pass; nested ones in their callers' too):")
    for name, cpu in sorted(shares, key=lambda kv: -kv[1]):
        print(f"    {name:32s} {1e6 * cpu / n_frames:7.1f} us  {100 * cpu / total:5.1f} %")


def against_tree(feeds: list, p: object, a: argparse.Namespace, n_frames: int) -> int:
    """This tree's monitor against --baseline-tree's, alternated; equal frames or not."""
    other = monitor_of(a.baseline_tree)
    runs = {"baseline": other, "this tree": None}
    for monitor in runs.values():
        one_pass(feeds[:300], p, "frame", monitor=monitor)  # warm-up
    cpu: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(a.repeats):  # interleaved: the load changes alike for both
        for name, monitor in runs.items():
            cpu[name].append(one_pass(feeds, p, "frame", monitor=monitor))
    print(f"{a.config}, {a.seconds:g} s of rig time, {n_frames} frames, {a.repeats} repeats")
    print(f"  baseline: {a.baseline_tree}")
    for name, values in cpu.items():
        med = statistics.median(values)
        print(
            f"  {name:9s}: {1e3 * med / n_frames:.3f} ms CPU a frame "
            f"[{1e3 * min(values) / n_frames:.3f}-{1e3 * max(values) / n_frames:.3f}], "
            f"x{a.seconds / med:.1f} real time"
        )
    ratio = statistics.median(cpu["this tree"]) / statistics.median(cpu["baseline"])
    print(f"  this tree / baseline (CPU, medians): {ratio:.3f}")
    ta: list = []
    tb: list = []
    one_pass(feeds, p, "frame", ta, monitor=other)
    one_pass(feeds, p, "frame", tb)
    same = repr(ta) == repr(tb)
    print(f"  every frame's indicators and the alarm events equal to the bit: {same}")
    if not same:
        for line in deviations(ta, tb):
            print("   ", line)
    if a.stages:
        print_stages(feeds, p, a.repeats, n_frames)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
