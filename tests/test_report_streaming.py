"""The report and seal-rig analyze stream over the bag: same figures, memory that does not grow.

Synthetic bags (BlockBagWriter, no ROS): an analytic seal signal at rig rates (20480 Hz, 10 ms
blocks), a half-frequency whirl and contact at the thinnest film.
"""

import gc
import json
import math
import tracemalloc

import numpy as np
import pytest

from seal_monitor_pkg.core import offline
from seal_monitor_pkg.core.bag import BlockBagWriter, _add_truth, read_bag
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N, TOPIC_ALARM, TOPIC_TRUTH

pytestmark = pytest.mark.unit

FS = 20480.0
N_RAD_S = 2000.0
SIGMA, C0 = 9e-7, 5e-6


def write_bag(path, seconds):
    """A bag of ``seconds`` of rig time as a scenario records it: the blocks, the truth of every
    block (its speed ramping up 5 % over the run) and the monitor's alarm heartbeat at 5 Hz
    with a level change every 2 s; returns nothing (the analysis reads it back)."""
    per_block = int(FS * 0.01)
    seal = {"surface_sigma_m": repr(SIGMA), "clearance_m": repr(C0)}
    with BlockBagWriter(path) as w:
        w.write_seal_report(0.0, SIGMA, C0)
        for k in range(round(seconds / 0.01)):
            t = (k * per_block + np.arange(1, per_block + 1)) / FS
            speed = N_RAD_S * (1.0 + 0.05 * k * 0.01 / seconds)
            w.write_status(
                TOPIC_TRUTH,
                float(t[-1]),
                0,
                "contact",
                {
                    "t_start_s": f"{t[0]:.9f}",
                    "t_end_s": f"{t[-1]:.9f}",
                    "contact": "true" if k % 50 < 25 else "false",
                    "shaft_speed_rad_s": f"{speed:.6g}",
                    "faults": "",
                    "scenario_step": "",
                },
            )
            if k % 20 == 0:
                level = 1 if (k * 0.01) % 4.0 >= 2.0 else 0
                w.write_status(
                    TOPIC_ALARM,
                    float(t[-1]),
                    level,
                    ("contact suspected" if level else "no contact") + f" at {t[-1]:.3f} s",
                    {**seal, "level": "WARN" if level else "OK", "data_time_s": f"{t[-1]:.6f}"}
                    | {f"indicator_{i}": f"{i * 0.1:.4f}" for i in range(30)},
                )
            psi = N_RAD_S * t
            whirl = 1e-4 * np.cos(0.5 * psi)
            h = C0 * (0.9 + 0.5 * np.sin(0.5 * psi + 0.3 * np.sin(0.01 * psi)))
            f = np.maximum(0.0, 80.0 * (0.6 * C0 - h) / C0) ** 1.5
            w.write_series(
                t,
                {
                    "shaft_angle": np.mod(psi, 2 * math.pi),
                    "gamma_xi": 2e-3 * np.cos(psi) + whirl,
                    "gamma_eta": 2e-3 * np.sin(psi) + 0.5 * whirl,
                    "u_z": h - C0,
                    "h_min": h,
                    "probes": np.column_stack([h + 1e-6 * i for i in range(3)]),
                    "f_z": f,
                    "m_xi": 0.01 * f,
                    "m_eta": -0.01 * f,
                },
            )


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    write_bag(root / "short", 1.0)
    write_bag(root / "long", 3.0)
    write_bag(root / "longer", 6.0)
    return root


