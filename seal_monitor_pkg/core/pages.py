"""HTML pages a person reads: numbers rounded to what they mean, tables, the run report's page.

Every page is self-contained: one HTML file, its style inline, no script, no network; the
figures are PNGs in the same folder, linked by name. The layout reads on a phone too (the
viewport is the device's, wide tables scroll sideways in their own box, images shrink to fit).

Numbers are shown to 4 significant digits (:func:`number`), with SI prefixes where the unit
takes them (:func:`quantity`: 2.867 µm, 1.23 mN), data times as ``12.35 s`` or "before the first
frame" when the monitor had not analysed one yet (a NaN time), lists and mappings as small
tables (:func:`value_html`): no raw JSON, no ``nan``.

:func:`run_report` is the page of ``seal-rig run`` and ``seal-rig analyze``
(:func:`~seal_monitor_pkg.core.report.write_report` writes it); the scenario report, the
catalogue index and a sweep's index (``seal_sim_pkg.app.pages``) are built from the same parts.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from .settings import INDICATORS

__all__ = [
    "BEFORE_FIRST_FRAME",
    "FIGURE_CAPTIONS",
    "RUN_FILES",
    "alarm_events_table",
    "data_time",
    "esc",
    "facts_table",
    "figure",
    "figures_html",
    "files_list",
    "indicators_table",
    "level_cell",
    "monitor_at_end",
    "number",
    "page",
    "percent",
    "quantity",
    "run_report",
    "spectrum_peaks_table",
    "steady_window_facts",
    "table",
    "value_html",
    "write_page",
]

#: a data time the monitor had not reached yet (its first report comes before its first frame)
BEFORE_FIRST_FRAME = "before the first frame"
#: shown where a figure was not measured (None, NaN)
MISSING = "–"

#: a run's files, linked from its report when they are in its folder
RUN_FILES = (
    ("summary.json", "these figures and every event (machine-readable)"),
    ("bag/", "the rosbag2 (MCAP) recording"),
    ("recording.rrd", "the recording for the Rerun viewer"),
    ("logs/", "each node's output"),
)

#: what each of the report's figures shows, in the order the pages show them
FIGURE_CAPTIONS = {
    "alarms": "Alarm timeline: the overall level and each indicator's, the ground truth's contact "
    "and fault windows below them when the bag holds the truth, the shaft speed above",
    "h_min": "Minimum film thickness h_min / C0 over the run (range per revolution) with the "
    "3σ and 4σ lines; below, the last 10 revolutions",
    "contact_force": "Axial asperity contact force over the run; below, the last 10 revolutions",
    "spectrum": "Order spectrum of the stator tilts at the end of the run: each tilt (left) and "
    "the full spectrum, forward and reverse whirl (right)",
    "waterfall": "Waterfall: the tilt order spectrum against time",
    "orbit": "Tilt orbit of the last 50 revolutions with the once-per-revolution (Poincare) points",
    "meters": "Meters: friction torque and power, leakage, face temperature and coning",
}

_CSS = """
:root{color-scheme:light}
body{font-family:"DejaVu Sans",system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;
 line-height:1.45;color:#1d1d1d;max-width:1120px;margin:0 auto;padding:0 14px 48px;
 -webkit-text-size-adjust:100%;text-size-adjust:100%}
