"""The pages of a scenario run, a catalogue run and a sweep (HTML, read before result.json).

* :func:`write_scenario_report`: ``DIR/NAME/report.html``: the verdict first (PASS / FAIL, and
  for a failed run which expectation and why), the expectations as written with what was
  measured, the alarm timeline against the truth (alarms.png) right under them, then the
  scenario, the ground truth over the whole run, the alarm events and the figures;
* :func:`write_catalogue_index`: ``DIR/index.html`` of a run of several scenarios: one row per
  scenario (verdict, detection latency, false alarms, rig and wall time, links to its report and
  bag), failures first, the figures of the JUnit file;
* :func:`write_sweep_index`: a sweep's ``maps/index.html``: the maps, the cases per regime, the
  slowest and the failed cases.

Built from the parts of :mod:`seal_monitor_pkg.core.pages` (self-contained pages, numbers
rounded with their units, no raw JSON, no ``nan``). The pages only read the results:
``result.json``, ``summary.json`` and the JUnit file are written as before.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol, TypeGuard

import yaml

from seal_monitor_pkg.core.pages import (
    FIGURE_CAPTIONS,
    alarm_events_table,
    data_time,
    esc,
    facts_table,
    figure,
    figures_html,
    files_list,
    level_cell,
    monitor_at_end,
    number,
    page,
    percent,
    quantity,
    table,
    value_html,
    write_page,
)

from ..core.params import PARAMETER_SPECS, SIMULATOR_NODE_SPECS
from ..core.scenario import Scenario, TruthRecord


class ResultLike(Protocol):
    """A scenario's result (:class:`seal_sim_pkg.app.scenario.ScenarioResult`)."""

    def as_json(self) -> dict[str, Any]:
        """The result as result.json holds it."""


__all__ = [
    "describe_expectation",
    "measured_text",
    "write_catalogue_index",
    "write_scenario_report",
    "write_sweep_index",
]

#: a scenario run's files, linked from its report when they exist
SCENARIO_FILES = (
    ("result.json", "the verdict and every measured figure (machine-readable)"),
    ("summary.json", "the monitor core's figures over the bag"),
    ("bag/", "the rosbag2 (MCAP) recording, every topic and the ground truth"),
    ("recording.rrd", "the recording for the Rerun viewer"),
    ("logs/", "each node's output"),
    ("report_error.txt", "why the figures could not be drawn"),
)

_ANCHORS = {
    "start": "the start",
    "contact_onset": "the first contact",
    "contact_end": "the end of the last contact",
    "fault_start": "the first fault",
    "fault_end": "the first fault's end",
    "call": "the first call",
}


def _badge(passed: bool) -> str:
    word = "PASS" if passed else "FAIL"
    return f'<span class="badge {word}">{word}</span>'


def _parse(text: str) -> dict[str, Any]:
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError:
        return {}
    return doc if isinstance(doc, dict) else {}


def describe_expectation(text: str) -> str:
    """An expectation as written in words.

    ``{alarm: WARN, after: contact_onset, within_s: 1.5}``: "WARN or worse within 1.5 s of the
    first contact".
    """
    e = _parse(text)
    after = _ANCHORS.get(str(e.get("after", "start")), str(e.get("after", "start")))
    if "never" in e:
        if "within_s" in e:
            where = f"in the {number(e['within_s'])} s after {after}"
        else:
            where = "over the whole run" if after == "the start" else f"after {after}"
        return f"no {e['never']} or worse {where} (STALE apart)"
    if "alarm" in e:
        limits = []
        if "within_s" in e:
            limits.append(f"{number(e['within_s'])} s")
        if "within_revs" in e:
            limits.append(f"{number(e['within_revs'])} revolutions")
        return f"{e['alarm']} or worse within {' and '.join(limits)} of {after}"
    if "stale" in e:
        text_ = f"STALE within {number(e.get('within_s'))} s of {after}"
        if "recover_within_s" in e:
            text_ += f", back to OK within {number(e['recover_within_s'])} s of the fault's end"
        return text_
    if "no_alarm_without_contact" in e:
        return "every WARN or ERROR has contact in the truth around it (no false alarm)"
    if "never_ok_in_contact" in e:
        grace = []
        if e.get("grace_revs"):
            grace.append(f"{number(e['grace_revs'])} revolutions")
        if e.get("grace_s"):
            grace.append(f"{number(e['grace_s'])} s")
        past = f", past {' or '.join(grace)} after each onset" if grace else ""
        return f"never OK while the faces touch{past} (WARN, ERROR or STALE)"
    if "max_changes_per_min" in e:
        return f"at most {number(e['max_changes_per_min'])} level changes per minute"
    if "final" in e:
        return f"the level at the end is {e['final']}"
    if "reset" in e:
        return f"alarm_reset call {e.get('at_call', 1)} is {e['reset']}"
    return text


