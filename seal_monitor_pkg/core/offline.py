"""Offline analysis of recorded rig runs (rosbag2 bags read with ``rosbags``; no ROS needed).

:func:`analyze_stream` runs the monitor core over a bag's block streams in recorded order,
exactly as the live monitor does (frame logic, data time), reading the bag once, block by
block, and keeping of the streams only what the summary and the report draw
(:class:`RunDigest`): the steady-window statistics, envelopes in bins of whole revolutions, the
last seconds of each stream, and the spectra over time for the waterfall, thinned as the run
grows. Its memory does not grow with the recording (docs/performance.md, "Reports of long
runs"). :func:`analyze_bag` does the same over a bag already in memory (:class:`BagRun`).
:func:`run_summary` turns the result into the ``summary.json`` figures;
seal_monitor_pkg.report draws the report; :func:`analyze_to_dir` is ``seal-rig analyze``.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

from seal_sim_pkg.core.analysis import distinct_fraction, spectrum_peaks
from seal_sim_pkg.interface.bags import RigBag
from seal_sim_pkg.interface.contract import METER_CHANNELS, SIMULATOR_HARDWARE_ID
from seal_sim_pkg.interface.files import config_dir, output_dir
from seal_sim_pkg.interface.recording_process import RecordingProcess
from seal_sim_pkg.interface.seal import parse_seal_values

from .alarms import LEVEL_NAMES, STALE
from .analyser import SealAnalyser
from .bag import (
    BagRun,
    BagSource,
    Envelope,
    RunDigest,
    Tail,
    TiltSpan,
    bin_samples,
    digest_for,
    has_block,
    opened_bag,
    read_bag,
    scan_bag,
    scan_seal_reports,
    tilt_span,
)
from .reader import BLOCKS_PER_BATCH, BagReaderProcess, Header, bag_bytes, use_reader_process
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
    "Envelope",
    "RunDigest",
    "Tail",
    "analyze_bag",
    "analyze_stream",
    "analyze_to_dir",
    "live_alarm_events",
    "offline_alarm_events",
    "read_bag",
    "run_summary",
    "settings_for",
]

#: a progress display: called with the fraction done and the data time done (s)
Progress = Callable[[float, float], None]
#: the waterfall keeps at most this many spectra (every other one dropped when it outgrows them)
WATERFALL_ROWS = 2000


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


class _Waterfall:
    """Spectra over time, one per ``every_s`` of data time; thinned to WATERFALL_ROWS."""

    def __init__(self, every_s: float) -> None:
        self.every_s = every_s
        self.t: list[float] = []
        self.rows: list[np.ndarray] = []
        self.orders: np.ndarray | None = None
        self._next = -math.inf

    def offer(self, an: SealAnalyser, max_order: float) -> None:
        sp = an.spectrum
        if sp is None or sp.t < self._next:
            return
        self._next = sp.t + self.every_s
        sel = sp.orders <= max_order + 1e-9
        self.orders = sp.orders[sel]
        self.t.append(sp.t)
        self.rows.append(np.hypot(sp.gamma_xi[sel], sp.gamma_eta[sel]) / math.sqrt(2.0))
        if len(self.t) > WATERFALL_ROWS:
            self.t, self.rows = self.t[::2], self.rows[::2]
            self.every_s *= 2.0

    def result(self) -> dict[str, Any]:
        return {
            "waterfall_t": np.array(self.t),
            "waterfall_orders": self.orders if self.orders is not None else np.empty(0),
            "waterfall": np.array(self.rows) if self.rows else np.empty((0, 0)),
        }


def _analyze(
    blocks: Iterable[tuple[str, tuple[str, ...], np.ndarray]],
    settings: MonitorSettings,
    use_contact_channel: bool,
    digest: RunDigest | None,
    waterfall_every_s: float,
    an: SealAnalyser | None = None,
    progress: Progress | None = None,
    span: TiltSpan | None = None,
) -> dict[str, Any]:
    """The monitor core over ``blocks``, and ``digest`` unless None (a reader process keeps it).

    ``progress(fraction, data time done in s)`` every 256 blocks and at the end, the fraction of
    the tilt stream's ``span``.
    """
    if an is None:
        an = SealAnalyser(settings, use_contact_channel=use_contact_channel)
    wf = _Waterfall(waterfall_every_s)
    t0 = span.t_first if span is not None else 0.0
    length = span.t_last - t0 if span is not None else 0.0
    for i, (kind, channels, rows) in enumerate(blocks):
        an.feed(kind, channels, rows)
        if digest is not None:
            digest.add(kind, channels, rows, an.last_block_problem)
        wf.offer(an, settings.max_order)
        if progress is not None and i % 256 == 255 and length > 0.0 and math.isfinite(an.t):
            done = an.t - t0
            progress(min(max(done / length, 0.0), 0.999), done)
    an.flush()  # the frames still waiting at the end of the bag
    wf.offer(an, settings.max_order)
    if progress is not None:
        progress(1.0, an.t - t0 if math.isfinite(an.t) else 0.0)
    return {"analyser": an, "digest": digest, **wf.result()}


def analyze_bag(
    run: BagRun, settings: MonitorSettings, waterfall_every_s: float = 0.05
) -> dict[str, Any]:
    """Feed a bag held in memory to the monitor core in recorded order (as analyze_stream)."""
    _, tilt = run.series("tilt")
    if tilt.shape[0]:
        t0, t1 = float(tilt[0, 0]), float(tilt[-1, 0])
        dt = float(tilt[1, 0] - tilt[0, 0]) if tilt.shape[0] > 1 else 0.0
        ch = run.series("tilt")[0]
        tail = tilt[-min(tilt.shape[0], 2048) :]
        speed = math.nan
        if tail.shape[0] > 1 and tail[-1, 0] > tail[0, 0]:
            ang = np.unwrap(tail[:, ch.index("shaft_angle")])
            speed = float((ang[-1] - ang[0]) / (tail[-1, 0] - tail[0, 0]))
        digest = RunDigest(0.5 * (t0 + t1), bin_samples(dt, speed, t1 - t0))
    else:
        digest = RunDigest(math.inf, 1)
    blocks = ((kind, *run.blocks[kind][i]) for kind, i in run.order)
    return _analyze(blocks, settings, "contact" in run.blocks, digest, waterfall_every_s)


def analyze_stream(
    bag: BagSource,
    settings: MonitorSettings,
    run: BagRun,
    waterfall_every_s: float = 0.05,
    reader_process: bool | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """Feed a bag's blocks to the monitor core in recorded order, reading the bag once.

    ``run`` receives the bag's header, the recorded alarms and the count of undecodable
    messages (:func:`~seal_monitor_pkg.core.bag.scan_bag`). The steady window (the second half
    of the tilt stream's data time) and the envelope bins are set from the first and last tilt
    blocks, read first (:func:`~seal_monitor_pkg.core.bag.tilt_span`); ``bag`` a folder or a
    bag already open (opened once for all of these when a folder). ``reader_process``: read the
    bag and keep its digest in a second process beside the analysis
    (:class:`~seal_monitor_pkg.core.reader.BagReaderProcess`; the same results); None: for
    bag folders of :data:`~seal_monitor_pkg.core.reader.READER_PROCESS_MIN_BYTES` and more on a
    machine of two cores or more (:func:`~seal_monitor_pkg.core.reader.use_reader_process`).
    ``progress(fraction, data time done in s)``: called as the pass goes on (every 256 blocks).
    Returns the analyser, the :class:`RunDigest` and the waterfall (``waterfall_t``,
    ``waterfall_orders``, ``waterfall``).
    """
    if reader_process is None:
        reader_process = not isinstance(bag, RigBag) and use_reader_process(bag)
    if reader_process:
        if isinstance(bag, RigBag):
            bag = bag.path
        with BagReaderProcess(bag) as reader:
            header = reader.header()
            return _analyze_read(
                reader, header, settings, run, waterfall_every_s, progress=progress
            )
    with opened_bag(bag) as rig_bag:
        span = tilt_span(rig_bag)
        digest = digest_for(span)
        # the contact channel is in use when the bag holds a decodable contact block, as in
        # analyze_bag (the analyser waits for it in every frame)
        use_contact = has_block(rig_bag, "contact")
        blocks = scan_bag(rig_bag, run, keep_diagnostics=False)
        return _analyze(
            blocks, settings, use_contact, digest, waterfall_every_s, progress=progress, span=span
        )


def _analyze_read(
    reader: BagReaderProcess,
    header: Header,
    settings: MonitorSettings,
    run: BagRun,
    waterfall_every_s: float,
    blocks_per_batch: int = BLOCKS_PER_BATCH,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """:func:`_analyze` beside a reader process.

    The reader reads the bag and runs the check stages; this process keeps the digest and runs
    the rest of the monitor core on what it hands over.
    """
    an = SealAnalyser(settings, use_contact_channel=header.use_contact)
    reader.start(settings, blocks_per_batch)
    span = header.span
    digest = digest_for(span)
    wf = _Waterfall(waterfall_every_s)
    t0 = span.t_first if span is not None else 0.0
    length = span.t_last - t0 if span is not None else 0.0
    for i, (kind, channels, rows, problem, checked) in enumerate(reader.checked()):
        for c in checked:
            an.analyse(c)
        if kind:  # a block (not the end of the bag): digested as the in-process loop does
            digest.add(kind, channels, rows, problem)
        wf.offer(an, settings.max_order)
        if progress is not None and i % 256 == 255 and length > 0.0 and math.isfinite(an.t):
            done = an.t - t0
            progress(min(max(done / length, 0.0), 0.999), done)
    if reader.counts is not None:
        an.take_counts(reader.counts)
    reader.finish(run)
    if progress is not None:
        progress(1.0, an.t - t0 if math.isfinite(an.t) else 0.0)
    return {"analyser": an, "digest": digest, **wf.result()}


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


def _meter_summary(dg: RunDigest) -> dict[str, Any]:
    """The meters over the steady window, under the names of ``seal-rig simulate``'s summary.

    But for the face temperature: its maximum in K (``face_temperature_max_K``), not its rise
    over the fluid's (the bag does not record the fluid temperature).
    """
    mean = dict(zip(METER_CHANNELS, dg.meter_window_sum / dg.meter_window_samples, strict=True))
    peak = dict(zip(METER_CHANNELS, dg.meter_window_max, strict=True))
    return {
        "leakage_m3_s": {"mean": float(mean["leakage"]), "max": float(peak["leakage"])},
        "friction_torque_Nm": {
            "mean": float(mean["friction_torque"]),
            "max": float(peak["friction_torque"]),
        },
        "friction_power_W": {"mean": float(mean["friction_power"])},
        "face_temperature_max_K": float(peak["face_temperature"]),
    }


def run_summary(run: BagRun, settings: MonitorSettings, result: dict[str, Any]) -> dict[str, Any]:
    """summary.json figures of a recorded run (SI; steady window = the second half)."""
    an: SealAnalyser = result["analyser"]
    dg: RunDigest = result["digest"]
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
        "samples": int(dg.samples["tilt"]),
    }
    if dg.samples["tilt"] < 4:
        out["note"] = "no block data in the bag"
        return out
    t0, t1 = dg.t_first["tilt"], dg.t_last["tilt"]
    out["data_time_span_s"] = [t0, t1]
    out["steady_window_s"] = [dg.window_start_s, t1]
    c0, sig = settings.clearance, settings.surface_sigma
    h_lo, h_hi = dg.h_min_window
    out["h_min_over_C0"] = {"min": float(h_lo / c0), "max": float(h_hi / c0)}
    out["h_min_over_sigma_min"] = float(h_lo / sig)
    if dg.samples["contact"]:
        out["contact_force_max_N"] = float(dg.contact_window_max)
        out["contact_time_fraction"] = float(
            dg.contact_window_above / dg.contact_window_samples
            if dg.contact_window_samples
            else math.nan
        )
        out["contact_onset_s"] = dg.contact_onset_s
    if dg.meter_window_samples:
        out.update(_meter_summary(dg))
    sp = an.spectrum
    if sp is not None:
        out["spectrum_peaks"] = spectrum_peaks(sp.orders, sp.gamma_xi)
    pts = an.poincare_points()
    if len(pts):
        out["poincare"] = {
            "points": pts.tolist(),
            "distinct_fraction": distinct_fraction(pts, scale=an.orbit_size()),
        }
    # an indicator never formed (the meters of a bag without them) is null, not NaN
    out["indicators_final"] = {
        k: (v if v is not None and math.isfinite(v) else None)
        for k, v in ((k, an.values.get(k)) for k in INDICATORS)
    }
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


#: a bag of at least this size gets its recording written beside the analysis even when a
#: reader process already shares the cores with it
RECORDING_BESIDE_READER_MIN_BYTES = 128 * 2**20


def analyze_to_dir(
    bag: str | Path,
    out_dir: str | Path,
    monitor_config: Path | None = None,
    overrides: dict[str, Any] | None = None,
    title: str = "",
    timeline: str = "offline",
    reader_process: bool | None = None,
    progress: Progress | None = None,
) -> dict[str, Any]:
    """``seal-rig analyze``: the monitor core over a bag -> DIR/summary.json and the report.

    Streams the bag (:func:`analyze_stream`): the seal's sigma and C0 from the first recorded
    report (unless ``overrides`` give both), then one pass over the blocks.

    ``timeline``: the events the report draws, the offline analysis's (``offline``) or those the
    live monitor published, recorded in the bag (``live``; a scenario's verdict is about them).
    ``reader_process``, ``progress``: as :func:`analyze_stream`'s (the seal's reports then read
    in the reader process too).
    """
    out = output_dir(out_dir)
    if reader_process is None:
        reader_process = use_reader_process(bag)
    # recording.rrd played from the bag by a process of its own while the analysis runs, where
    # that pays: beside an analysis in one process, or a long bag's reader process (measured:
    # a 45 MB bag's report beside its reader 6 % slower, 135 MB 2.5 % and 270 MB 8 % faster)
    beside = not reader_process or bag_bytes(bag) >= RECORDING_BESIDE_READER_MIN_BYTES
    with RecordingProcess(bag, out, timeline, beside=beside) as recording:
        return _analyze_report(
            bag,
            out,
            monitor_config,
            overrides,
            title,
            timeline,
            reader_process,
            progress,
            recording,
        )


def _analyze_report(
    bag: str | Path,
    out: Path,
    monitor_config: Path | None,
    overrides: dict[str, Any] | None,
    title: str,
    timeline: str,
    reader_process: bool,
    progress: Progress | None,
    recording: RecordingProcess,
) -> dict[str, Any]:
    """:func:`analyze_to_dir`'s analysis, report and summary; ``recording``: its rrd's writer."""
    given = {"surface_sigma", "clearance"} <= set(overrides or {})
    run = BagRun()
    if reader_process:
        # the seal's reports read by the reader process too, on its one opening of the bag
        with BagReaderProcess(bag, seal_reports=not given) as reader:
            header = reader.header()
            seal_source = header.seal_reports
            settings = settings_for(seal_source, monitor_config, overrides)
            result = _analyze_read(reader, header, settings, run, 0.05, progress=progress)
    else:
        with opened_bag(bag) as rig_bag:  # opened once for the seal reports and the pass
            seal_source = BagRun() if given else scan_seal_reports(rig_bag)
            settings = settings_for(seal_source, monitor_config, overrides)
            result = analyze_stream(rig_bag, settings, run, progress=progress)
    if not given:  # what settings_for read, should the stream have had no alarm or report
        run.diagnostics = run.diagnostics or seal_source.diagnostics
    summary = run_summary(run, settings, result)
    summary["bag_damaged"] = run.damaged
    summary["timeline"] = timeline

    def files_in_place(files: list[Path]) -> None:
        # the run's files before the page that links those in the folder (not a race with
        # the recording's process): the recording ended, summary.json written
        summary["report"] = [str(p) for p in files]
        summary["recording"] = recording.result()
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))

    # the offline levels end the recording (docs/viewing.md); handed over once the report's
    # figure child is forked (the hand-over is a thread)
    write_report(
        run,
        settings,
        result,
        summary,
        out,
        title,
        before_drawing=lambda: recording.levels(summary),
        before_page=files_in_place,
    )
    return summary
