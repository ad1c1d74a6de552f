"""The rig's view in Rerun: the viewer's layout, batches sent as columns, bags played, .rrd files.

The viewer is optional: nothing here imports ``rerun`` until a function that needs it runs
(:func:`rerun_module` says how to install it when it is missing), so the rig, the reports and
this module import without it. What is drawn comes from :class:`~.view.ViewReducer`; this
module sends it:

* time series with ``send_columns`` (each point at its own sample time on the ``data_time``
  timeline), the 3 sigma and 4 sigma lines of h_min beside h_min;
* the orbit as a line strip and points (``orbit/``), the order spectrum as a bar chart over
  the orders (``spectrum/whirl``), the alarm and indicator levels and the truth's contact as
  state changes (``alarm/``, ``truth/contact``), the alarm's level changes as a text log;
* :func:`play_bag`: a bag's streams through the reducer into a recording, paced at a rate;
  :func:`write_recording`: a bag as ``recording.rrd`` (every report writes one), the alarm
  taken from the report's own analysis when it has one.

Entity names: :mod:`seal_sim_pkg.interface.view`; docs/viewing.md shows the layout.
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .blocks import BlockFormatError, block_from_cdr, unpack_block
from .contract import (
    BLOCK_KIND,
    METER_KIND,
    SIMULATOR_HARDWARE_ID,
    TOPIC_ALARM,
    TOPIC_DIAGNOSTICS,
    TOPIC_METERS,
    TOPIC_TRUTH,
    absolute,
)
from .view import (
    ALARM_LOG_ENTITY,
    ALARM_OVERALL_ENTITY,
    FOUR_SIGMA_ENTITY,
    ORBIT_PATH_ENTITY,
    ORBIT_REVOLUTION_ENTITY,
    SERIES_ENTITIES,
    SPECTRUM_ENTITY,
    THREE_SIGMA_ENTITY,
    TIMELINE,
    TRUTH_CONTACT_ENTITY,
    ViewBatch,
    ViewReducer,
)

__all__ = [
    "APPLICATION_ID",
    "LEVEL_COLORS",
    "RERUN_VERSION",
    "SERIES_COLORS",
    "RerunSink",
    "ViewerUnavailableError",
    "blueprint",
    "play_bag",
    "rerun_module",
    "viewer_url",
    "write_recording",
]

#: the Rerun application id of every recording of the rig
APPLICATION_ID = "seal_rig"
#: the rerun-sdk release the view is written and tested against (setup.py extra ``view``)
RERUN_VERSION = "0.47"
#: the viewer's time window of the time series: the last this many seconds of data time
WINDOW_S = 10.0

#: RGB of each time series (h_min's magenta is what the browser test looks for)
SERIES_COLORS: dict[str, tuple[int, int, int]] = {
    "tilt/gamma_xi": (31, 119, 180),
    "tilt/gamma_eta": (255, 127, 14),
    "tilt/u_z": (44, 160, 44),
    "film/h_min": (230, 0, 230),
    THREE_SIGMA_ENTITY: (214, 39, 40),
    FOUR_SIGMA_ENTITY: (255, 160, 0),
    "contact/f_z": (214, 39, 40),
    "meters/shaft_speed": (23, 190, 207),
    "meters/leakage": (31, 119, 180),
    "meters/friction_torque": (140, 86, 75),
    "meters/face_temperature": (188, 189, 34),
}
_SERIES_NAMES = {
    "tilt/gamma_xi": "gamma_xi [rad]",
    "tilt/gamma_eta": "gamma_eta [rad]",
    "tilt/u_z": "u_z [m]",
    "film/h_min": "h_min [m]",
    THREE_SIGMA_ENTITY: "3 sigma [m]",
    FOUR_SIGMA_ENTITY: "4 sigma [m]",
    "contact/f_z": "f_z [N]",
    "meters/shaft_speed": "shaft speed [rad/s]",
    "meters/leakage": "leakage [m^3/s]",
    "meters/friction_torque": "friction torque [N m]",
    "meters/face_temperature": "face temperature [K]",
}
#: RGBA of the alarm levels and of the truth's states in the state timeline
LEVEL_COLORS: dict[str, int] = {
    "OK": 0x2CA02CFF,
    "WARN": 0xFFB000FF,
    "ERROR": 0xD62728FF,
    "STALE": 0x7F7F7FFF,
    "no contact": 0x2CA02CFF,
    "contact": 0xD62728FF,
}
_TEXT_LEVELS = {"OK": "INFO", "WARN": "WARN", "ERROR": "ERROR", "STALE": "DEBUG"}


class ViewerUnavailableError(RuntimeError):
    """rerun-sdk is not installed (the viewer is optional): the message says how to get it."""


def rerun_module() -> Any:
    """The ``rerun`` module, or :class:`ViewerUnavailableError` saying how to install it."""
    try:
        import rerun
    except ImportError as exc:
        raise ViewerUnavailableError(
            f"the viewer needs rerun-sdk {RERUN_VERSION}: pip install 'rerun-sdk~="
            f"{RERUN_VERSION}.0' (or the package's extra: pip install 'seal_rig[view]')"
        ) from exc
    return rerun


def blueprint(probes: int = 0) -> Any:
    """The operator display: time series left; orbit, spectrum, states and alarm log right."""
    rr = rerun_module()
    rrb = rr.blueprint
    window = rrb.VisibleTimeRange(
        TIMELINE,
        start=rrb.TimeRangeBoundary.cursor_relative(seconds=-WINDOW_S),
        end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0),
    )

    def series(name: str, *entities: str) -> Any:
        return rrb.TimeSeriesView(
            name=name, origin="/", contents=[f"/{e}" for e in entities], time_ranges=[window]
        )

    left = [
        series("tilt", "tilt/gamma_xi", "tilt/gamma_eta"),
        series("u_z", "tilt/u_z"),
        series("h_min", "film/h_min", THREE_SIGMA_ENTITY, FOUR_SIGMA_ENTITY),
        series("contact force", "contact/f_z"),
        series("leakage", "meters/leakage"),
        series("friction torque", "meters/friction_torque"),
    ]
    right = [
        rrb.Spatial2DView(name="orbit (gamma_xi, gamma_eta up)", origin="/orbit"),
        rrb.BarChartView(name="order spectrum (whirl)", origin="/spectrum"),
        rrb.StateTimelineView(
            name="alarm states and truth",
            origin="/",
            contents=[f"/{ALARM_OVERALL_ENTITY}", "/alarm/**", f"/{TRUTH_CONTACT_ENTITY}"],
            time_ranges=[window],
        ),
        series("shaft speed", "meters/shaft_speed"),
        rrb.TextLogView(name="alarm log", origin=f"/{ALARM_LOG_ENTITY}"),
    ]
    if probes:
        left.append(series("probe gaps", *(f"film/probe_{k}" for k in range(probes))))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*left),
            rrb.Vertical(*right, row_shares=[3, 2, 2, 1, 1]),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=True,
    )


class RerunSink:
    """Sends :class:`~.view.ViewBatch` es to a Rerun recording stream (a viewer or a file)."""

    def __init__(self, recording: Any) -> None:
        self.rr = rerun_module()
        self.rec = recording
        self._styled: set[str] = set()
        #: points and messages sent so far
        self.points_sent = 0
        self.batches_sent = 0

    def _style(self, entity: str) -> None:
        if entity in self._styled:
            return
        self._styled.add(entity)
        rr = self.rr
        if entity in SERIES_COLORS or entity.startswith("film/probe_"):
            style = rr.SeriesLines(
                colors=[SERIES_COLORS.get(entity, (127, 127, 127))],
                names=[_SERIES_NAMES.get(entity, entity.split("/")[-1] + " [m]")],
                widths=[2.0 if entity == "film/h_min" else 1.5],
            )
            self.rec.log(entity, style, static=True)
        elif entity.startswith(("alarm/", "truth/")) and entity != ALARM_LOG_ENTITY:
            names = list(LEVEL_COLORS)
            self.rec.log(
                entity,
                rr.StateConfiguration(values=names, colors=[LEVEL_COLORS[n] for n in names]),
                static=True,
            )

    def send(self, batch: ViewBatch) -> None:
        """Send a batch: series as columns, orbits, spectra, states and the alarm's log."""
        rr = self.rr
        rec = self.rec
        for entity, (t, y) in batch.series.items():
            if not t.size:
                continue
            self._style(entity)
            rec.send_columns(
                entity,
                indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                columns=rr.Scalars.columns(scalars=y),
            )
            self.points_sent += t.size
        for orbit in batch.orbits:
            rec.set_time(TIMELINE, duration=orbit.t)
            flip = np.array([1.0, -1.0])  # Rerun's 2D views draw y downward: gamma_eta up
            rec.log(
                ORBIT_PATH_ENTITY,
                rr.LineStrips2D([orbit.path * flip], radii=-1.0, colors=[(31, 119, 180)]),
            )
            rec.log(
                ORBIT_REVOLUTION_ENTITY,
                rr.Points2D(orbit.revolution_points * flip, radii=-4.0, colors=[(214, 39, 40)]),
            )
        for sp in batch.spectra:
            rec.set_time(TIMELINE, duration=sp.t)
            rec.log(SPECTRUM_ENTITY, rr.BarChart(sp.amplitude, abscissa=sp.orders))
        for entity, changes in batch.states.items():
            self._style(entity)
            rec.send_columns(
                entity,
                indexes=[rr.TimeColumn(TIMELINE, duration=[t for t, _ in changes])],
                columns=rr.StateChange.columns(state=[s for _, s in changes]),
            )
        for t_log, level, message in batch.log:
            rec.set_time(TIMELINE, duration=t_log)
            rec.log(
                ALARM_LOG_ENTITY,
                rr.TextLog(f"{level}: {message}", level=_TEXT_LEVELS.get(level, "INFO")),
            )
        self.batches_sent += 1