@pytest.mark.slow  # a report with its figures: 2-3 s (make test)
def test_streamed_summary_equals_the_summary_of_the_whole_series(bags, tmp_path):
    """Every figure of summary.json as computed from the concatenated streams in memory."""
    s = offline.analyze_to_dir(bags / "long", tmp_path / "out")
    run = read_bag(bags / "long")
    _, tilt = run.series("tilt")
    fc, film = run.series("film")
    cc, contact = run.series("contact")
    t0, t1 = tilt[0, 0], tilt[-1, 0]
    lo = 0.5 * (t0 + t1)
    h = film[film[:, 0] >= lo, fc.index("h_min")]
    f_all = contact[:, cc.index("f_z")]
    f = f_all[contact[:, 0] >= lo]
    assert s["samples"] == tilt.shape[0]
    assert s["data_time_span_s"] == [t0, t1]
    assert s["steady_window_s"] == [lo, t1]
    assert s["h_min_over_C0"] == {"min": h.min() / C0, "max": h.max() / C0}
    assert s["h_min_over_sigma_min"] == h.min() / SIGMA
    assert s["contact_force_max_N"] == f.max()
    assert s["contact_time_fraction"] == np.mean(f > CONTACT_FORCE_THRESHOLD_N)
    assert s["contact_onset_s"] == contact[np.argmax(f_all > CONTACT_FORCE_THRESHOLD_N), 0]
    # the monitor core's figures: the same as over the bag held in memory
    settings = offline.settings_for(run)
    whole = offline.run_summary(run, settings, offline.analyze_bag(run, settings))
    for key in ("spectrum_peaks", "poincare", "indicators_final", "alarm_events"):
        assert s[key] == json.loads(json.dumps(whole[key], default=float)), key
    for png in ("h_min", "spectrum", "waterfall", "orbit", "contact_force", "alarms"):
        assert (tmp_path / "out" / f"{png}.png").stat().st_size > 10_000


def _peak_mb(fn):
    gc.collect()  # the garbage of what ran before is not this measure's
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


def _analyse(bag, reader_process=False):
    """The analysis behind the report; with a reader process, in batches of 100 blocks (a
    second of these bags: the last batch is a whole one, whatever the bag's length)."""
    from seal_monitor_pkg.core.reader import BagReaderProcess

    run = offline.BagRun()
    settings = offline.settings_for(offline.scan_seal_reports(bag))
    if reader_process:
        with BagReaderProcess(bag) as reader:
            header = reader.header()
            result = offline._analyze_read(reader, header, settings, run, 0.05, 100)
    else:
        result = offline.analyze_stream(bag, settings, run, reader_process=False)
    return offline.run_summary(run, settings, result)


@pytest.mark.slow
def test_report_memory_does_not_grow_with_the_recording(bags):
    """Peak memory of the analysis behind the report on a 1 s and a 6 s bag: the 5 s more may
    cost at most 5 x 0.28 MB (1 GB per hour of rig time, scaled), in one process and beside a
    reader process. Beside a reader process each peak is the least of three runs: one run in a
    few peaks up to 1.5 MB higher than the others, whatever the bag's length (in one process
    they agree to 0.2 MB). Reading the whole bag into
    memory, as the report did, costs 5 s x ~2.3 MB/s more (checked too: the measure sees the
    difference). The figures are drawn from what the analysis keeps (bounded by construction:
    envelopes of at most 2 x 4000 bins, the last 2^18 samples, 2000 spectra)."""
    for reader_process in (False, True):
        short, longer = (
            min(
                _peak_mb(lambda rp=reader_process, b=b: _analyse(b, rp))
                for _ in range(3 if reader_process else 1)
            )
            for b in (bags / "short", bags / "longer")
        )
        assert longer - short < 5 * 1e3 / 3600, (reader_process, short, longer)
    in_memory = _peak_mb(lambda: read_bag(bags / "longer")) - _peak_mb(
        lambda: read_bag(bags / "short")
    )
    assert in_memory > 5 * 2.0


def _truth(t0, t1, contact="false", speed="1000", fraction="0.0000", force="0"):
    return {
        "t_start_s": repr(t0),
        "t_end_s": repr(t1),
        "contact": contact,
        "contact_time_fraction": fraction,
        "contact_force_max_N": force,
        "shaft_speed_rad_s": speed,
        "faults": "",
        "scenario_step": "",
    }


def test_truth_blocks_merge_into_spans_only_where_they_continue_in_one_state():
    spans = []
    for k in range(10):  # 10 ms blocks of one state: one span, its extremes and fraction
        _add_truth(
            spans, _truth(0.01 * k, 0.01 * k + 0.00995, "true", fraction=f"{k % 2}", force=f"{k}")
        )
    assert len(spans) == 1 and spans[0]["t_end_s"] == repr(0.09 + 0.00995)
    assert spans[0]["contact_force_max_N"] == "9.0"
    assert float(spans[0]["contact_time_fraction"]) == pytest.approx(0.5, abs=1e-3)
    _add_truth(spans, _truth(0.1, 0.10995))  # contact ends: a new span
    _add_truth(spans, _truth(0.0, 0.00995))  # a restarted simulator's clock: not merged
    _add_truth(spans, _truth(0.5, 0.50995))  # after a gap in the truth: not merged
    _add_truth(spans, _truth(0.51, 0.51995, speed="1000.5"))  # within 0.1 %: merged
    _add_truth(spans, _truth(0.52, 0.52995, speed="1002"))  # a speed step: a new span
    assert [(float(r["t_start_s"]), float(r["t_end_s"])) for r in spans] == [
        (0.0, 0.09995),
        (0.1, 0.10995),
        (0.0, 0.00995),
        (0.5, 0.51995),
        (0.52, 0.52995),
    ]


