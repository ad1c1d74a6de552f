"""The monitor of two source trees on the same recorded streams and bags: every frame compared.

    .venv/bin/python bench/monitor_equivalence.py capture --tree /tmp/old_tree \\
        --out /tmp/streams.pkl
    .venv/bin/python bench/monitor_equivalence.py compare --old-tree /tmp/old_tree \\
        --streams /tmp/streams.pkl [--bags DIR ...] [--bag-root DIR] [--new-tree DIR]
    .venv/bin/python bench/monitor_equivalence.py store --tree /tmp/old_tree

``capture`` runs the monitor's tests of a tree (the hostile-input, probe, meter, late-block,
lost-block, live-timing, instrument-fault and report cases: tests/test_hostile_monitor.py,
test_monitor_core.py, test_monitor_meters.py, test_monitor_speed_equivalence.py,
test_report_streaming.py, test_instruments.py) under the plugin bench/monitor_capture.py, which
records every SealAnalyser's inputs (constructor, every block fed, every call that changes its
state) as it is made: the recorded streams.

``compare`` replays each stream through the analyser of each tree, in a process of its own
(``replay``: the tree's packages first on the path), and each bag through the tree's offline
analysis (``analyze_stream``, in one process and beside the reader process), recording after
every analysed frame its data time, every indicator, every channel's level and onset, the
overall level, message and data quality, all the status values (counts, probe health), the
spectrum and the Poincare points (digests of their bytes) and the orbit size; and after every
call its result (events, statuses, level changes). Then it prints, per stream and bag, the frames
and calls compared and the first difference, if any: floats are compared bit for bit (NaN equal
to NaN). Exit status 1 when anything differs.

``store`` replays the CI-sized cases of tests/monitor_cases.py (streams formed the same on every
machine) through a tree's analyser and writes their records to tests/data/monitor_frames.json.gz:
the expectations tests/test_monitor_frames.py holds today's analyser to.
"""

from __future__ import annotations

import argparse
import hashlib
import math
import os
import pickle
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
MONITOR_TESTS = (
    "tests/test_hostile_monitor.py",
    "tests/test_monitor_core.py",
    "tests/test_monitor_meters.py",
    "tests/test_monitor_speed_equivalence.py",
    "tests/test_report_streaming.py",
    "tests/test_instruments.py",
)


# ---------------------------------------------------------------------- capture
def capture(tree: Path, out: Path, tests: list[str]) -> int:
    """Run ``tree``'s monitor tests with the capture plugin: the streams into ``out``."""
    env = dict(
        os.environ,
        PYTHONPATH=os.pathsep.join([str(tree), str(HERE)]),
        MONITOR_CAPTURE=str(out),
    )
    cmd = [sys.executable, "-m", "pytest", "-q", "-p", "monitor_capture", "-m", "not ros", *tests]
    print("capture:", " ".join(cmd), f"(in {tree})", flush=True)
    return subprocess.call(cmd, cwd=tree, env=env)


# ---------------------------------------------------------------------- replay (one tree)
def _digest(*arrays: Any) -> str:
    import numpy as np

    h = hashlib.sha1()
    for a in arrays:
        if isinstance(a, np.ndarray):
            h.update(str((a.shape, a.dtype.str)).encode())
            h.update(np.ascontiguousarray(a).tobytes())
        else:
            h.update(repr(a).encode())
    return h.hexdigest()[:16]


def _frame_record(an: Any) -> tuple[Any, ...]:
    sp = an.spectrum
    spectrum = None
    if sp is not None:
        spectrum = _digest(sp.t, sp.orders, sp.gamma_xi, sp.gamma_eta, sp.full_orders, sp.full)
    return (
        an.t,
        dict(an.values),
        {n: (c.level, c.live_level, c.onset_t, c.value) for n, c in an.channels.items()},
        (an.overall_level, an.overall_message, an.quality),
        dict(an.status().values),
        dict(an.probe_status),
        spectrum,
        _digest(an.poincare_points()),
        an.orbit_size(),
    )


def _events(events: Any) -> list[tuple[Any, ...]]:
    return [(e.t, e.indicator, e.level, e.previous, e.onset_t, e.value, e.reason) for e in events]


def _result(value: Any) -> Any:
    """A call's result as plain values (events, statuses)."""
    if value is None or isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list):
        return [_result(v) for v in value]
    if hasattr(value, "indicator"):  # an AlarmEvent
        return _events([value])[0]
    if hasattr(value, "level") and hasattr(value, "values"):  # a Status
        return (value.level, value.message, value.t, dict(value.values))
    return repr(value)