def viewer_url(web_port: int, grpc_url: str) -> str:
    """The address of the served web viewer connected to the relay at ``grpc_url``."""
    from urllib.parse import quote

    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_url, safe='')}"


# ---------------------------------------------------------------------- bags
def _decoder() -> Callable[[bytes, str], Any]:
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    return store.deserialize_cdr


def _level(msg: Any) -> int:
    level = msg.level
    return int(level if isinstance(level, int) else level[0])


#: block topics (absolute) -> the reducer's stream names
_BAG_BLOCKS = {absolute(t): k for t, k in BLOCK_KIND.items()} | {absolute(TOPIC_METERS): METER_KIND}


def feed_message(reducer: ViewReducer, topic: str, msg: Any, alarms: bool = True) -> bool:
    """Feed one deserialised message of a bag topic to the reducer; False if it was unusable."""
    stream = _BAG_BLOCKS.get(topic)
    if stream is not None:
        try:
            channels, rows = unpack_block(msg)
        except (BlockFormatError, ValueError):
            return False
        reducer.add_block(stream, channels, rows)
    elif topic == absolute(TOPIC_TRUTH):
        reducer.add_truth({kv.key: kv.value for kv in msg.values})
    elif topic == absolute(TOPIC_ALARM):
        if alarms:
            reducer.add_alarm(_level(msg), msg.message, {kv.key: kv.value for kv in msg.values})
    elif topic == TOPIC_DIAGNOSTICS:
        for st in msg.status:
            if st.hardware_id == SIMULATOR_HARDWARE_ID:
                reducer.add_seal({kv.key: kv.value for kv in st.values})
    return True


