"""The report of a long recording: time and peak memory of `seal-rig analyze` on a long bag.

    .venv/bin/python bench/long_report.py write --seconds 3600 --bag /tmp/long_bag
    .venv/bin/python bench/long_report.py measure --bag /tmp/long_bag [--baseline-tree DIR] \
        [--short-bag /tmp/short_bag]
    .venv/bin/python bench/long_report.py alternate --bag /tmp/bag --baseline-tree DIR [--repeats 3]
    .venv/bin/python bench/long_report.py frames --bag /tmp/long_bag [--tree DIR]
    .venv/bin/python bench/long_report.py processes --bag /tmp/long_bag
    .venv/bin/python bench/long_report.py recording --bag /tmp/long_bag [--repeats 5]

``write`` records a bag the way the rig does, without ROS nodes: set 2 (heavy contact) at live
fidelity, 10 ms blocks of the three streams, the simulator's /diagnostics and a monitor-style
/seal/contact_alarm heartbeat (with the seal's sigma and C0) once per second of rig time, in
split files of 1 s written by the recorder's own writer (seal_sim_pkg.ros.recorder_node:
SegmentedBagWriter, so the bag has the structure of a recorded one).

``measure`` runs `seal-rig analyze BAG` as a process and prints its wall and CPU time (os.wait4),
their ratio to the bag's rig time and its peak memory (ru_maxrss of the child). With
``--baseline-tree`` it first runs the same command from another source tree (e.g. the tree before
streaming, from `git archive`) on the bag, for the ratio of the two in one session;
``--baseline-bag`` gives it a shorter bag when the baseline cannot hold the long one in memory
(this tree is then run on that bag too). ``--short-bag`` runs each tree on a shorter bag as well
and prints the wall and CPU time per 10 ms frame that the longer bag adds (what a long recording
costs per frame, without the fixed cost of imports, pre-scans and figures).

``alternate`` runs `seal-rig analyze BAG` from ``--baseline-tree`` and from this tree, once each
to warm their caches, then alternated ``--repeats`` times, and prints the medians of wall, CPU
and peak memory and the ratio of the walls.

``processes`` runs the analysis beside a reader process (seal_monitor_pkg.core.reader) in this
process and prints the CPU per frame of each process and where the frames were checked (the
check stages run in the reader; a tree before them formed checks ahead, and says how many
frames took them).

``recording`` writes the report's ``recording.rrd`` of the bag in this process, the blocks read
from their CDR bytes (as it does) and through rosbags' deserialiser (as it did), alternated, and
prints the CPU time of each and their ratio.

``frames`` runs the analysis loop of `seal-rig analyze` in this process (from ``--tree``, default
this one) and prints its CPU time per frame split into reading the bag, the monitor core (the
analyser's ``feed``), the run digest and the waterfall: the analysis in one process, as bags
below the reader process's size are read (seal_monitor_pkg.core.reader).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))
sys.path.insert(0, os.path.dirname(__file__))
from timed import timed_run

REPO = Path(__file__).resolve().parents[1]


def write(seconds: float, bag: Path, config: str) -> None:
    from rosbags.typesys import Stores, get_typestore

    from seal_monitor_pkg.core.bag import serialize_block
    from seal_sim_pkg.core.params import SealParameters, preset_path
    from seal_sim_pkg.core.rig import frame_series
    from seal_sim_pkg.core.simulation import Simulation
    from seal_sim_pkg.interface.contract import (
        CONTACT_CHANNELS,
        MONITOR_HARDWARE_ID,
        SIMULATOR_HARDWARE_ID,
        TILT_CHANNELS,
        TOPIC_ALARM,
        TOPIC_CONTACT,
        TOPIC_DIAGNOSTICS,
        TOPIC_FILM,
        TOPIC_TILT,
        TOPIC_TYPES,
        absolute,
        film_channels,
    )
    from seal_sim_pkg.ros.recorder_node import SegmentedBagWriter

    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    p = SealParameters.from_file(preset_path(config), {"fidelity": "live"})
    sim = Simulation(p)
    w = SegmentedBagWriter(bag)
    topics = [absolute(x) for x in (TOPIC_TILT, TOPIC_FILM, TOPIC_CONTACT, TOPIC_ALARM)]
    for topic in [*topics, TOPIC_DIAGNOSTICS]:
        w.add_topic(topic, TOPIC_TYPES[topic], [])
    fch = film_channels(3)
    kv = t["diagnostic_msgs/msg/KeyValue"]
    seal = [kv("surface_sigma_m", repr(p.surface_sigma)), kv("clearance_m", repr(p.clearance))]

    def status(name: str, hw: str, values: list) -> object:
        return t["diagnostic_msgs/msg/DiagnosticStatus"](
            level=0, name=name, message="ok", hardware_id=hw, values=values
        )

    def stamp(s: float) -> object:
        return t["builtin_interfaces/msg/Time"](sec=int(s), nanosec=int((s % 1.0) * 1e9))

    t0 = time.perf_counter()
    blocks = round(seconds / 0.01)
    split: list[tuple[str, int, bytes]] = []
    for k in range(1, blocks + 1):
        s = sim.advance(k * 0.01)
        ns = round(k * 0.01 * 1e9)
        b = frame_series(s, sim.sample_rate)
        split += [
            (topics[0], ns, serialize_block(store, TILT_CHANNELS, b.tilt)),
            (topics[1], ns, serialize_block(store, fch, b.film)),
            (topics[2], ns, serialize_block(store, CONTACT_CHANNELS, b.contact)),
        ]
        if k % 100 == 0:  # once per second: heartbeats, then the split file
            alarm = status("seal contact", MONITOR_HARDWARE_ID, seal)
            raw = store.serialize_cdr(alarm, "diagnostic_msgs/msg/DiagnosticStatus")
            split.append((topics[3], ns, bytes(raw)))
            header = t["std_msgs/msg/Header"](stamp=stamp(k * 0.01), frame_id="")
            diag = t["diagnostic_msgs/msg/DiagnosticArray"](
                header=header, status=[status("simulator", SIMULATOR_HARDWARE_ID, seal)]
            )
            raw = store.serialize_cdr(diag, "diagnostic_msgs/msg/DiagnosticArray")
            split.append((TOPIC_DIAGNOSTICS, ns, bytes(raw)))
            w.write_segment(split)
            split = []
            if k % 6000 == 0:
                el = time.perf_counter() - t0
                print(f"  {k * 0.01:7.0f} s of rig time written, {el:6.0f} s", flush=True)
    w.write_segment(split)
    size = sum(f.stat().st_size for f in bag.iterdir()) / 1e9
    print(f"wrote {seconds:g} s of {config} (live) to {bag}: {size:.2f} GB, {len(w.files)} splits")


def measure(bag: Path, tree: Path, out: Path) -> tuple[float, float, float]:
    """Wall time (s), CPU time (s) and peak memory (MB) of `seal-rig analyze` run from ``tree``."""
    cmd = [sys.executable, "-m", "seal_sim_pkg.app.cli", "analyze", str(bag), "--out", str(out)]
    return tuple(timed_run(cmd, tree))


def frames(bag: Path) -> None:
    """CPU per frame of the parts of `seal-rig analyze`'s loop (offline._analyze), in process."""
    from seal_monitor_pkg.core import offline
    from seal_monitor_pkg.core.analyser import SealAnalyser
    from seal_monitor_pkg.core.bag import BagRun, RunDigest, has_block, scan_bag, tilt_span

    pc = time.process_time
    t0 = pc()
    settings = offline.settings_for(offline.scan_seal_reports(bag))
    span = tilt_span(bag)
    assert span is not None
    from seal_monitor_pkg.core import bag as bag_module

    # a tree of before has it in offline
    bin_samples = getattr(bag_module, "bin_samples", None) or offline._bin_samples
    bins = bin_samples(span.dt, span.shaft_speed, span.t_last - span.t_first)
    digest = RunDigest(0.5 * (span.t_first + span.t_last), bins)
    an = SealAnalyser(settings, use_contact_channel=has_block(bag, "contact"))
    wf = offline._Waterfall(0.05)
    reuse = hasattr(an, "last_block_problem")  # a tree whose digest takes the analyser's verdict
    acc = dict.fromkeys(("read", "monitor core", "digest", "waterfall"), 0.0)
    blocks = iter(scan_bag(bag, BagRun(), keep_diagnostics=False))
    t1 = pc()
    while True:
        a = pc()
        item = next(blocks, None)
        if item is None:
            break
        b = pc()
        an.feed(*item)
        c = pc()
        if reuse:
            digest.add(*item, an.last_block_problem)
        else:
            digest.add(*item)
        d = pc()
        wf.offer(an, settings.max_order)
        acc["read"] += b - a
        acc["monitor core"] += c - b
        acc["digest"] += d - c
        acc["waterfall"] += pc() - d
    n = max(an.frames, 1)
    parts = ", ".join(f"{k} {1e3 * v / n:.3f}" for k, v in acc.items())
    total = sum(acc.values())
    print(
        f"{n} frames; CPU ms per frame: {parts}; all {1e3 * total / n:.3f} "
        f"({100 * total / n / 0.01:.1f} % of rig time); set-up {t1 - t0:.2f} s; "
        f"load {os.getloadavg()[0]:.2f}"
    )