def _recording_class(base: type) -> type:
    """``base`` recording a frame record after every analysed frame (into ``self.frames_seen``)."""

    class Recording(base):  # type: ignore[misc, valid-type]
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            self.frames_seen: list[tuple[Any, ...]] = []
            super().__init__(*args, **kwargs)
            if hasattr(self, "on_frame"):  # a tree with the observer hook
                self.on_frame = lambda an: an.frames_seen.append(_frame_record(an))

        if not hasattr(base, "analyse"):  # a tree before it: its frame method

            def _frame(self, *args: Any) -> Any:
                out = super()._frame(*args)
                self.frames_seen.append(_frame_record(self))
                return out

    return Recording


def _final(an: Any) -> dict[str, Any]:
    return {
        "overall_events": list(an.overall_events),
        "events": _events(an.events),
        "frames": an.frames,
        "frames_incomplete": an.frames_incomplete,
        "late_blocks": an.late_blocks,
        "clock_faults": an.clock_faults,
        "unusable": dict(an.unusable),
        "revolutions": an.revolutions,
        "data_gaps": an.data_gaps,
        "samples_missing": an.samples_missing,
        "meter_blocks": getattr(an, "meter_blocks", None),
        "status": _result(an.status()),
    }


def _replay_stream(stream: dict[str, Any]) -> dict[str, Any]:
    from seal_monitor_pkg.core import analyser

    an = _recording_class(analyser.SealAnalyser)(*stream["args"], **stream["kwargs"])
    results = []
    for name, args, kwargs in stream["ops"]:
        results.append((name, _result(getattr(an, name)(*args, **kwargs))))
    return {"frames": an.frames_seen, "calls": results, "final": _final(an)}


def _replay_bag(bag: Path, reader_process: bool) -> dict[str, Any]:
    from seal_monitor_pkg.core import offline

    cls = _recording_class(offline.SealAnalyser)
    original = offline.SealAnalyser
    offline.SealAnalyser = cls
    try:
        seal = offline.scan_seal_reports(bag)
        settings = offline.settings_for(seal)
        run = offline.BagRun()
        result = offline.analyze_stream(bag, settings, run, reader_process=reader_process)
        run.diagnostics = run.diagnostics or seal.diagnostics
        summary = offline.run_summary(run, settings, result)
    finally:
        offline.SealAnalyser = original
    an = result["analyser"]
    calls = [("summary", repr(summary)), ("waterfall", _digest(result["waterfall"]))]
    return {"frames": an.frames_seen, "calls": calls, "final": _final(an)}


def replay(streams: Path | None, bags: list[Path], out: Path) -> None:
    """This process's tree (first on the path) over the streams and bags; records into ``out``."""
    t0 = time.perf_counter()
    with open(out, "wb") as f:
        if streams is not None:
            with open(streams, "rb") as g:
                cases = pickle.load(g)
            for i, stream in enumerate(cases):
                pickle.dump((f"stream {i} ({stream['test']})", _replay_stream(stream)), f)
        for bag in bags:
            for rp in (False, True):
                how = "reader process" if rp else "one process"
                label = f"bag {bag.parent.name}/{bag.name} ({how})"
                pickle.dump((label, _replay_bag(bag, rp)), f)
    print(f"replayed in {time.perf_counter() - t0:.1f} s", flush=True)


# ---------------------------------------------------------------------- stored expectations
STORED = REPO / "tests" / "data" / "monitor_frames.json.gz"


def store_records(out: Path) -> None:
    """The records of tests/monitor_cases.py's cases through this process's tree, into ``out``."""
    import gzip
    import json

    sys.path.append(str(REPO / "tests"))
    import monitor_cases

    from seal_monitor_pkg.core.analyser import SealAnalyser

    records = {name: monitor_cases.run_case(name, SealAnalyser) for name in monitor_cases.CASES}
    out.parent.mkdir(parents=True, exist_ok=True)
    with gzip.open(out, "wt") as f:
        json.dump(records, f, separators=(",", ":"))
    frames = sum(len(r["frames"]) for r in records.values())
    print(f"{len(records)} cases, {frames} frames -> {out} ({out.stat().st_size / 1e3:.0f} kB)")