def test_the_streamed_run_keeps_the_truth_as_spans_and_the_alarms_as_changes(bags):
    """What grows with the recording: of 300 truth records (one per block) the spans of one
    state (contact toggling every 0.25 s, the speed ramping 5 %), of 15 heartbeats the level
    changes (OK at 0 s, WARN at 2 s); read whole, the bag holds every one."""
    run = offline.BagRun()
    settings = offline.settings_for(offline.scan_seal_reports(bags / "long"))
    offline.analyze_stream(bags / "long", settings, run)
    whole = read_bag(bags / "long")
    assert len(whole.alarms) == 15 and [a["level"] for a in run.alarms] == [0, 1]
    assert run.topics["/" + TOPIC_TRUTH]["count"] == 300
    # 12 contact spans, each cut where the ramp passes another 0.1 % of speed (about 50)
    assert 12 <= len(run.truth) <= 12 + 50
    starts = [float(r["t_start_s"]) for r in run.truth]
    ends = [float(r["t_end_s"]) for r in run.truth]
    assert all(a < b for a, b in zip(ends[:-1], starts[1:], strict=True))  # in order, no overlap
    assert (
        ends[-1] == pytest.approx(300 * int(FS * 0.01) / FS)
        and sum(r["contact"] == "true" for r in run.truth) >= 6
    )


def _rosbags_block(store, raw, msgtype):
    """rosbags' way: deserialise, then unpack_block; None where scan_bag counts it undecodable."""
    from seal_sim_pkg.interface.blocks import unpack_block

    try:
        return unpack_block(store.deserialize_cdr(raw, msgtype))
    except Exception:
        return None


def test_blocks_read_from_their_bytes_are_rosbags_blocks(bags):
    """The blocks scan_bag reads straight from the CDR bytes are those rosbags' deserialiser and
    unpack_block give, and a damaged message is never read where rosbags' way would refuse it."""
    from rosbags.typesys import Stores, get_typestore

    from seal_monitor_pkg.core.bag import BAG_BLOCK_TOPICS
    from seal_sim_pkg.interface.bags import open_bag
    from seal_sim_pkg.interface.blocks import block_from_cdr

    store = get_typestore(Stores.ROS2_JAZZY)
    rng = np.random.default_rng(7)
    read = damaged = 0
    with open_bag(bags / "short") as bag:
        for _, msgtype, _, raw in bag.messages(list(BAG_BLOCK_TOPICS)):
            raw = bytes(raw)
            fast, slow = block_from_cdr(raw), _rosbags_block(store, raw, msgtype)
            assert fast is not None and slow is not None
            assert fast[0] == slow[0] and fast[1].dtype == slow[1].dtype
            np.testing.assert_array_equal(fast[1], slow[1])
            read += 1
            for _ in range(3):  # damaged: cut, lengthened, a byte changed in the layout
                kind = rng.integers(3)
                if kind == 0:
                    bad = raw[: int(rng.integers(0, len(raw)))]
                elif kind == 1:
                    bad = raw + bytes(int(rng.integers(1, 12)))
                else:
                    i = int(rng.integers(0, 200))
                    bad = raw[:i] + bytes([rng.integers(256)]) + raw[i + 1 :]
                fast = block_from_cdr(bad)
                if fast is not None:
                    slow = _rosbags_block(store, bad, msgtype)
                    assert slow is not None, "read a message rosbags' way refuses"
                    assert fast[0] == slow[0]
                    np.testing.assert_array_equal(fast[1], slow[1])
                damaged += 1
    assert read > 200 and damaged > 600