def processes(bag: Path) -> None:
    """The analysis beside a reader process, in this process: the CPU of each per frame."""
    import resource

    from seal_monitor_pkg.core import offline
    from seal_monitor_pkg.core.bag import BagRun

    settings = offline.settings_for(offline.scan_seal_reports(bag))
    run = BagRun()
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    w0, c0 = time.perf_counter(), time.process_time()
    result = offline.analyze_stream(bag, settings, run, reader_process=True)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    reader = (after.ru_utime + after.ru_stime) - (children.ru_utime + children.ru_stime)
    an = result["analyser"]
    n = max(an.frames, 1)
    if hasattr(an, "frames_ahead"):  # a tree before the pipeline: checks formed ahead, taken
        where = f"checks taken from the reader: data quality {an.frames_ahead}, probes "
        where += f"{an.probes_ahead}"
    else:  # the check stages ran in the reader: the analyser's process ran none of them
        where = f"frames checked in the reader {an.frames}, in the analyser's {an.checks.frames}"
    print(
        f"{an.frames} frames: {wall:.2f} s wall ({1e3 * wall / n:.3f} ms a frame, "
        f"{100 * wall / n / 0.01:.1f} % of rig time); CPU ms per frame: analyser's process "
        f"{1e3 * cpu / n:.3f}, reader process {1e3 * reader / n:.3f}; {where}; "
        f"load {os.getloadavg()[0]:.2f}"
    )