#: the bag topics the view reads
VIEW_TOPICS = (
    *_BAG_BLOCKS,
    absolute(TOPIC_TRUTH),
    absolute(TOPIC_ALARM),
    TOPIC_DIAGNOSTICS,
)


@contextlib.contextmanager
def _opened(bag: str | Path | Any) -> Iterator[Any]:
    """A bag folder opened (and closed after), or a :class:`~.bags.RigBag` already open as it is."""
    from .bags import RigBag, open_bag

    if isinstance(bag, RigBag):
        yield bag
        return
    with open_bag(bag) as rig_bag:
        yield rig_bag


def play_bag(
    bag: str | Path | Any,
    reducer: ViewReducer,
    send: Callable[[ViewBatch], None],
    rate: float = 1.0,
    flush_period_s: float = 0.5,
    stop: threading.Event | None = None,
    alarms: bool = True,
    until_s: float | None = None,
) -> dict[str, Any]:
    """Play a bag's streams through ``reducer`` into ``send``, paced by the recorded timestamps.

    ``rate``: 1 plays at the recorded speed, 2 twice as fast, 0 as fast as possible; a batch
    goes to ``send`` every ``flush_period_s`` of wall time (of recording at rate 0) and at the
    end: fewer, larger batches are less work for the viewer, which takes each as a chunk.
    ``stop`` ends the play early. ``alarms``: take the recorded ``seal/contact_alarm`` (False:
    the caller feeds the levels itself). ``until_s``: stop once the data time passes it (the
    view then shows the run as it was at that time). ``bag``: a folder or an open ``RigBag``.
    Returns counts.
    """
    if not (math.isfinite(rate) and 0.0 <= rate <= 1000.0):
        raise ValueError(f"rate = {rate!r} is out of range: must be in [0, 1000] (0: fastest)")
    decode = _decoder()
    unusable = 0
    messages = 0
    with _opened(bag) as rig_bag:
        topics = [t for t in VIEW_TOPICS if t in rig_bag.topics]
        wall0 = time.monotonic()
        first_ns: int | None = None
        last_flush_wall = wall0
        last_flush_ns = 0
        for topic, msgtype, ts, raw in rig_bag.messages(topics):
            if (stop is not None and stop.is_set()) or (
                until_s is not None and reducer.t > until_s
            ):
                break
            if first_ns is None:
                first_ns = last_flush_ns = ts
            if rate > 0.0:
                due = wall0 + (ts - first_ns) * 1e-9 / rate
                wait = due - time.monotonic()
                if wait > 0.0:
                    if stop is not None:
                        if stop.wait(wait):
                            break
                    else:
                        time.sleep(wait)
            stream = _BAG_BLOCKS.get(topic)
            block = block_from_cdr(raw) if stream is not None else None
            if block is not None and stream is not None:  # the common case: not deserialised
                messages += 1
                reducer.add_block(stream, *block)
            else:
                try:
                    msg = decode(raw, msgtype)
                except Exception:  # a damaged message: counted, the play goes on
                    unusable += 1
                    continue
                messages += 1
                if not feed_message(reducer, topic, msg, alarms):
                    unusable += 1
            now = time.monotonic()
            if (rate > 0.0 and now - last_flush_wall >= flush_period_s) or (
                rate == 0.0 and ts - last_flush_ns >= flush_period_s * 1e9
            ):
                send(reducer.take())
                last_flush_wall, last_flush_ns = now, ts
    send(reducer.take(final=True))
    return {"messages": messages, "unusable": unusable, "blocks": dict(reducer.blocks)}