def _analysis(bag, reader_process):
    run = offline.BagRun()
    settings = offline.settings_for(offline.scan_seal_reports(bag))
    result = offline.analyze_stream(bag, settings, run, reader_process=reader_process)
    return run, result, offline.run_summary(run, settings, result)


def test_the_recording_plays_blocks_from_their_bytes_as_rosbags_reads_them(bags, monkeypatch):
    """The view's play of a bag (every report's recording.rrd) takes the blocks from their CDR
    bytes; what it draws is what it drew from rosbags' messages, batch for batch, to the bit."""
    from seal_sim_pkg.interface import recording
    from seal_sim_pkg.interface.view import ViewReducer

    def play():
        batches = []
        reducer = ViewReducer(bins_per_second=512.0, period_s=0.1)
        counts = recording.play_bag(bags / "long", reducer, batches.append, rate=0.0)
        return counts, batches

    taken = []
    read = recording.block_from_cdr
    monkeypatch.setattr(
        recording, "block_from_cdr", lambda raw: taken.append(read(raw)) or taken[-1]
    )
    fast_counts, fast = play()
    assert len(taken) > 300 and all(b is not None for b in taken)  # every block from its bytes
    monkeypatch.setattr(recording, "block_from_cdr", lambda raw: None)
    slow_counts, slow = play()
    assert fast_counts == slow_counts and fast_counts["blocks"]["tilt"] > 100
    assert len(fast) == len(slow) > 1
    for a, b in zip(fast, slow, strict=True):
        assert a.series.keys() == b.series.keys() and a.states == b.states and a.log == b.log
        for key, (t, v) in a.series.items():
            np.testing.assert_array_equal(t, b.series[key][0])
            np.testing.assert_array_equal(v, b.series[key][1])
        assert len(a.orbits) == len(b.orbits) and len(a.spectra) == len(b.spectra)
        for x, y in zip(a.orbits + a.spectra, b.orbits + b.spectra, strict=True):
            assert x.t == y.t
            for f in ("path", "revolution_points", "orders", "amplitude"):
                if hasattr(x, f):
                    np.testing.assert_array_equal(getattr(x, f), getattr(y, f))
    assert sum(len(b.orbits) for b in fast) > 0 and sum(len(b.spectra) for b in fast) > 0


@pytest.mark.slow  # reader processes
@pytest.mark.parametrize("start", ["fork", "interpreter"])
def test_a_reader_process_gives_the_same_analysis(bags, monkeypatch, start):
    """The bag read, digested and its frames checked in a second process (what long bags get):
    the run, the summary, the digest's envelopes and tails, the waterfall and every alarm event
    are those of the reading in one process; the analyser ran none of the check stages itself
    (the reader's counts are its). Forked, or a new interpreter (as from a process with other
    threads: ROS nodes).
    """
    from seal_monitor_pkg.core import reader

    monkeypatch.setattr(reader, "_start_method", lambda: start)
    run_a, res_a, sum_a = _analysis(bags / "long", reader_process=False)
    run_b, res_b, sum_b = _analysis(bags / "long", reader_process=True)
    assert run_b == run_a
    assert json.dumps(sum_b, default=float) == json.dumps(sum_a, default=float)
    da, db = res_a["digest"], res_b["digest"]
    for env in ("h_envelope", "f_envelope"):
        for x, y in zip(getattr(da, env).bins(), getattr(db, env).bins(), strict=True):
            np.testing.assert_array_equal(x, y)
    for tail in ("tilt_tail", "film_tail", "contact_tail"):
        np.testing.assert_array_equal(getattr(da, tail).rows(), getattr(db, tail).rows())
    np.testing.assert_array_equal(res_a["waterfall"], res_b["waterfall"])
    an_a, an_b = res_a["analyser"], res_b["analyser"]
    assert [vars(e) for e in an_b.events] == [vars(e) for e in an_a.events]
    assert an_b.overall_events == an_a.overall_events
    assert an_a.checks.frames == an_a.frames > 0  # its own check stages
    assert an_b.checks.frames == 0 and an_b.frames == an_a.frames  # the reader's
    assert an_b.status().values == an_a.status().values