def measured_text(expectation: str, measured: Mapping[str, Any]) -> str:
    """What a check measured, in words and units (HTML)."""
    m = dict(measured)
    e = _parse(expectation)
    if not m:
        return "not measured"
    if "latency_s" in m:
        if m["latency_s"] is None:
            return "no such alarm"
        return esc(
            f"{m.get('level', '')} after {quantity(m['latency_s'], 's')} "
            f"({number(m.get('latency_revs'))} rev)"
        ).strip()
    if "violations" in m:
        n = int(m["violations"])
        if not n:
            return "0 violations"
        return esc(f"{n} violation{'s' * (n > 1)}, the first at t = {data_time(m.get('first_s'))}")
    if "false_alarms" in m:
        return esc(f"{m['false_alarms']} false alarm{'s' * (m['false_alarms'] != 1)}")
    if "ok_in_contact" in m:
        n = int(m["ok_in_contact"])
        return esc(f"OK {n} time{'s' * (n != 1)} while the faces touch")
    if "stale_after_s" in m:
        if m["stale_after_s"] is None:
            return "no STALE"
        text = f"STALE after {quantity(m['stale_after_s'], 's')}"
        if "recovered_after_s" in m:
            rec = m["recovered_after_s"]
            text += (
                ", not back to OK"
                if rec is None
                else f", OK {quantity(rec, 's')} after the fault's end"
            )
        return esc(text)
    if "per_min" in m:
        return esc(f"{m.get('changes', 0)} changes, {number(m['per_min'])} per minute")
    if "final" in m:
        return f"ended {level_cell(str(m['final']))}"
    if "answer" in m:
        if m["answer"] is None:
            return esc(f"no answer (call {e.get('at_call', 1)} was not made)")
        return esc(str(m["answer"]))
    return value_html(m)


def _latency(r: Mapping[str, Any]) -> str:
    if r.get("detection_latency_s") is not None:
        return (
            f"{quantity(r['detection_latency_s'], 's')} "
            f"({number(r.get('detection_latency_revs'))} rev)"
        )
    return "not detected" if r.get("contact_spans") else "no contact"


def _headline(r: Mapping[str, Any]) -> str:
    n = len(r.get("checks", []))
    failed = [c for c in r.get("checks", []) if not c["passed"]]
    if r["passed"]:
        said = f"{n} of {n} expectations held."
    else:
        said = f"{len(failed)} of {n} expectations failed."
    return (
        f'<div class="verdict {"pass" if r["passed"] else "fail"}">{_badge(r["passed"])} '
        f"{esc(r['name'])}: {esc(said)}"
        + (
            "<ul>"
            + "".join(
                f"<li><code>{esc(c['expectation'])}</code>: "
                f'<span class="why">{esc(c["why"] or "failed")}</span></li>'
                for c in failed
            )
            + "</ul>"
            if failed
            else ""
        )
        + "</div>"
    )


def _key_figures(r: Mapping[str, Any]) -> str:
    return (
        "<p>Detection latency (first contact in the truth to the first WARN or ERROR): "
        f"<b>{esc(_latency(r))}</b>; false alarms: <b>{esc(r['false_alarms'])}</b>; "
        f"level changes: <b>{esc(number(r['level_changes_per_min']))} per minute</b>; "
        f"<b>{esc(quantity(r['rig_time_s'], 's'))}</b> of rig time in "
        f"<b>{esc(quantity(r['wall_time_s'], 's'))}</b> of wall time.</p>"
    )


def _expectations_table(r: Mapping[str, Any]) -> str:
    rows = []
    for i, c in enumerate(r.get("checks", []), start=1):
        written = c["expectation"]
        asks = describe_expectation(written) if written.startswith("{") else written
        result = _badge(c["passed"]) + (
            f' <span class="why">{esc(c["why"])}</span>' if c.get("why") else ""
        )
        rows.append(
            (
                str(i),
                f"<code>{esc(written)}</code>",
                esc(asks),
                measured_text(written, c.get("measured") or {}),
                result,
            )
        )
    return table(
        ("#", "expectation as written", "what it asks", "measured", "result"), rows, cls="checks"
    )