def _report_levels(reducer: ViewReducer, summary: Mapping[str, Any], t0: float) -> None:
    """The levels of a report's offline analysis: every indicator OK at ``t0``, then its events."""
    for name in summary.get("indicators_final") or {}:
        reducer.add_level(t0, name, "OK")
    events: list[tuple[float, str, str, str]] = []
    for ev in summary.get("alarm_events") or []:
        events.append((float(ev["data_time_s"]), "overall", ev["level"], ev.get("message", "")))
    for ev in summary.get("indicator_events") or []:
        events.append((float(ev["data_time_s"]), ev["indicator"], ev["level"], ""))
    for t, name, level, message in sorted(events, key=lambda e: e[0]):
        reducer.add_level(t if math.isfinite(t) else t0, name, level, message)


def _bag_header(bag: str | Path | Any) -> tuple[float, int, int]:
    """(data time of the first tilt block, samples of the tilt stream, probes) of a bag."""
    decode = _decoder()
    kinds = {absolute(t): k for t, k in BLOCK_KIND.items() if k in ("tilt", "film")}
    t0, samples, probes = math.nan, 0, 0
    with _opened(bag) as rig_bag:
        for topic, kind in kinds.items():
            info = rig_bag.topics.get(topic)
            if info is None:
                continue
            for _, msgtype, _, raw in rig_bag.messages([topic]):
                try:
                    channels, rows = unpack_block(decode(raw, msgtype))
                except Exception:
                    continue
                if kind == "tilt" and rows.shape[0]:
                    t0, samples = float(rows[0, 0]), rows.shape[0] * info.count
                elif kind == "film":
                    probes = sum(c.startswith("probe_") for c in channels)
                break
    return t0, samples, probes