def recording(bag: Path, repeats: int) -> None:
    """The report's Rerun recording of ``bag``: blocks from their bytes against rosbags' way."""
    import statistics
    import tempfile

    from seal_sim_pkg.interface import recording as rec

    out = tempfile.mkdtemp(prefix="long_report_rrd_")
    read = rec.block_from_cdr
    cpu: dict[str, list[float]] = {"from the bytes": [], "rosbags": []}
    rec.write_recording(bag, out, {"timeline": "offline"})  # imports and caches warm
    for i in range(repeats):
        for mode in list(cpu) if i % 2 == 0 else list(cpu)[::-1]:
            rec.block_from_cdr = read if mode == "from the bytes" else lambda raw: None
            t = time.process_time()
            rec.write_recording(bag, out, {"timeline": "offline"})
            cpu[mode].append(time.process_time() - t)
    rec.block_from_cdr = read
    med = {k: statistics.median(v) for k, v in cpu.items()}
    for k, v in cpu.items():
        print(f"recording.rrd, blocks {k}: {med[k]:.3f} s CPU [{min(v):.3f}-{max(v):.3f}]")
    print(
        f"from the bytes / rosbags: {med['from the bytes'] / med['rosbags']:.3f} "
        f"(medians of {repeats}, {rig_seconds(bag):.0f} s bag); load {os.getloadavg()[0]:.2f}"
    )


def alternate(bag: Path, baseline: Path, repeats: int, out: Path) -> None:
    """`seal-rig analyze BAG` from ``baseline`` and from this tree, alternated."""
    import statistics

    trees = {"baseline": baseline, "this tree": REPO}
    for name, tree in trees.items():  # caches (numba's, the bytecode) warm
        measure(bag, tree, out.with_name(f"{out.name}_{name.replace(' ', '_')}"))
    got: dict[str, list[tuple[float, float, float]]] = {k: [] for k in trees}
    for i in range(repeats):
        for name in list(trees) if i % 2 == 0 else list(trees)[::-1]:
            dest = out.with_name(f"{out.name}_{name.replace(' ', '_')}")
            got[name].append(measure(bag, trees[name], dest))
    for name, runs in got.items():
        wall, cpu, mb = (statistics.median(r[k] for r in runs) for k in range(3))
        walls = ", ".join(f"{r[0]:.2f}" for r in runs)
        print(f"{name}: {wall:.2f} s wall [{walls}], {cpu:.2f} s CPU, peak memory {mb:.0f} MB")
    ratio = statistics.median(r[0] for r in got["this tree"]) / statistics.median(
        r[0] for r in got["baseline"]
    )
    print(
        f"this tree / baseline (wall): {ratio:.3f} ({rig_seconds(bag):.0f} s bag, medians of "
        f"{repeats}); load {os.getloadavg()[0]:.2f}"
    )