def _timeline(sc: Scenario) -> str:
    rows: list[tuple[float, str]] = []
    for st in sc.schedule:
        change = ", ".join(f"{k} = {_parameter(k, v)}" for k, v in st.set.items())
        rows.append((st.at, f"{st.name}: {change}" if change else st.name))
    for call in sc.calls:
        rows.append((call.at, f"the runner calls {call.call}"))
    for spec in sc.fault_specs:
        at = float(spec.get("at", 0.0))
        target = spec.get("channel") or spec.get("streams") or "every stream"
        dur = spec.get("duration")
        how = "to the end" if dur is None else f"for {number(dur)} s"
        extra = {
            k: v
            for k, v in spec.items()
            if k not in ("type", "at", "duration", "channel", "streams")
        }
        more = (
            " (" + ", ".join(f"{k} = {number(v) if _num(v) else v}" for k, v in extra.items()) + ")"
            if extra
            else ""
        )
        rows.append((at, f"fault: {spec.get('type')} on {target} {how}{more}"))
    if not rows:
        return '<p class="note">No operating change, call or fault: one steady operating point.</p>'
    rows.sort(key=lambda x: x[0])
    return table(
        ("data time t", "what happens"),
        [(esc(data_time(t)), esc(text)) for t, text in rows],
        numeric=(0,),
    )


def _num(v: Any) -> TypeGuard[float]:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _parameter(name: str, value: Any) -> str:
    """A simulator parameter's value with its unit (``surface_sigma``: 0.3 µm)."""
    if not _num(value):
        return str(value)
    spec = PARAMETER_SPECS.get(name)
    if spec is None and name in SIMULATOR_NODE_SPECS:
        spec = SIMULATOR_NODE_SPECS[name][0]
    return quantity(value, spec.unit if spec is not None else "")


def _scenario_facts(sc: Scenario) -> list[tuple[str, str]]:
    rows = [
        ("seal (preset)", f"<code>{esc(sc.preset)}</code>"),
        ("duration", esc(quantity(sc.duration_s, "s") + " of rig time")),
        (
            "pace",
            esc("as fast as possible" if sc.pace == 0 else f"{number(sc.pace)} x real time"),
        ),
    ]
    if sc.set:
        rows.append(
            (
                "set for the run",
                esc(", ".join(f"{k} = {_parameter(k, v)}" for k, v in sc.set.items())),
            )
        )
    if sc.monitor:
        rows.append(("monitor settings changed", value_html(sc.monitor)))
    return rows


def _truth_facts(
    r: Mapping[str, Any], truth: Sequence[TruthRecord], summary: Mapping[str, Any] | None
) -> list[tuple[str, str]]:
    rows: list[tuple[str, str]] = []
    if not truth:
        return [("ground truth", "none received")]
    speeds = [t.shaft_speed for t in truth if math.isfinite(t.shaft_speed)]
    if speeds:
        lo, hi = min(speeds), max(speeds)
        rows.append(
            (
                "shaft speed",
                esc(
                    quantity(lo, "rad/s")
                    if math.isclose(lo, hi)
                    else f"{number(lo)} to {number(hi)} rad/s"
                ),
            )
        )
    h = [t.h_min_over_sigma for t in truth if math.isfinite(t.h_min_over_sigma)]
    if h:
        text = f"{number(min(h))} σ"
        settings = (summary or {}).get("monitor_settings") or {}
        sig, c0 = settings.get("surface_sigma"), settings.get("clearance")
        if _num(sig) and _num(c0):
            text += f" = {number(min(h) * sig / c0)} C0 = {quantity(min(h) * sig, 'm')}"
        rows.append(("thinnest film", esc(text)))
    f = [t.f_z_max_N for t in truth if math.isfinite(t.f_z_max_N)]
    if f:
        rows.append(("largest asperity contact force", esc(quantity(max(f), "N"))))
    spans = r.get("contact_spans") or []
    in_contact = sum(b - a for a, b in spans)
    run_s = float(r.get("rig_time_s") or 0.0)
    rows.append(
        (
            "in contact (asperity force above 1 mN)",
            esc(
                "never"
                if not spans
                else f"{quantity(in_contact, 's')} in {len(spans)} span(s), "
                f"{percent(in_contact / run_s if run_s > 0 else math.nan)} of the run"
            ),
        )
    )
    return rows