@pytest.mark.slow  # reader processes
def test_a_reader_process_raises_the_errors_of_the_bag(tmp_path):
    from seal_sim_pkg.interface.bags import BagError

    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "metadata.yaml").write_text("rosbag2_bagfile_information: [1, 2]\n")
    settings = offline.settings_for(
        offline.BagRun(), overrides={"surface_sigma": SIGMA, "clearance": C0}
    )
    for reader_process in (False, True):
        with pytest.raises(BagError, match="not a rosbag2 metadata file"):
            offline.analyze_stream(bad, settings, offline.BagRun(), reader_process=reader_process)


@pytest.mark.slow  # reader processes
def test_a_killed_reader_process_is_an_error_at_once(bags):
    import os
    import signal
    import time

    from seal_monitor_pkg.core.reader import BagReaderProcess, ReaderProcessError

    with BagReaderProcess(bags / "long") as reader:
        reader.header()
        reader.start(None)
        blocks = reader.blocks()
        next(blocks)
        os.kill(reader._process.pid, signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(ReaderProcessError, match="ended"):
            for _ in blocks:  # what was sent before, then the end of the pipe
                pass
        assert time.monotonic() - t0 < 10.0


def test_the_reader_process_is_a_new_interpreter_beside_other_threads(monkeypatch):
    """A thread could hold a lock at a fork: beside one (or ROS), the reader is a new process."""
    import sys
    import threading

    from seal_monitor_pkg.core import reader

    monkeypatch.delitem(sys.modules, "rclpy", raising=False)
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    assert reader._start_method() == "fork"
    monkeypatch.setattr(threading, "active_count", lambda: 2)
    assert reader._start_method() == "interpreter"
    monkeypatch.setattr(threading, "active_count", lambda: 1)
    monkeypatch.setitem(sys.modules, "rclpy", object())
    assert reader._start_method() == "interpreter"


def test_frames_waiting_for_a_stopped_stream_stay_bounded(monkeypatch):
    """The contact stream stops: the frames wait for it at most MAX_PENDING_FRAMES, then go on
    without it. The check stages the reader process runs are the analyser's (CheckedFrames),
    with the assembler's one limit."""
    from seal_monitor_pkg.core.assembler import FrameAssembler
    from seal_monitor_pkg.core.pipeline import CheckedFrame, CheckedFrames
    from seal_monitor_pkg.core.settings import MonitorSettings
    from seal_sim_pkg.core.rig import block_rows
    from seal_sim_pkg.interface.contract import CONTACT_CHANNELS, TILT_CHANNELS, film_channels

    monkeypatch.setattr(FrameAssembler, "MAX_PENDING_FRAMES", 20)
    checks = CheckedFrames(MonitorSettings(surface_sigma=SIGMA, clearance=C0), snapshots=True)
    per_block = int(FS * 0.01)
    formed = []
    for k in range(200):
        t = (k * per_block + np.arange(1, per_block + 1)) / FS
        psi = np.mod(N_RAD_S * t, 2 * math.pi)
        tilt = block_rows(
            TILT_CHANNELS,
            t=t,
            shaft_angle=psi,
            gamma_xi=1e-4 * np.cos(psi),
            gamma_eta=1e-4 * np.sin(psi),
            u_z=0.0,
        )
        film = block_rows(film_channels(3), t=t, h_min=C0, probe_0=C0, probe_1=C0, probe_2=C0)
        blocks = [("tilt", TILT_CHANNELS, tilt), ("film", film_channels(3), film)]
        if k < 10:  # then the contact stream stops
            contact = block_rows(CONTACT_CHANNELS, t=t, f_z=0.0, m_xi=0.0, m_eta=0.0)
            blocks.append(("contact", CONTACT_CHANNELS, contact))
        for kind, channels, rows in blocks:
            formed += [c for c in checks.feed(kind, channels, rows) if isinstance(c, CheckedFrame)]
        assert len(checks.assembler._pending) <= 21
    ends = [c.t_end for c in formed]
    assert ends == sorted(ends) and len(ends) == 200 - 20  # the last 20 still waiting
    assert checks.frames == 180 and checks.frames_incomplete == 0
    assert len([c for c in checks.flush() if isinstance(c, CheckedFrame)]) == 20


@pytest.mark.slow  # reader processes
def test_a_reader_process_ends_when_its_caller_is_killed(bags):
    """The caller killed (the OOM killer, a CI timeout): the forked reader does not linger."""
    import os
    import subprocess
    import sys
    import time

    code = (
        "import os, signal, sys\n"
        "from seal_monitor_pkg.core import reader\n"
        "reader._start_method = lambda: 'fork'\n"
        "rd = reader.BagReaderProcess(sys.argv[1])\n"
        "rd.header(); rd.start(None); next(rd.blocks())\n"
        "print(rd._process.pid, flush=True)\n"
        "os.kill(os.getpid(), signal.SIGKILL)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, str(bags / "long")], capture_output=True, text=True, timeout=60
    )
    pid = int(out.stdout.split()[0])
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            break
        with open(f"/proc/{pid}/stat") as f:  # a zombie (exited, not yet reaped by init) is gone
            if f.read().split(") ")[1].startswith("Z"):
                break
        time.sleep(0.1)
    else:
        os.kill(pid, 9)
        raise AssertionError("the reader process outlived its caller by 10 s")


def _refuse_to_rebuild(text):
    raise TypeError(f"{text} cannot be rebuilt")


def _an_error_that_does_not_unpickle():
    """An exception that pickles but does not unpickle.

    Made at call time: Dask's ``distributed.utils`` registers tblib's pickler for every exception
    class that exists when it is imported, which would make a module-level class rebuildable.
    """

    class TwoArgumentError(Exception):
        def __init__(self, a, b):
            super().__init__(f"{a} and {b}")

        def __reduce__(self):
            return (_refuse_to_rebuild, (str(self),))

    return TwoArgumentError("odd", "not rebuilt")


def test_an_error_the_caller_cannot_rebuild_is_raised_as_its_text(bags, monkeypatch):
    from seal_monitor_pkg.core import reader

    error = _an_error_that_does_not_unpickle()

    def opened(_bag):
        raise error

    monkeypatch.setattr(reader, "_start_method", lambda: "fork")  # the child inherits the patch
    monkeypatch.setattr(reader, "opened_bag", opened)
    with (
        reader.BagReaderProcess(bags / "long") as rd,
        pytest.raises(reader.ReaderProcessError, match="TwoArgumentError: odd and not rebuilt"),
    ):
        rd.header()


@pytest.mark.slow  # reader processes
@pytest.mark.parametrize("reader_process", [False, True])
def test_the_pass_reports_its_progress(bags, reader_process):
    """progress(fraction, data time done): non-decreasing, ending at 1 and the tilt span."""
    calls = []
    run = offline.BagRun()
    settings = offline.settings_for(offline.scan_seal_reports(bags / "longer"))
    offline.analyze_stream(
        bags / "longer",
        settings,
        run,
        reader_process=reader_process,
        progress=lambda f, t: calls.append((f, t)),
    )
    assert len(calls) >= 5  # 1800 blocks: every 256, and the end
    fractions = [f for f, _ in calls]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and fractions[-2] < 1.0
    assert calls[-1][1] == pytest.approx((600 * int(FS * 0.01) - 1) / FS)  # last - first sample


@pytest.mark.slow  # two reports with their figures
def test_seal_rig_analyze_shows_its_progress_unless_quiet(bags, tmp_path):
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "seal_sim_pkg.app.cli", "analyze", str(bags / "short")]
    loud = subprocess.run(
        [*cmd, "--out", str(tmp_path / "a")], capture_output=True, text=True, timeout=300
    )
    quiet = subprocess.run(
        [*cmd, "--out", str(tmp_path / "b"), "--quiet"], capture_output=True, text=True, timeout=300
    )
    assert loud.returncode == quiet.returncode == 0, loud.stderr + quiet.stderr
    assert "100.0%" in loud.stderr and "real time" in loud.stderr
    assert "100.0%" not in quiet.stderr