def write_recording(
    bag: str | Path,
    out_dir: str | Path,
    summary: Mapping[str, Any] | None = None,
    max_points_per_channel: int = 500_000,
    max_frames: int = 3000,
) -> str | None:
    """Write ``out_dir/recording.rrd``: the bag as the live view shows it (``rerun FILE``).

    The alarm and indicator levels are the report's own (``summary``'s ``alarm_events`` and
    ``indicator_events`` of the offline analysis) unless the report's timeline is ``live`` or
    there is no summary: then those the live monitor published, recorded in the bag. Long bags
    are drawn with coarser envelopes, at most ``max_points_per_channel`` points a channel
    (1024 a second of data up to 8 min), and at most ``max_frames`` orbits and spectra (one
    every 0.1 s of data up to 5 min). Returns the file, or None when rerun-sdk is not
    installed or the recording fails (a warning says why): the report goes on without it.
    """
    try:
        rerun_module()
    except ViewerUnavailableError:
        return None
    try:
        return _write_recording(
            bag, Path(out_dir) / "recording.rrd", summary, max_points_per_channel, max_frames
        )
    except Exception as exc:  # the report is what matters: it must not be lost to its recording
        import warnings

        warnings.warn(f"recording.rrd not written: {exc!r}", RuntimeWarning, stacklevel=2)
        return None


def _write_recording(
    bag: str | Path,
    path: Path,
    summary: Mapping[str, Any] | None,
    max_points_per_channel: int,
    max_frames: int,
) -> str:
    rr = rerun_module()
    with _opened(bag) as rig_bag:  # opened once for its header and the play
        return _record(rr, rig_bag, path, summary, max_points_per_channel, max_frames)