def _spans_table(r: Mapping[str, Any]) -> str:
    rows = [
        ("contact", esc(data_time(a)), esc(data_time(b)), esc(quantity(b - a, "s")))
        for a, b in r.get("contact_spans") or []
    ]
    rows += [
        (f"fault {esc(name)}", esc(data_time(a)), esc(data_time(b)), esc(quantity(b - a, "s")))
        for name, a, b in r.get("fault_windows") or []
    ]
    if not rows:
        return ""
    out = table(("span", "from", "to", "lasting"), rows, numeric=(1, 2, 3))
    if len(rows) > 12:  # a chattering contact: folded, the count said
        return f"<details><summary>Contact and fault spans ({len(rows)})</summary>{out}</details>"
    return out


def scenario_report(
    folder: Path,
    result: Mapping[str, Any],
    scenario: Scenario | None = None,
    truth: Sequence[TruthRecord] = (),
    summary: Mapping[str, Any] | None = None,
) -> str:
    """The scenario report's HTML (see :func:`write_scenario_report`)."""
    r = result
    title = f"{'PASS' if r['passed'] else 'FAIL'} {r['name']}: seal_rig scenario"
    parts = [f"<h1>Scenario {esc(r['name'])}</h1>", _headline(r)]
    if r.get("description"):
        parts.append(f'<p class="lead">{esc(r["description"])}</p>')
    parts.append(_key_figures(r))
    if r.get("error"):
        parts.append(f'<p class="why">The run did not reach its end: {esc(r["error"])}</p>')
    parts.append("<h2>Expectations</h2>")
    parts.append(_expectations_table(r))
    pngs = sorted(p.name for p in folder.glob("*.png"))
    if "alarms.png" in pngs:
        parts.append(figure("alarms.png", FIGURE_CAPTIONS["alarms"]))
    error = folder / "report_error.txt"
    if error.is_file():
        parts.append(
            f'<p class="why">The figures could not be drawn: {esc(error.read_text().strip())}</p>'
        )
    elif not pngs:
        parts.append('<p class="note">No figures: the bag holds no block data.</p>')
    if scenario is not None:
        parts.append("<h2>The scenario</h2>")
        parts.append(facts_table(_scenario_facts(scenario)))
        parts.append(_timeline(scenario))
    parts.append(
        f"<h2>Ground truth over the whole run (t = 0 to {esc(number(r['rig_time_s']))} s)</h2>"
    )
    parts.append(facts_table(_truth_facts(r, truth, summary)))
    parts.append(_spans_table(r))
    parts.append("<h2>Alarm events: the monitor's level changes, as scored</h2>")
    parts.append(alarm_events_table(r.get("alarm_events") or []))
    if summary is not None:
        parts.append(monitor_at_end(summary))
    others = [p for p in pngs if p != "alarms.png"]
    if others:
        parts.append("<h2>Figures</h2>")
        parts.append(figures_html(others))
    files = files_list(folder, SCENARIO_FILES)
    if files:
        parts.append("<h2>Files</h2>" + files)
    return page(title, "\n".join(p for p in parts if p))


def write_scenario_report(
    folder: Path,
    result: ResultLike | Mapping[str, Any],
    scenario: Scenario | None = None,
    truth: Sequence[TruthRecord] = (),
    summary: Mapping[str, Any] | None = None,
) -> Path:
    """``folder/report.html``: the scenario's verdict, its expectations and the run's figures.

    ``result``: the run's :class:`~seal_sim_pkg.app.scenario.ScenarioResult` (or result.json);
    ``truth``: the ground truth it was scored against; ``summary``: ``seal-rig analyze``'s over
    its bag (None when there is none); the PNGs in ``folder`` are shown.
    """
    r = result if isinstance(result, Mapping) else result.as_json()
    return write_page(folder / "report.html", scenario_report(folder, r, scenario, truth, summary))


# ---------------------------------------------------------------------- catalogue index
def _shorten(lines: list[str], limit: int = 110) -> str:
    """A description's first line, cut at a word under ``limit`` characters (an ellipsis)."""
    text = lines[0].strip()
    if len(text) <= limit:
        return text
    return text[:limit].rsplit(" ", 1)[0].rstrip(",;:") + " …"


def _rel(path: Path, start: Path) -> str:
    return os.path.relpath(path, start).replace(os.sep, "/")