def test_a_bag_without_block_data_gets_a_report_that_says_so(tmp_path):
    """A recorder refused from the start (a full disk) leaves a bag of statuses only: the report
    says there is nothing to analyse, with no figure and no traceback."""
    with BlockBagWriter(tmp_path / "bag") as w:
        w.write_seal_report(0.0, SIGMA, C0)
        w.write_status(TOPIC_ALARM, 0.0, 3, "no data yet", {"level": "STALE"})
    s = offline.analyze_to_dir(tmp_path / "bag", tmp_path / "out")
    assert s["samples"] == 0 and s["note"] == "no block data in the bag"
    assert [p.rsplit("/", 1)[-1] for p in s["report"]] == ["report.html"]
    text = (tmp_path / "out" / "report.html").read_text()
    assert "The bag holds no block data: nothing to analyse." in text
    assert not list((tmp_path / "out").glob("*.png"))


def _rrd_content(path):
    """Every entity's rows of an .rrd file, a multiset (row ids and wall-clock times left out)."""
    import warnings

    from seal_sim_pkg.interface.recording import TIMELINE, rerun_module

    rr = rerun_module()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        store = rr.chunk.RrdReader(str(path)).stream().collect()
    out: dict[tuple[str, bool], list[str]] = {}
    for chunk in store.stream():
        batch = chunk.to_record_batch()
        key = (str(chunk.entity_path), bool(chunk.is_static))
        if key == ("/__properties", True):  # the recording's start time
            continue
        columns = {
            name: (col.cast("int64") if name == TIMELINE else col).to_pylist()
            for name, col in zip(batch.schema.names, batch.columns, strict=True)
            if name not in ("rerun.controls.RowId", "log_time")
        }
        for i in range(batch.num_rows):
            out.setdefault(key, []).append(repr(sorted((k, v[i]) for k, v in columns.items())))
    return {k: sorted(v) for k, v in out.items()}