def _record(
    rr: Any,
    bag: Any,
    path: Path,
    summary: Mapping[str, Any] | None,
    max_points_per_channel: int,
    max_frames: int,
    levels_later: Callable[[], Mapping[str, Any]] | None = None,
) -> str:
    """The recording of ``bag`` into ``path``.

    The report's levels from ``summary`` (see :func:`write_recording`) or, once the streams are
    in, from ``levels_later()``'s summary (a report whose analysis runs meanwhile:
    :mod:`.recording_process`).
    """
    t0, samples, probes = _bag_header(bag)
    bins, period = 512.0, 0.1
    if samples and math.isfinite(t0):
        span_s = samples / 20480.0  # the rig's default rate: the bound is a bound of size
        bins = min(bins, max(1.0, max_points_per_channel / 2.0 / max(span_s, 1e-9)))
        period = min(60.0, max(period, span_s / max_frames))
    reducer = ViewReducer(bins_per_second=bins, period_s=period)
    offline = levels_later is not None or (
        summary is not None and summary.get("timeline", "offline") != "live"
    )
    if offline and summary is not None and math.isfinite(t0):
        _report_levels(reducer, summary, t0)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=f"report-{path.resolve()}")
    rec.save(str(path), default_blueprint=blueprint(probes))
    sink = RerunSink(rec)
    try:
        play_bag(bag, reducer, sink.send, rate=0.0, flush_period_s=1.0, alarms=not offline)
        if levels_later is not None:
            later = levels_later()
            if math.isfinite(t0):  # the same states and log a reducer of their own forms
                levels = ViewReducer(bins_per_second=bins, period_s=period)
                _report_levels(levels, later, t0)
                sink.send(levels.take())
    finally:
        rec.flush()
        rec.disconnect()
    return str(path)


def entities_of(path: str | Path) -> dict[str, tuple[float, float]]:
    """The entities of an .rrd file with their data-time range (s): what a viewer opens."""
    import warnings

    rr = rerun_module()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a file still being written has no footer yet
        store = rr.chunk.RrdReader(str(path)).stream().collect()
    out: dict[str, tuple[float, float]] = {}
    for chunk in store.stream():
        entity = str(chunk.entity_path).lstrip("/")
        if entity.startswith("__") or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if TIMELINE not in batch.schema.names:
            continue
        col = batch.column(TIMELINE).cast("int64").to_numpy(zero_copy_only=False)
        if not col.size:
            continue
        lo, hi = float(col.min()) * 1e-9, float(col.max()) * 1e-9
        if entity in out:
            lo, hi = min(lo, out[entity][0]), max(hi, out[entity][1])
        out[entity] = (lo, hi)
    return out


def series_entities() -> Iterable[str]:
    """The time-series entities of the view (probe gaps aside)."""
    return SERIES_ENTITIES.values()


def free_port(requested: int | None, default: int, what: str) -> int:
    """A TCP port on 127.0.0.1 for ``what``.

    ``requested`` (refused by name when taken), else ``default`` when free, else a free one.
    """
    import socket

    def usable(port: int) -> bool:
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
        return True

    if requested:
        if not 1 <= requested <= 65535:
            raise ValueError(f"{what} = {requested} is out of range: must be in [1, 65535]")
        if not usable(requested):
            raise ValueError(f"{what} = {requested}: the port is in use; choose another")
        return requested
    if usable(default):
        return default
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def serve(
    recording: Any,
    grpc_port: int | None = None,
    web_port: int | None = None,
    open_browser: bool = True,
    save: str | Path | None = None,
    probes: int = 3,
    server_memory_limit: str = "1GiB",
) -> tuple[str, str]:
    """Serve ``recording`` on localhost: a Rerun relay and the web viewer connected to it.

    Ports: the ones asked for, else Rerun's defaults (9876, 9090) when free, else free ones.
    ``save``: also write what is sent to this .rrd file. The relay keeps the last
    ``server_memory_limit`` of data for viewers that connect late. Returns (viewer URL,
    relay URL).
    """
    rr = rerun_module()
    grpc = free_port(grpc_port, 9876, "grpc_port")
    web = free_port(web_port, 9090, "web_port")
    sinks = [rr.RelayServerSink(port=grpc, server_memory_limit=server_memory_limit)]
    if save:
        sinks.append(rr.FileSink(str(save)))
    recording.set_sinks(*sinks, default_blueprint=blueprint(probes))
    relay = f"rerun+http://127.0.0.1:{grpc}/relay"
    rr.serve_web_viewer(web_port=web, open_browser=open_browser, connect_to=relay)
    return viewer_url(web, relay), relay