# ---------------------------------------------------------------------- compare
def _difference(a: Any, b: Any, where: str) -> str | None:
    """Where ``a`` and ``b`` differ (floats bit for bit, NaN equal to NaN), or None."""
    if isinstance(a, float) and isinstance(b, float):
        if (math.isnan(a) and math.isnan(b)) or a == b:
            return None
        return f"{where}: {a!r} != {b!r}"
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return f"{where}: keys {sorted(set(a) ^ set(b))} differ"
        for k in a:
            d = _difference(a[k], b[k], f"{where}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        if len(a) != len(b):
            return f"{where}: {len(a)} != {len(b)} items"
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            d = _difference(x, y, f"{where}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{where}: {a!r} != {b!r}"


def _records(path: Path) -> Any:
    with open(path, "rb") as f:
        while True:
            try:
                yield pickle.load(f)
            except EOFError:
                return


def compare(
    old_tree: Path,
    new_tree: Path,
    streams: Path | None,
    bags: list[Path],
    work: Path,
    old_records: Path | None = None,
) -> int:
    """Replay through both trees (the old one's records reused from ``old_records``); print."""
    work.mkdir(parents=True, exist_ok=True)
    outs = {}
    for label, tree in (("old", old_tree), ("new", new_tree)):
        out = work / f"records_{label}.pkl"
        if label == "old" and old_records is not None:
            print(f"the old tree's records: {old_records}", flush=True)
            outs[label] = old_records
            continue
        cmd = [sys.executable, str(HERE / "monitor_equivalence.py"), "replay", "--tree", str(tree)]
        cmd += ["--out", str(out)]
        if streams is not None:
            cmd += ["--streams", str(streams)]
        for bag in bags:
            cmd += ["--bag", str(bag)]
        print(f"replay through the {label} tree ({tree}) ...", flush=True)
        subprocess.check_call(cmd, env=dict(os.environ, PYTHONPATH=str(tree)))
        outs[label] = out
    cases = differing = frames = calls = 0
    for (label_a, a), (label_b, b) in zip(
        _records(outs["old"]), _records(outs["new"]), strict=True
    ):
        assert label_a == label_b, (label_a, label_b)
        cases += 1
        frames += len(a["frames"])
        calls += len(a["calls"])
        d = (
            _difference(len(a["frames"]), len(b["frames"]), "frames")
            or _difference(a["frames"], b["frames"], "frame")
            or _difference(a["calls"], b["calls"], "call")
            or _difference(a["final"], b["final"], "final")
        )
        mark = "equal" if d is None else f"DIFFERENT: {d[:400]}"
        print(f"{label_a}: {len(a['frames'])} frames, {len(a['calls'])} calls: {mark}", flush=True)
        differing += d is not None
    print(
        f"\n{cases} streams and bag analyses, {frames} frames and {calls} calls compared: "
        f"{cases - differing} equal, {differing} different; load {os.getloadavg()[0]:.2f}"
    )
    return 1 if differing else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("capture")
    c.add_argument("--tree", type=Path, required=True)
    c.add_argument("--out", type=Path, required=True)
    c.add_argument("--tests", nargs="*", default=list(MONITOR_TESTS))
    r = sub.add_parser("replay")
    r.add_argument("--tree", type=Path, required=True)
    r.add_argument("--streams", type=Path, default=None)
    r.add_argument("--bag", type=Path, action="append", default=[])
    r.add_argument("--out", type=Path, required=True)
    st = sub.add_parser("store")
    st.add_argument("--tree", type=Path, required=True)
    st.add_argument("--out", type=Path, default=STORED)
    st.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    m = sub.add_parser("compare")
    m.add_argument("--old-tree", type=Path, required=True)
    m.add_argument("--new-tree", type=Path, default=REPO)
    m.add_argument("--streams", type=Path, default=None)
    m.add_argument("--bags", type=Path, nargs="*", default=[])
    m.add_argument("--bag-root", type=Path, default=None, help="every bag under DIR (*/bag)")
    m.add_argument("--work", type=Path, default=Path("/tmp/monitor_equivalence"))
    m.add_argument(
        "--old-records",
        type=Path,
        default=None,
        help="the old tree's records of an earlier compare of the same streams and bags",
    )
    a = ap.parse_args()
    if a.cmd == "capture":
        return capture(a.tree.resolve(), a.out.resolve(), a.tests)
    if a.cmd == "replay":
        # this tree's packages are the ones the replay imports (PYTHONPATH put them first)
        assert str(a.tree) in os.environ.get("PYTHONPATH", ""), "run replay through compare"
        replay(a.streams, a.bag, a.out)
        return 0
    if a.cmd == "store":
        if a.child:
            store_records(a.out)
            return 0
        cmd = [sys.executable, str(HERE / "monitor_equivalence.py"), "store", "--child"]
        cmd += ["--tree", str(a.tree.resolve()), "--out", str(a.out.resolve())]
        return subprocess.call(cmd, env=dict(os.environ, PYTHONPATH=str(a.tree.resolve())))
    bags = list(a.bags)
    if a.bag_root is not None:
        bags += sorted(p for p in a.bag_root.glob("*/bag") if p.is_dir())
    return compare(
        a.old_tree.resolve(), a.new_tree.resolve(), a.streams, bags, a.work, a.old_records
    )


if __name__ == "__main__":
    sys.exit(main())