def catalogue_index(
    results: Sequence[ResultLike | Mapping[str, Any]],
    out_dir: Path,
    junit: Path | None = None,
    total: int | None = None,
) -> str:
    """The catalogue index's HTML (see :func:`write_catalogue_index`)."""
    out_dir = Path(out_dir)
    rs = [r if isinstance(r, Mapping) else r.as_json() for r in results]
    failed = [r for r in rs if not r["passed"]]
    wall = sum(float(r["wall_time_s"]) for r in rs)
    rig = sum(float(r["rig_time_s"]) for r in rs)
    passed = not failed
    word = (
        f"{len(rs) - len(failed)} of {len(rs)} scenarios passed"
        + (f", {len(failed)} failed" if failed else "")
        + "."
    )
    parts = [
        f"<h1>seal_rig scenarios: {esc(out_dir.name)}</h1>",
        f'<div class="verdict {"pass" if passed else "fail"}">{_badge(passed)} {esc(word)}</div>',
        f"<p>{esc(quantity(rig, 's'))} of rig time in {esc(quantity(wall, 's'))} of wall time"
        + (
            f'; JUnit XML: <a href="{esc(_rel(junit, out_dir))}">{esc(junit.name)}</a>'
            if junit is not None
            else ""
        )
        + ".</p>",
    ]
    if total is not None and total > len(rs):
        parts.append(
            f'<p class="note">In progress: {len(rs)} of {total} scenarios played so far '
            "(this page is rewritten as each one ends).</p>"
        )
    rows = []
    for r in sorted(rs, key=lambda r: bool(r["passed"])):  # failures first, in run order
        name = str(r["name"])
        folder = out_dir / name
        report = folder / "report.html"
        link = (
            f'<a href="{esc(_rel(report, out_dir))}">{esc(name)}</a>'
            if report.is_file()
            else esc(name)
        )
        why = "<br>".join(
            f"<code>{esc(c['expectation'])}</code>: {esc(c['why'])}"
            for c in r["checks"]
            if not c["passed"]
        )
        files = [
            f'<a href="{esc(_rel(folder / f, out_dir) + f[len(f.rstrip("/")) :])}">{label}</a>'
            for f, label in (("report.html", "report"), ("bag/", "bag"), ("result.json", "result"))
            if (folder / f.rstrip("/")).exists()
        ]
        description = _shorten(str(r.get("description", "")).splitlines()[0:1] or [""])
        rows.append(
            (
                _badge(bool(r["passed"])),
                f'{link}<br><span class="note">{esc(description)}</span>',
                f'<span class="why">{why}</span>' if why else "all held",
                esc(_latency(r)).replace(" (", "<br>("),
                esc(r["false_alarms"]),
                esc(number(r["level_changes_per_min"])),
                esc(quantity(r["rig_time_s"], "s")),
                esc(quantity(r["wall_time_s"], "s")),
                " ".join(files),
            )
        )
    parts.append(
        table(
            (
                "verdict",
                "scenario",
                "failed expectations",
                "detection latency",
                "false alarms",
                "level changes / min",
                "rig time",
                "wall time",
                "files",
            ),
            rows,
            numeric=(3, 4, 5, 6, 7),
            cls="catalogue",
        )
    )
    parts.append(
        '<p class="note">Detection latency: from the truth\'s first contact to the first WARN or '
        "ERROR. False alarms: WARN or ERROR with no contact in the truth around it. Wall time: "
        "start-up and the report included (the JUnit file's time).</p>"
    )
    title = f"{'PASS' if passed else 'FAIL'}: seal_rig scenarios {out_dir.name}"
    return page(title, "\n".join(parts))


def write_catalogue_index(
    results: Sequence[ResultLike | Mapping[str, Any]],
    out_dir: Path,
    junit: Path | None = None,
    total: int | None = None,
) -> Path:
    """``out_dir/index.html``: one row per scenario, failures first (the JUnit file's figures).

    ``total``: how many scenarios the run plays (the page says how far it has come).
    """
    return write_page(Path(out_dir) / "index.html", catalogue_index(results, out_dir, junit, total))


# ---------------------------------------------------------------------- sweep index
def _case_label(rec: Mapping[str, Any], names: Sequence[str]) -> str:
    return ", ".join(f"{n} = {number(rec.get(n))}" for n in names)