REPORT_LEVELS = {
    "indicators_final": {"film_margin": 2.5, "contact_force": 80.0},
    "alarm_events": [
        {"data_time_s": 0.5, "level": "WARN", "message": "contact suspected"},
        {"data_time_s": 1.5, "level": "ERROR", "message": "heavy contact"},
        {"data_time_s": float("nan"), "level": "OK", "message": "no contact"},
    ],
    "indicator_events": [{"data_time_s": 0.7, "indicator": "film_margin", "level": "WARN"}],
}


@pytest.mark.slow  # two recordings of a bag: 3-4 s
@pytest.mark.parametrize("timeline", ["offline", "live"])
def test_a_recording_written_beside_the_analysis_is_the_one_written_after_it(
    bags, tmp_path, timeline
):
    """The report's recording.rrd from its own process while the analysis runs, the levels
    handed over at the end: row for row the file written in the caller with the summary."""
    from seal_sim_pkg.interface.recording import write_recording
    from seal_sim_pkg.interface.recording_process import RecordingProcess

    summary = {**REPORT_LEVELS, "timeline": timeline}
    (tmp_path / "after").mkdir()
    (tmp_path / "beside").mkdir()
    after = write_recording(bags / "long", tmp_path / "after", summary)
    with RecordingProcess(bags / "long", tmp_path / "beside", timeline) as beside:
        beside.levels(summary)
        written = beside.result()
    assert written == str((tmp_path / "beside" / "recording.rrd").resolve())
    a, b = _rrd_content(after), _rrd_content(written)
    assert a.keys() == b.keys() and a == b
    # the levels are the summary's (offline; its ERROR) or those recorded in the bag (OK, WARN)
    states = a[("/alarm/overall", False)]
    assert any("'ERROR'" in row for row in states) == (timeline == "offline"), states
    assert any("'WARN'" in row for row in states), states
    assert len(a) > 20


@pytest.mark.slow
def test_an_abandoned_recording_process_ends_and_leaves_no_file(bags, tmp_path):
    """The analysis failed or was interrupted (no levels come): the child ends, its file goes."""
    import time

    from seal_sim_pkg.interface.recording_process import RecordingProcess

    (tmp_path / "out").mkdir()
    beside = RecordingProcess(bags / "longer", tmp_path / "out")
    pid = beside._popen.pid
    time.sleep(1.0)  # into its play
    beside.close()
    assert beside._popen.poll() is not None
    with pytest.raises(ProcessLookupError):
        import os

        os.kill(pid, 0)
    assert not (tmp_path / "out" / "recording.rrd").exists()


def test_a_recording_process_that_fails_warns_and_the_report_goes_on(tmp_path):
    from seal_sim_pkg.interface.recording_process import RecordingProcess

    (tmp_path / "out").mkdir()
    with RecordingProcess(tmp_path / "no_such_bag", tmp_path / "out") as beside:
        beside.levels(REPORT_LEVELS)
        with pytest.warns(RuntimeWarning, match="recording.rrd not written: .*no_such_bag"):
            assert beside.result() is None
    assert not (tmp_path / "out" / "recording.rrd").exists()