h1{font-size:1.45em;margin:.7em 0 .25em;overflow-wrap:anywhere}
h2{font-size:1.15em;margin:1.7em 0 .4em;padding-bottom:.15em;border-bottom:1px solid #ddd}
p{margin:.45em 0}
.lead{color:#444}
.scroll{overflow-x:auto;-webkit-overflow-scrolling:touch;max-width:100%}
table{border-collapse:collapse;margin:.3em 0 .6em;font-size:.93em}
th,td{padding:4px 9px;text-align:left;vertical-align:top;border-bottom:1px solid #e6e6e6}
thead th{background:#f3f3f3;border-bottom:1px solid #cfcfcf}
tbody th{font-weight:normal;color:#333;background:#fafafa}
td.n{text-align:right;white-space:nowrap;font-variant-numeric:tabular-nums}
td table{margin:0;font-size:1em}
td table td,td table th{padding:1px 6px;border:0}
img{max-width:100%;height:auto;display:block;border:1px solid #eee}
figure{margin:.8em 0 1.4em}
figcaption{color:#555;font-size:.9em;margin-top:.25em}
code{font-family:"DejaVu Sans Mono",monospace;font-size:.88em;overflow-wrap:anywhere}
.verdict{font-size:1.15em;margin:.6em 0;padding:.55em .8em;border-radius:6px;border:2px solid}
.verdict.pass{border-color:#1a7f37;background:#eef8f0}
.verdict.fail{border-color:#c62828;background:#fdeeee}
.badge{display:inline-block;padding:.05em .45em;border-radius:4px;font-weight:bold;color:#fff}
.badge.PASS{background:#1a7f37}.badge.FAIL{background:#c62828}
.verdict .badge{font-size:1.35em;margin-right:.35em}
.OK{color:#1a7f37;font-weight:bold}.WARN{color:#a35c00;font-weight:bold}
.ERROR{color:#c62828;font-weight:bold}.STALE{color:#666;font-weight:bold}
.why{color:#8a1c1c}
table.catalogue td:nth-child(2){min-width:11em}table.catalogue td:nth-child(3){min-width:12em}
table.catalogue .note{font-size:.85em}
table.checks td:nth-child(2){min-width:13em}
.note{color:#555;font-size:.9em}
ul.files{padding-left:1.2em}
@media (max-width:600px){body{padding:0 8px 32px}th,td{padding:3px 5px}
 .verdict{font-size:1.05em}}
"""

_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
#: units that take an SI prefix (seconds do not: latencies and limits read in s side by side)
_PREFIXED_UNITS = ("m", "N", "rad", "W", "N m", "Pa")
_PREFIXES = {-12: "p", -9: "n", -6: "µ", -3: "m", 0: "", 3: "k", 6: "M"}


# ---------------------------------------------------------------------- numbers
def _finite(value: Any) -> float | None:
    if value is None or isinstance(value, bool):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


def number(value: Any, digits: int = 4, missing: str = MISSING) -> str:
    """``value`` to ``digits`` significant digits: 0.5734, 12.35, 1235, 123500, 1.2 × 10⁻⁵.

    Whole numbers (ints) stay whole; None and NaN give ``missing``.
    """
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    v = _finite(value)
    if v is None:
        return missing
    if v == 0.0:
        return "0"
    a = abs(v)
    if 10.0**digits <= a < 1e6:  # whole, rounded to the digits that mean something
        return f"{float(f'{v:.{digits}g}'):.0f}"
    if a < 1e-3 or a >= 1e6:
        mant, exp = f"{v:.{digits - 1}e}".split("e")
        if "." in mant:
            mant = mant.rstrip("0").rstrip(".")
        return f"{mant} × 10{str(int(exp)).translate(_SUPERSCRIPT)}"
    text = f"{v:.{digits}g}"
    return f"{v:.0f}" if "e" in text else text


def quantity(value: Any, unit: str, digits: int = 4, missing: str = MISSING) -> str:
    """A number with its unit, SI-prefixed where the unit takes one (2.867 µm, 64 N, 1.5 s)."""
    v = _finite(value)
    if v is None:
        return missing
    if unit in _PREFIXED_UNITS and v != 0.0:
        e3 = min(max(3 * math.floor(math.log10(abs(v)) / 3), -12), 6)
        if unit == "m" and 1e-7 <= abs(v) < 1e-3:
            e3 = -6  # film thickness, roughness, clearance: in µm, as the field gives them
        # 999.96 µm rounds to 1000 µm: take the next prefix
        if abs(float(f"{v / 10.0**e3:.{digits}g}")) >= 1000.0 and e3 < 6:
            e3 += 3
        return f"{number(v / 10.0**e3, digits)} {_PREFIXES[e3]}{unit}"
    if unit in ("", "-"):
        return number(v, digits)
    return f"{number(v, digits)} {unit}"


def data_time(value: Any) -> str:
    """A data time in s (``12.35 s``); "before the first frame" when it is NaN or missing."""
    return quantity(value, "s", missing=BEFORE_FIRST_FRAME)


def percent(fraction: Any, digits: int = 3) -> str:
    """A fraction as a percentage (0.2938 -> 29.4 %)."""
    v = _finite(fraction)
    return MISSING if v is None else f"{number(100.0 * v, digits)} %"


# ---------------------------------------------------------------------- HTML parts
def esc(text: Any) -> str:
    """Text escaped for HTML."""
    return html.escape(str(text), quote=True)


def level_cell(level: str) -> str:
    """An alarm level, coloured (OK, WARN, ERROR, STALE)."""
    return f'<span class="{esc(level)}">{esc(level)}</span>'


def table(
    head: Sequence[str],
    rows: Iterable[Sequence[str]],
    numeric: Sequence[int] = (),
    cls: str = "",
) -> str:
    """A table in its own sideways-scrolling box; ``head`` is text, the cells are HTML.

    ``numeric``: the columns right-aligned (numbers line up).
    """
    ths = "".join(f"<th>{esc(h)}</th>" for h in head)
    body = []
    for row in rows:
        cells = "".join(
            f'<td class="n">{c}</td>' if i in numeric else f"<td>{c}</td>"
            for i, c in enumerate(row)
        )
        body.append(f"<tr>{cells}</tr>")
    attr = f' class="{esc(cls)}"' if cls else ""
    return (
        f'<div class="scroll"><table{attr}><thead><tr>{ths}</tr></thead>'
        f"<tbody>{''.join(body)}</tbody></table></div>"
    )


def facts_table(rows: Iterable[tuple[str, str]], cls: str = "facts") -> str:
    """A two-column table: what (text), value (HTML)."""
    body = "".join(f"<tr><th>{esc(k)}</th><td>{v}</td></tr>" for k, v in rows)
    return f'<div class="scroll"><table class="{esc(cls)}"><tbody>{body}</tbody></table></div>'


def value_html(value: Any, unit: str = "") -> str:
    """Any summary value for a person: numbers rounded, mappings and lists as small tables."""
    if value is None:
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        return esc(quantity(value, unit) if unit else number(value))
    if isinstance(value, str):
        return esc(value) if value else MISSING
    if isinstance(value, Mapping):
        if not value:
            return MISSING
        rows = "".join(
            f"<tr><th>{esc(str(k).replace('_', ' '))}</th><td>{value_html(v, unit)}</td></tr>"
            for k, v in value.items()
        )
        return f"<table><tbody>{rows}</tbody></table>"
    if isinstance(value, (list, tuple)):
        if not value:
            return MISSING
        if all(isinstance(v, Mapping) for v in value):
            keys: list[str] = []
            for v in value:
                keys += [str(k) for k in v if str(k) not in keys]
            head = "".join(f"<th>{esc(k.replace('_', ' '))}</th>" for k in keys)
            rows = "".join(
                "<tr>" + "".join(f"<td>{value_html(v.get(k), unit)}</td>" for k in keys) + "</tr>"
                for v in value
            )
            return f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>"
        if all(isinstance(v, (list, tuple)) for v in value):
            return esc(f"{len(value)} rows")
        return ", ".join(value_html(v, unit) for v in value)
    return esc(value)


def figure(name: str, caption: str) -> str:
    """A PNG beside the page (by file name) with its caption."""
    stem = Path(name).stem
    return (
        f'<figure id="fig-{esc(stem)}"><img src="{esc(Path(name).name)}" '
        f'alt="{esc(caption)}"><figcaption>{esc(caption)}</figcaption></figure>'
    )


def figures_html(figures: Sequence[str | Path], skip: Sequence[str] = ()) -> str:
    """The run's PNGs in the order of :data:`FIGURE_CAPTIONS` (unknown ones after), captioned."""
    pngs = [Path(f) for f in figures if Path(f).suffix == ".png" and Path(f).stem not in skip]
    order = list(FIGURE_CAPTIONS)
    pngs.sort(key=lambda p: order.index(p.stem) if p.stem in order else len(order))
    return "".join(
        figure(p.name, FIGURE_CAPTIONS.get(p.stem, p.stem.replace("_", " "))) for p in pngs
    )


def files_list(folder: Path, entries: Sequence[tuple[str, str]]) -> str:
    """Links to the run's files that exist in ``folder``: (relative name, what it is)."""
    items = [
        f'<li><a href="{esc(name)}">{esc(name)}</a>: {esc(what)}</li>'
        for name, what in entries
        if (folder / name.rstrip("/")).exists()
    ]
    return f'<ul class="files">{"".join(items)}</ul>' if items else ""


def page(title: str, body: str) -> str:
    """A whole page: the document head (charset, phone viewport, inline style) and ``body``."""
    return (
        '<!doctype html>\n<html lang="en"><head><meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n"
        f"<body>\n{body}\n</body></html>\n"
    )


def write_page(path: Path, doc: str) -> Path:
    """Write ``doc`` to ``path`` whole (a temporary file renamed): a reader never sees half."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(doc, encoding="utf-8")
    os.replace(tmp, path)
    return path


# ---------------------------------------------------------------------- the monitor's tables
def alarm_events_table(events: Sequence[Mapping[str, Any]]) -> str:
    """Level changes: data time ("before the first frame" when NaN), level, message."""
    if not events:
        return '<p class="note">No level change.</p>'
    rows = [
        (
            esc(data_time(ev.get("data_time_s"))),
            level_cell(str(ev.get("level", ""))),
            esc(ev.get("message", "")),
        )
        for ev in events
    ]
    return table(("data time t", "level", "message"), rows, numeric=(0,), cls="events")


def indicators_table(
    values: Mapping[str, Any], setpoints: Mapping[str, tuple[float, float]] | None = None
) -> str:
    """The indicators' last values with their units (and setpoints when known)."""
    rows = []
    for name, v in values.items():
        spec = INDICATORS.get(name)
        unit = spec.unit if spec is not None else ""
        shown = {"-": "", "sigma": "σ"}.get(unit, unit)
        val = "not formed" if _finite(v) is None else quantity(v, shown)
        row = [esc(name.replace("_", " ")), esc(val)]
        if setpoints is not None:
            sp = setpoints.get(name)
            if sp is None:
                row += ["off", "off"]
            else:
                row += [esc(quantity(sp[0], shown)), esc(quantity(sp[1], shown))]
        row.append(esc(spec.description) if spec is not None else "")
        rows.append(row)
    head = ["indicator", "value"]
    if setpoints is not None:
        head += ["alert", "danger"]
    head.append("what it measures")
    return table(head, rows, numeric=(1, 2, 3) if setpoints is not None else (1,))


def spectrum_peaks_table(peaks: Sequence[Mapping[str, Any]]) -> str:
    """Spectrum peaks: shaft order and amplitude (µrad)."""
    rows = [
        (esc(number(p.get("order"))), esc(quantity(p.get("amplitude_rad"), "rad"))) for p in peaks
    ]
    return table(("shaft order", "amplitude"), rows, numeric=(0, 1))


def steady_window_facts(summary: Mapping[str, Any]) -> list[tuple[str, str]]:
    """summary.json's statistics of the steady window, one readable row each."""
    c0 = _finite(summary.get("monitor_settings", {}).get("clearance"))
    sig = _finite(summary.get("monitor_settings", {}).get("surface_sigma"))
    rows: list[tuple[str, str]] = []
    h = summary.get("h_min_over_C0")
    if isinstance(h, Mapping):
        lo, hi = _finite(h.get("min")), _finite(h.get("max"))
        text = f"{number(lo)} to {number(hi)} C0"
        if c0 is not None and lo is not None and hi is not None:
            text += f" ({quantity(lo * c0, 'm')} to {quantity(hi * c0, 'm')})"
        rows.append(("minimum film thickness h_min, range", esc(text)))
    if "h_min_over_sigma_min" in summary:
        text = f"{number(summary['h_min_over_sigma_min'])} σ"
        if sig is not None:
            text += f" (σ = {quantity(sig, 'm')})"
        rows.append(("thinnest film, in roughness σ", esc(text)))
    if "contact_force_max_N" in summary:
        rows.append(
            ("largest asperity contact force", esc(quantity(summary["contact_force_max_N"], "N")))
        )
    if "contact_time_fraction" in summary:
        rows.append(
            (
                "time in contact (contact force above 1 mN)",
                esc(percent(summary["contact_time_fraction"])),
            )
        )
    leak = summary.get("leakage_m3_s")
    if isinstance(leak, Mapping):
        mean, peak = _finite(leak.get("mean")), _finite(leak.get("max"))
        to_ml_min = 6.0e7
        rows.append(
            (
                "leakage, mean / largest",
                esc(
                    f"{number(None if mean is None else mean * to_ml_min)} / "
                    f"{number(None if peak is None else peak * to_ml_min)} ml/min"
                ),
            )
        )
    torque = summary.get("friction_torque_Nm")
    if isinstance(torque, Mapping):
        rows.append(
            (
                "friction torque, mean / largest",
                esc(
                    f"{quantity(torque.get('mean'), 'N m')} / {quantity(torque.get('max'), 'N m')}"
                ),
            )
        )
    power = summary.get("friction_power_W")
    if isinstance(power, Mapping):
        rows.append(("friction power, mean", esc(quantity(power.get("mean"), "W"))))
    if "face_temperature_max_K" in summary:
        rows.append(
            ("face temperature, highest", esc(quantity(summary["face_temperature_max_K"], "K")))
        )
    return rows


def _whole_run_facts(summary: Mapping[str, Any]) -> list[tuple[str, str]]:
    rows: list[tuple[str, str]] = []
    span = summary.get("data_time_span_s")
    if isinstance(span, (list, tuple)) and len(span) == 2:
        rows.append(
            (
                "data time recorded",
                esc(
                    f"t = {number(span[0])} to {number(span[1])} s "
                    f"({summary.get('samples', 0)} samples a channel)"
                ),
            )
        )
    if "contact_onset_s" in summary:
        onset = summary["contact_onset_s"]
        rows.append(
            (
                "first contact (contact force above 1 mN)",
                esc("no contact" if onset is None else f"t = {data_time(onset)}"),
            )
        )
    poinc = summary.get("poincare")
    if isinstance(poinc, Mapping):
        pts = poinc.get("points") or []
        rows.append(
            (
                "once-per-revolution points (Poincare)",
                esc(
                    f"{len(pts)} points, {percent(poinc.get('distinct_fraction'))} of them distinct"
                ),
            )
        )
    return rows


def _bag_notes(summary: Mapping[str, Any]) -> str:
    bag = summary.get("bag")
    notes = []
    if isinstance(bag, Mapping):
        damaged = list(bag.get("damaged") or [])
        if damaged:
            notes.append(
                f"{len(damaged)} damaged split file(s) skipped: " + ", ".join(map(str, damaged))
            )
        if bag.get("undecodable_messages"):
            notes.append(f"{bag['undecodable_messages']} undecodable message(s) skipped")
    return "".join(f'<p class="why">Bag: {esc(n)}.</p>' for n in notes)


def run_report(
    summary: Mapping[str, Any],
    figures: Sequence[str | Path],
    title: str = "",
    events: Sequence[Mapping[str, Any]] | None = None,
    setpoints: Mapping[str, tuple[float, float]] | None = None,
    operating_change: str = "",
    folder: Path | None = None,
) -> str:
    """The page of a recorded run (``seal-rig run``, ``seal-rig analyze``).

    The headline figures over the steady window (the second half of the run's data time, as
    summary.json holds them), the alarm events and the alarm timeline, the monitor's indicators
    and spectrum peaks at the end of the run, then the figures. ``events``: the level changes
    the report draws (default the offline analysis's, ``summary["alarm_events"]``).
    ``operating_change``: how the operating point changed in the run ("" when it held: then the
    second half is a steady window), e.g. a scenario's bag analysed. ``folder``: where the page
    goes (the run's files there are linked).
    """
    live = summary.get("timeline") == "live"
    if events is None:
        events = summary.get("alarm_events", [])
    name = f"seal_rig run: {title}" if title else "seal_rig run"
    parts = [f"<h1>{esc(name)}</h1>"]
    sig = summary.get("monitor_settings", {}).get("surface_sigma")
    c0 = summary.get("monitor_settings", {}).get("clearance")
    parts.append(
        '<p class="lead">The monitor core over the recorded bag, SI units; the seal as the '
        f"monitor saw it: σ = {esc(quantity(sig, 'm'))}, C0 = {esc(quantity(c0, 'm'))}.</p>"
    )
    parts.append(_bag_notes(summary))
    if summary.get("samples", 0) < 4 or "data_time_span_s" not in summary:
        parts.append('<p class="why">The bag holds no block data: nothing to analyse.</p>')
        return page(name, "\n".join(parts))
    final = str(events[-1]["level"]) if events else "OK"
    parts.append(
        f"<p>Final alarm level: {level_cell(final)} after {len(events)} level change(s).</p>"
    )
    window = summary.get("steady_window_s") or [math.nan, math.nan]
    span = f"(t = {esc(number(window[0]))} to {esc(number(window[1]))} s)"
    if operating_change:
        parts.append(f"<h2>Second half of the run {span}</h2>")
        parts.append(
            f'<p class="note">The operating point changed in the run ({esc(operating_change)}): '
            "these are the figures of its second half, not of a steady state.</p>"
        )
    else:
        parts.append(f"<h2>Steady second half of the run {span}</h2>")
    parts.append(facts_table(steady_window_facts(summary)))
    parts.append("<h2>The whole run</h2>")
    parts.append(facts_table(_whole_run_facts(summary)))
    who = (
        "the live monitor's, as recorded in the bag"
        if live
        else "the monitor core's over the bag (offline)"
    )
    parts.append(f"<h2>Alarm events: overall level changes, {esc(who)}</h2>")
    parts.append(alarm_events_table(events))
    if any(Path(f).stem == "alarms" for f in figures):
        parts.append(figure("alarms.png", FIGURE_CAPTIONS["alarms"]))
    parts.append(monitor_at_end(summary, setpoints))
    parts.append("<h2>Figures</h2>")
    parts.append(figures_html(figures, skip=("alarms",)))
    files = files_list(folder, RUN_FILES) if folder is not None else ""
    if files:
        parts.append("<h2>Files</h2>" + files)
    return page(name, "\n".join(p for p in parts if p))


def monitor_at_end(
    summary: Mapping[str, Any], setpoints: Mapping[str, tuple[float, float]] | None = None
) -> str:
    """The indicators and the spectrum's peaks at the end of the run; each indicator's changes."""
    parts = []
    ind = summary.get("indicators_final")
    if isinstance(ind, Mapping) and ind:
        parts.append("<h2>Indicators at the end of the run</h2>")
        parts.append(indicators_table(ind, setpoints))
    changes = summary.get("indicator_events") or []
    if changes:
        rows = [
            (
                esc(data_time(e.get("data_time_s"))),
                esc(str(e.get("indicator", "")).replace("_", " ")),
                level_cell(str(e.get("level", ""))),
                esc(e.get("reason", "")),
            )
            for e in changes
        ]
        parts.append(
            f"<details><summary>Each indicator's level changes ({len(changes)})</summary>"
            + table(("data time t", "indicator", "level", "reason"), rows, numeric=(0,))
            + "</details>"
        )
    peaks = summary.get("spectrum_peaks")
    if peaks:
        parts.append("<h2>Largest peaks of the tilt order spectrum at the end of the run</h2>")
        parts.append(spectrum_peaks_table(peaks))
    return "\n".join(parts)