def sweep_index(
    out_dir: Path,
    maps: Sequence[Path],
    x: str,
    y: str,
    counts: Mapping[str, int],
    records: Sequence[Mapping[str, Any]],
    varied: Sequence[str],
    info: Mapping[str, Any] | None = None,
    slowest: int = 10,
) -> str:
    """A sweep's ``maps/index.html`` (see :func:`write_sweep_index`)."""
    n_map = sum(counts.values())
    parts = [
        f"<h1>Sweep maps: {esc(Path(out_dir).name)}</h1>",
        f"<p>{n_map} cases on the map over {esc(x)} and {esc(y)}; {len(records)} cases "
        "recorded in the sweep.</p>",
        "<h2>Cases per regime (on the map)</h2>",
        table(
            ("regime", "cases", "share"),
            [
                (esc(k.replace("_", " ")), str(v), esc(percent(v / n_map if n_map else math.nan)))
                for k, v in counts.items()
            ],
            numeric=(1, 2),
        ),
    ]
    info = info or {}
    lin = []
    th = info.get("thresholds_rad_s")
    if isinstance(th, list):
        lin.append(
            (
                "linear stability threshold",
                esc(", ".join(quantity(t, "rad/s") for t in th) if th else "none on the map"),
            )
        )
    if info.get("linear_stability"):
        lin.append(("linear theory over the map", esc(str(info["linear_stability"]))))
    cmp_ = info.get("linear_comparison")
    if isinstance(cmp_, Mapping):
        lin.append(
            (
                "thick-film, stable cases within the tolerance",
                esc(
                    f"{cmp_.get('thick_film_within_tolerance')} of "
                    f"{cmp_.get('thick_film_cases')} (tolerance "
                    f"{number(cmp_.get('tolerance_pct'))} %)"
                ),
            )
        )
    if lin:
        parts += ["<h2>Linear theory</h2>", facts_table(lin)]
    failed = [
        rec
        for rec in records
        if rec.get("regime") == "failed" or str(rec.get("status", "ok")) != "ok"
    ]
    parts.append(f"<h2>Failed cases ({len(failed)})</h2>")
    if failed:
        parts.append(
            table(
                ("case", "parameters", "status"),
                [
                    (
                        str(rec.get("case_index", "")),
                        esc(_case_label(rec, varied)),
                        esc(rec.get("status", "")),
                    )
                    for rec in failed
                ],
                numeric=(0,),
            )
        )
    else:
        parts.append('<p class="note">Every case ran to its end.</p>')
    timed = [rec for rec in records if _num(rec.get("case_wall_time_s"))]
    timed.sort(key=lambda rec: -float(rec["case_wall_time_s"]))
    if timed:
        total = sum(float(rec["case_wall_time_s"]) for rec in timed)
        parts.append(
            f"<h2>Slowest cases ({min(slowest, len(timed))} of {len(timed)}, "
            f"{esc(quantity(total, 's'))} of case time in all)</h2>"
        )
        parts.append(
            table(
                ("case", "parameters", "regime", "wall time", "worker"),
                [
                    (
                        str(rec.get("case_index", "")),
                        esc(_case_label(rec, varied)),
                        esc(str(rec.get("regime", "")).replace("_", " ")),
                        esc(quantity(rec["case_wall_time_s"], "s")),
                        esc(rec.get("worker", "")),
                    )
                    for rec in timed[:slowest]
                ],
                numeric=(0, 3),
            )
        )
    parts.append("<h2>Maps</h2>")
    for p in maps:
        if p.suffix == ".png":
            parts.append(figure(p.name, p.stem.replace("_", " ")))
    parts.append(
        files_list(
            Path(out_dir) / "maps",
            (("maps.json", "the counts, thresholds and comparison (machine-readable)"),),
        )
    )
    return page(f"seal_rig sweep {Path(out_dir).name}", "\n".join(parts))


def write_sweep_index(
    out_dir: Path,
    maps: Sequence[Path],
    x: str,
    y: str,
    counts: Mapping[str, int],
    records: Sequence[Mapping[str, Any]],
    varied: Sequence[str],
    info: Mapping[str, Any] | None = None,
) -> Path:
    """``out_dir/maps/index.html``: the maps, the cases per regime, the slowest and failed cases.

    ``records``: every case of the sweep (case_index, regime, status, case_wall_time_s, worker
    and the ``varied`` parameters); ``counts``: the cases per regime on the map.
    """
    return write_page(
        Path(out_dir) / "maps" / "index.html",
        sweep_index(out_dir, maps, x, y, counts, records, varied, info),
    )