def rig_seconds(bag: Path) -> float:
    import yaml

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    return float(info["duration"]["nanoseconds"]) * 1e-9


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write")
    w.add_argument("--seconds", type=float, default=3600.0)
    w.add_argument("--bag", type=Path, required=True)
    w.add_argument("--config", default="set2_heavy_contact")
    m = sub.add_parser("measure")
    m.add_argument("--bag", type=Path, required=True)
    m.add_argument("--baseline-tree", type=Path, default=None)
    m.add_argument("--baseline-bag", type=Path, default=None)
    m.add_argument("--short-bag", type=Path, default=None)
    m.add_argument("--out", type=Path, default=Path("/tmp/long_report_out"))
    f = sub.add_parser("frames")
    f.add_argument("--bag", type=Path, required=True)
    f.add_argument("--tree", type=Path, default=None)
    pr = sub.add_parser("processes")
    pr.add_argument("--bag", type=Path, required=True)
    al = sub.add_parser("alternate")
    al.add_argument("--bag", type=Path, required=True)
    al.add_argument("--baseline-tree", type=Path, required=True)
    al.add_argument("--repeats", type=int, default=3)
    al.add_argument("--out", type=Path, default=Path("/tmp/long_report_out"))
    rr = sub.add_parser("recording")
    rr.add_argument("--bag", type=Path, required=True)
    rr.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    if a.cmd == "write":
        write(a.seconds, a.bag, a.config)
        return 0
    if a.cmd == "frames":
        if a.tree is not None:  # its packages first (none is imported yet)
            sys.path.insert(0, str(a.tree.resolve()))
        frames(a.bag)
        return 0
    if a.cmd == "recording":
        recording(a.bag, a.repeats)
        return 0
    if a.cmd == "alternate":
        alternate(a.bag, a.baseline_tree, a.repeats, a.out)
        return 0
    if a.cmd == "processes":
        processes(a.bag)
        return 0
    print(f"# load: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")

    def show(label: str, bag: Path, wall: float, cpu: float, mb: float) -> None:
        rig = rig_seconds(bag)
        size = sum(f.stat().st_size for f in bag.iterdir()) / 1e9
        print(
            f"{label}: {rig:.0f} s bag ({size:.2f} GB), analyze {wall:.1f} s wall "
            f"({100 * wall / rig:.1f} % of rig time), {cpu:.1f} s CPU ({100 * cpu / rig:.1f} %), "
            f"peak memory {mb:.0f} MB; load {os.getloadavg()[0]:.2f}",
            flush=True,
        )

    def per_frame(label: str, tree: Path, wall_long: float, cpu_long: float, out: Path) -> None:
        short = a.short_bag
        wall_short, cpu_short, _ = measure(short, tree, out.with_name(out.name + "_shortbag"))
        frames = (rig_seconds(a.bag) - rig_seconds(short)) / 0.01
        ms = 1e3 * (cpu_long - cpu_short) / frames
        ms_wall = 1e3 * (wall_long - wall_short) / frames
        print(
            f"{label}: {ms_wall:.3f} ms wall, {ms:.3f} ms CPU per 10 ms frame "
            f"({ms_wall / 10 * 100:.1f} %, {ms / 10 * 100:.1f} % of rig time) that "
            f"the {rig_seconds(a.bag):.0f} s bag adds to the {rig_seconds(short):.0f} s one "
            f"({wall_short:.1f} s wall, {cpu_short:.1f} s CPU); load {os.getloadavg()[0]:.2f}",
            flush=True,
        )

    if a.baseline_tree is not None:
        bbag = a.baseline_bag or a.bag
        out = a.out.with_name(a.out.name + "_baseline")
        wall, cpu, _ = result = measure(bbag, a.baseline_tree, out)
        show(f"baseline ({a.baseline_tree})", bbag, *result)
        if a.short_bag is not None and a.baseline_bag is None:
            per_frame("baseline", a.baseline_tree, wall, cpu, out)
        if a.baseline_bag is not None:
            out = a.out.with_name(a.out.name + "_short")
            show("this tree, same bag", bbag, *measure(bbag, REPO, out))
    wall, cpu, _ = result = measure(a.bag, REPO, a.out)
    show("this tree", a.bag, *result)
    if a.short_bag is not None:
        per_frame("this tree", REPO, wall, cpu, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
