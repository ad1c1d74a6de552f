"""The pages a person reads first: the scenario report, the catalogue index, the run report.

Most tests build the pages from results synthesised here (a speed excursion's ground truth and
level changes scored by the real ``score``; a summary shaped as ``seal-rig analyze`` writes it;
small PNGs), so they take milliseconds. The browser test opens them in headless Chromium
(Debian's ``chromium``; ``make browser``) and checks the text as it is rendered. One end-to-end
test plays two real scenarios on the rig and opens what they left.
"""

from __future__ import annotations

import contextlib
import itertools
import json
import math
import os
import re
import shutil
import signal
import struct
import subprocess
import zlib
from dataclasses import asdict
from html.parser import HTMLParser
from pathlib import Path

import pytest

from seal_monitor_pkg.core import pages as core_pages
from seal_monitor_pkg.core.pages import data_time, number, quantity
from seal_sim_pkg.app import pages
from seal_sim_pkg.core.scenario import (
    TruthRecord,
    contact_spans,
    false_alarms,
    load_scenario,
    revolutions,
    score,
)
from seal_sim_pkg.interface.contract import ERROR, LEVEL_NAMES, OK, WARN

FIGURES = ("alarms", "h_min", "spectrum", "waterfall", "orbit", "contact_force", "meters")
#: what a table must never show a person
RAW = re.compile(r'\{"|\[\{|\b(nan|NaN|None|null|inf)\b')


# ---------------------------------------------------------------------- synthesised results
def png(path: Path, width: int = 660, height: int = 330) -> Path:
    """A valid PNG of one colour (what the pages link; its content does not matter here)."""
    row = b"\x00" + b"\x30\x70\xb0" * width
    raw = zlib.compress(row * height, 9)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + kind
            + data
            + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        )

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    path.write_bytes(
        b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", raw) + chunk(b"IEND", b"")
    )
    return path


def _speed(t: float) -> float:
    """The speed excursion's shaft speed (rad/s): its timeline's ramps at 150 rad/s^2."""
    knots = [(0, 1000), (2, 1000), (4.67, 600), (6, 600), (11.67, 1450), (13, 1450)]
    knots += [(18.33, 650), (19.5, 650), (21.83, 1000), (26, 1000)]
    for (t0, n0), (t1, n1) in itertools.pairwise(knots):
        if t0 <= t <= t1:
            return n0 + (n1 - n0) * (t - t0) / (t1 - t0)
    return 1000.0


#: the truth's contact: light on the way down, heavy at overspeed, light on the way back
CONTACT = ((3.5, 5.8, 4.5, 0.05), (8.0, 14.0, 2.0, 80.0), (17.0, 19.8, 4.4, 0.04))


def truth() -> list[TruthRecord]:
    out = []
    for k in range(260):
        t0, t1 = k * 0.1, (k + 1) * 0.1
        span = next((c for c in CONTACT if c[0] <= t0 < c[1]), None)
        out.append(
            TruthRecord(
                t0,
                t1,
                span is not None,
                6.2 if span is None else span[2],
                0.0 if span is None else span[3],
                (),
                "",
                _speed(t0),
            )
        )
    return out


GOOD = [
    (0.01, OK, "no contact at 0.010 s"),
    (3.9, WARN, "contact suspected: film_margin 3.95 sigma <= alert 4"),
    (8.6, ERROR, "heavy contact / instability: contact_force 64 N >= danger 50"),
    (15.0, WARN, "contact suspected: film_margin 3.9 sigma <= alert 4"),
    (21.5, OK, "no contact at 21.500 s"),
]
#: late (2 s after the onset, 1.5 s allowed) and a WARN without contact at 1 s
BAD = [
    (0.01, OK, "no contact at 0.010 s"),
    (1.0, WARN, "contact suspected: nonsync_fraction 0.06 >= alert 0.05"),
    (1.4, OK, "no contact at 1.400 s"),
    (5.5, WARN, "contact suspected: film_margin 3.95 sigma <= alert 4"),
    *GOOD[2:],
]


def result_json(alarms, wall_time_s=41.27, name="speed_excursion"):
    """result.json of a speed excursion with these level changes (scored by the real score)."""
    sc = load_scenario("speed_excursion")
    tr = truth()
    checks = score(sc, alarms, tr)
    contacts = contact_spans(tr)
    onset = contacts[0][0]
    first = next(a for a in alarms if a[0] >= onset and a[1] in (WARN, ERROR))
    rig = tr[-1].t1
    doc = {
        "name": name,
        "description": sc.description,
        "passed": all(c.passed for c in checks),
        "checks": [asdict(c) for c in checks],
        "detection_latency_revs": revolutions(tr, onset, first[0]),
        "detection_latency_s": first[0] - onset,
        "false_alarms": len(false_alarms(alarms, contacts)),
        "level_changes_per_min": (len(alarms) - 1) / (rig / 60.0),
        "rig_time_s": rig,
        "wall_time_s": wall_time_s,
        "contact_spans": contacts,
        "fault_windows": [],
        "alarm_events": [
            {"data_time_s": t, "level": LEVEL_NAMES[lvl], "message": m} for t, lvl, m in alarms
        ],
        "error": "",
    }
    return json.loads(json.dumps(doc, default=str))  # as result.json holds it


def summary_json(timeline="live"):
    """A summary as seal-rig analyze writes it (the figures of a 26 s speed excursion)."""
    return {
        "bag": {"storage": "mcap", "version": 9, "damaged": [], "undecodable_messages": 0},
        "monitor_settings": {"surface_sigma": 3e-07, "clearance": 5e-06},
        "samples": 532480,
        "data_time_span_s": [4.8828125e-05, 25.99995],
        "steady_window_s": [13.000024414, 25.99995],
        "h_min_over_C0": {"min": 0.11507147025108243, "max": 2.8789330247729374},
        "h_min_over_sigma_min": 1.9178578375180405,
        "contact_force_max_N": 87.23400091,
        "contact_time_fraction": 0.2938235294117647,
        "contact_onset_s": 3.50390625,
        "leakage_m3_s": {"mean": 3.1234e-08, "max": 4.5e-08},
        "friction_torque_Nm": {"mean": 0.01234, "max": 0.5},
        "friction_power_W": {"mean": 12.34567},
        "face_temperature_max_K": 305.123456,
        "spectrum_peaks": [
            {"order": 1.0, "amplitude_rad": 0.001999999763949795},
            {"order": 0.5, "amplitude_rad": 0.00010000000577690352},
            {"order": 2.0, "amplitude_rad": 9.140562667855188e-11},
        ],
        "poincare": {"points": [[0.0021, 5e-05], [0.0019, -5e-05]], "distinct_fraction": 0.0625},
        "indicators_final": {
            "film_margin": 6.226614812493,
            "contact_force": 1.2e-9,
            "nonsync_fraction": 0.0015600630893787158,
            "harmonic_count": 0.0,
            "poincare_scatter": 1.7383863544581617e-08,
            "torque_rise": None,
            "temperature_rate": None,
        },
        "alarm_events": [
            {"level": "WARN", "data_time_s": 3.95, "message": "contact suspected"},
        ],
        "indicator_events": [
            {
                "indicator": "film_margin",
                "level": "WARN",
                "data_time_s": 3.9,
                "onset_time_s": 3.85,
                "reason": "film_margin 3.95 sigma <= alert 4",
            }
        ],
        # the live monitor's first report comes before its first frame: its data time is NaN
        "live_alarm_events_with_stalls": [
            {"level": "STALE", "data_time_s": math.nan, "message": "no data yet"},
            {"level": "OK", "data_time_s": 0.009961, "message": "no contact at 0.010 s"},
            {"level": "WARN", "data_time_s": 3.9, "message": "contact suspected"},
        ],
        "timeline": timeline,
    }


def scenario_folder(root: Path, alarms, name="speed_excursion", wall_time_s=41.27) -> dict:
    """A scenario's folder as a run leaves it (result.json, summary.json, bag/, the PNGs) with
    its report.html; returns result.json's content."""
    folder = root / name
    (folder / "bag").mkdir(parents=True)
    (folder / "bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    for f in FIGURES:
        png(folder / f"{f}.png")
    result = result_json(alarms, wall_time_s, name)
    summary = summary_json()
    (folder / "result.json").write_text(json.dumps(result, indent=2))
    (folder / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    pages.write_scenario_report(folder, result, load_scenario("speed_excursion"), truth(), summary)
    return result


def run_folder(root: Path) -> Path:
    """A seal-rig run's folder: summary.json, the PNGs and report.html (offline timeline)."""
    folder = root / "run"
    folder.mkdir(parents=True)
    files = [png(folder / f"{f}.png") for f in FIGURES]
    summary = summary_json("offline")
    doc = core_pages.run_report(summary, files, "set1_light_contact", None, {"film_margin": (4, 3)})
    core_pages.write_page(folder / "report.html", doc)
    return folder / "report.html"


# ---------------------------------------------------------------------- reading a page
_BLOCKS = {"p", "div", "li", "ul", "h1", "h2", "td", "th", "tr", "table", "br", "figcaption"}


class _Text(HTMLParser):
    """The page's text (style and head left out) and each table's text."""

    def __init__(self) -> None:
        super().__init__()
        self.text: list[str] = []
        self.tables: list[list[str]] = []
        self.depth = 0
        self.skip = 0
        self.srcs: list[str] = []
        self.hrefs: list[str] = []
        self.tags: list[str] = []

    def _gap(self, tag):
        """A space between blocks and cells (the pieces of a line are joined as they are)."""
        if tag in _BLOCKS:
            self.text.append(" ")
            if self.depth:
                self.tables[-1].append(" ")

    def handle_starttag(self, tag, attrs):
        self._gap(tag)
        self.tags.append(tag)
        a = dict(attrs)
        if tag in ("style", "title", "script"):
            self.skip += 1
        if tag == "table":
            if self.depth == 0:
                self.tables.append([])
            self.depth += 1
        if tag == "img":
            self.srcs.append(a.get("src", ""))
        if tag == "a":
            self.hrefs.append(a.get("href", ""))

    def handle_endtag(self, tag):
        self._gap(tag)
        if tag in ("style", "title", "script"):
            self.skip -= 1
        if tag == "table":
            self.depth -= 1

    def handle_data(self, data):
        if self.skip:
            return
        self.text.append(data)
        if self.depth:
            self.tables[-1].append(data)


def read(path: Path) -> _Text:
    p = _Text()
    p.feed(path.read_text())
    return p


def text_of(path: Path) -> str:
    return " ".join("".join(read(path).text).split())


def assert_self_contained(path: Path) -> None:
    p = read(path)
    assert "script" not in p.tags, "a page without scripts"
    for ref in [*p.srcs, *p.hrefs]:
        assert not re.match(r"^[a-z]+://|^//", ref), f"{path.name} reaches out: {ref}"
        assert (path.parent / ref.split("#")[0]).exists(), f"{path.name}: {ref} is missing"
    assert '<meta name="viewport" content="width=device-width' in path.read_text()


pytestmark = pytest.mark.unit


# ---------------------------------------------------------------------- numbers
@pytest.mark.parametrize(
    ("value", "unit", "shown"),
    [
        (0.11507147025108243, "", "0.1151"),
        (2.8789330247729374, "C0", "2.879 C0"),
        (12.3456, "s", "12.35 s"),
        (0.061234, "s", "0.06123 s"),
        (1234.5678, "s", "1235 s"),
        (123456.7, "s", "123500 s"),
        (23916468.2, "ml/min", "2.392 × 10⁷ ml/min"),
        (3e-07, "m", "0.3 µm"),
        (2.8671e-06, "m", "2.867 µm"),
        (0.001999999763949795, "rad", "2 mrad"),
        (9.140562667855188e-11, "rad", "91.41 prad"),
        (0.0012345, "N", "1.234 mN"),
        (87.23400091, "N", "87.23 N"),
        (0.99996, "m", "1 m"),
        (1.7383863544581617e-08, "", "1.738 × 10⁻⁸"),
        (0, "N", "0 N"),
        (7, "", "7"),
        (math.nan, "N", "–"),
        (None, "s", "–"),
    ],
)
def test_numbers_are_rounded_to_four_significant_digits_with_their_units(value, unit, shown):
    assert quantity(value, unit) == shown


def test_a_data_time_before_the_first_frame_is_said_so():
    assert data_time(math.nan) == "before the first frame"
    assert data_time(None) == "before the first frame"
    assert data_time(0.009961) == "0.009961 s"
    assert number(True) == "yes" and number(float("inf")) == "–"


def test_lists_and_mappings_are_small_tables():
    html = core_pages.value_html(
        {"min": -0.11507147025108243, "max": 2.8789330247729374, "peaks": [{"order": 1.0}]}
    )
    assert "<table>" in html and "-0.1151" in html and "2.879" in html
    assert not RAW.search(html) and "0.11507147" not in html


# ---------------------------------------------------------------------- scenario report
def test_the_scenario_report_opens_with_the_verdict_then_the_expectations_and_alarms(tmp_path):
    result = scenario_folder(tmp_path, GOOD)
    assert result["passed"] and len(result["checks"]) == 6
    page = tmp_path / "speed_excursion" / "report.html"
    doc = page.read_text()
    text = text_of(page)
    # the verdict first: the first words after the title
    assert text.startswith(
        "Scenario speed_excursion PASS speed_excursion: 6 of 6 expectations held"
    )
    lat = result["detection_latency_s"]
    assert "Detection latency (first contact in the truth to the first WARN or ERROR): " in text
    assert f"{number(lat)} s ({number(result['detection_latency_revs'])} rev)" in text
    assert "false alarms: 0" in text and "26 s of rig time in 41.27 s of wall time" in text
    # every expectation as written, with what it asks and what was measured
    for c in result["checks"]:
        assert c["expectation"] in text
    assert "WARN or worse within 1.5 s of the first contact" in text
    assert "ERROR or worse within 13 s of the start" in text
    assert f"WARN after {number(lat)} s" in text
    assert "0 false alarms" in text and "ended OK" in text
    assert "4 changes, 9.231 per minute" in text
    # alarms.png right under the expectations, then the rest; the figures in their order
    checks_end = doc.index("</table>", doc.index('class="checks"'))
    assert doc.index('src="alarms.png"') > checks_end
    assert doc.index('src="alarms.png"') < doc.index("<h2>The scenario</h2>")
    order = [doc.index(f'src="{f}.png"') for f in core_pages.FIGURE_CAPTIONS]
    assert order == sorted(order)
    # the statistics' window is the whole run (the truth's), named so
    assert "Ground truth over the whole run (t = 0 to 26 s)" in text
    assert "Steady" not in text and "second half" not in text
    assert "shaft speed 600 to 1450 rad/s" in text
    assert "thinnest film 2 σ = 0.12 C0 = 0.6 µm" in text
    assert "in contact (asperity force above 1 mN) 11.1 s in 3 span(s), 42.7 % of the run" in text
    assert (
        "2 s slow down to 600 rad/s: shaft_speed = 600 rad/s, speed_ramp_rate = 150 rad/s^2" in text
    )
    for table_text in read(page).tables:
        assert not RAW.search("".join(table_text)), table_text
    assert_self_contained(page)


def test_a_failed_scenario_says_which_expectations_failed_and_why(tmp_path):
    result = scenario_folder(tmp_path, BAD)
    failed = [c for c in result["checks"] if not c["passed"]]
    assert [c["expectation"] for c in failed] == [
        "{after: contact_onset, alarm: WARN, within_s: 1.5}",
        "{no_alarm_without_contact: true}",
        "{grace_s: 1.5, never_ok_in_contact: true}",
    ]
    page = tmp_path / "speed_excursion" / "report.html"
    text = text_of(page)
    assert text.startswith("Scenario speed_excursion FAIL speed_excursion: 3 of 6 expectations")
    verdict = text[: text.index("Detection latency")]
    for c in failed:
        assert f"{c['expectation']}: {c['why']}" in verdict
    assert "2.000 s after contact_onset (limit 1.5 s)" in verdict
    assert "WARN at t = 1.000 s without contact" in verdict
    assert "OK at t = 5.000 s while the faces touch" in verdict
    assert "1 false alarm " in text  # the measured column


def test_a_run_without_data_still_gets_its_verdict_page(tmp_path):
    folder = tmp_path / "speed_excursion"
    folder.mkdir()
    result = result_json(GOOD)
    result.update(
        passed=False,
        error="timed out after 120 s waiting for the simulator's first status",
        checks=[
            {
                "expectation": "{final: OK}",
                "passed": False,
                "measured": {},
                "why": "no ground truth was received",
            },
            {
                "expectation": "the scenario ran to its end",
                "passed": False,
                "measured": {},
                "why": "timed out after 120 s waiting for the simulator's first status",
            },
        ],
        detection_latency_s=None,
        detection_latency_revs=None,
        contact_spans=[],
        alarm_events=[],
        rig_time_s=0.0,
    )
    page = pages.write_scenario_report(folder, result)
    text = text_of(page)
    assert text.startswith("Scenario speed_excursion FAIL speed_excursion: 2 of 2 expectations")
    assert "The run did not reach its end: timed out after 120 s" in text
    assert "not measured" in text and "No figures: the bag holds no block data." in text
    assert "Detection latency (first contact in the truth to the first WARN or ERROR): no contact"
    assert_self_contained(page)


# ---------------------------------------------------------------------- catalogue index
def catalogue(root: Path) -> tuple[Path, list[dict]]:
    results = [
        scenario_folder(root, GOOD, "speed_excursion", 41.27),
        scenario_folder(root, BAD, "late_warning", 12.5),
        scenario_folder(root, GOOD, "another_good_one", 9.0),
    ]
    (root / "results.xml").write_text("<testsuites/>")
    return pages.write_catalogue_index(results, root, root / "results.xml"), results


def test_the_catalogue_index_lists_every_scenario_failures_first(tmp_path):
    index, results = catalogue(tmp_path)
    p = read(index)
    text = text_of(index)
    assert text.startswith(f"seal_rig scenarios: {tmp_path.name} FAIL 2 of 3 scenarios passed, 1")
    assert "43 s of rig time" not in text and "78 s of rig time in 62.77 s of wall time" in text
    body = " ".join("".join(p.tables[0]).split())
    # failures first, then the others in the order they ran
    assert body.index("late_warning") < body.index("speed_excursion") < body.index("another")
    for r in results:
        lat = f"{number(r['detection_latency_s'])} s ({number(r['detection_latency_revs'])} rev)"
        assert lat in body
        assert f"{number(r['wall_time_s'])} s" in body
    assert "{after: contact_onset, alarm: WARN, within_s: 1.5}: 2.000 s after" in body
    assert not RAW.search(body)
    for name in ("late_warning", "speed_excursion", "another_good_one"):
        for f in ("report.html", "bag/", "result.json"):
            assert f"{name}/{f}" in p.hrefs
    assert "results.xml" in p.hrefs
    assert_self_contained(index)


def test_a_catalogue_in_progress_says_how_far_it_has_come(tmp_path):
    result = scenario_folder(tmp_path, GOOD)
    text = text_of(pages.write_catalogue_index([result], tmp_path, None, total=29))
    assert "PASS 1 of 1 scenarios passed." in text
    assert "In progress: 1 of 29 scenarios played so far" in text


# ---------------------------------------------------------------------- run report
def test_the_run_report_names_its_window_and_reads_as_tables(tmp_path):
    page = run_folder(tmp_path)
    text = text_of(page)
    assert text.startswith("seal_rig run: set1_light_contact The monitor core over the recorded")
    assert "Steady second half of the run (t = 13 to 26 s)" in text
    assert "minimum film thickness h_min, range 0.1151 to 2.879 C0 (0.5754 µm to 14.39 µm)" in text
    assert "thinnest film, in roughness σ 1.918 σ (σ = 0.3 µm)" in text
    assert "leakage, mean / largest 1.874 / 2.7 ml/min" in text
    assert "first contact (contact force above 1 mN) t = 3.504 s" in text
    assert "film margin 6.227 σ 4 σ 3 σ" in text and "torque rise not formed off off" in text
    assert "1 2 mrad 0.5 100 µrad 2 91.41 prad" in text  # the spectrum's peaks
    assert "Alarm events: overall level changes, the monitor core's over the bag" in text
    for table_text in read(page).tables:
        assert not RAW.search("".join(table_text)), table_text
    assert_self_contained(page)


def test_a_run_whose_operating_point_changed_has_no_steady_window(tmp_path):
    doc = core_pages.run_report(summary_json("offline"), [], "x", None, None, "shaft speed 600 to")
    text = text_of(core_pages.write_page(tmp_path / "report.html", doc))
    assert "Second half of the run (t = 13 to 26 s) The operating point changed" in text
    assert "Steady" not in text


def test_the_live_timeline_starts_before_the_first_frame(tmp_path):
    summary = summary_json("live")
    doc = core_pages.run_report(summary, [], "x", summary["live_alarm_events_with_stalls"])
    path = core_pages.write_page(tmp_path / "report.html", doc)
    text = text_of(path)
    assert "before the first frame STALE no data yet" in text
    assert "the live monitor's, as recorded in the bag" in text
    assert not RAW.search(" ".join("".join(t) for t in read(path).tables))


def test_a_bag_without_block_data_gets_a_page_saying_so(tmp_path):
    doc = core_pages.run_report({"samples": 0, "note": "no block data in the bag"}, [], "empty")
    text = text_of(core_pages.write_page(tmp_path / "report.html", doc))
    assert "The bag holds no block data: nothing to analyse." in text


# ---------------------------------------------------------------------- sweep index
def test_the_sweep_index_shows_maps_regimes_slowest_and_failed_cases(tmp_path):
    (tmp_path / "maps").mkdir()
    maps = [png(tmp_path / "maps" / "regimes.png"), png(tmp_path / "maps" / "map_x.png")]
    (tmp_path / "maps" / "maps.json").write_text("{}")
    records = [
        {
            "case_index": i,
            "regime": "failed" if i == 3 else "no_contact" if i < 4 else "light_contact",
            "status": "error: RuntimeError: boom" if i == 3 else "ok",
            "case_wall_time_s": 1.0 + i,
            "worker": f"tcp://127.0.0.1:{4000 + i % 2}",
            "shaft_speed": 500.0 + 100 * i,
            "rotor_runout": 1.234567e-4,
        }
        for i in range(6)
    ]
    counts = {"no_contact": 3, "light_contact": 2, "heavy_contact": 0, "film_lost": 0, "failed": 1}
    index = pages.write_sweep_index(
        tmp_path,
        maps,
        "shaft_speed",
        "rotor_runout",
        counts,
        records,
        ["shaft_speed", "rotor_runout"],
        {"thresholds_rad_s": [812.345], "linear_stability": ""},
    )
    text = text_of(index)
    assert "6 cases on the map over shaft_speed and rotor_runout" in text
    assert "no contact 3 50 %" in text and "failed 1 16.7 %" in text
    assert "linear stability threshold 812.3 rad/s" in text
    assert (
        "Failed cases (1) case parameters status "
        "3 shaft_speed = 800, rotor_runout = 1.235 × 10⁻⁴ error: RuntimeError: boom" in text
    )
    assert (
        "Slowest cases (6 of 6, 21 s of case time in all) case parameters regime wall time worker "
        "5 shaft_speed = 1000, rotor_runout = 1.235 × 10⁻⁴ light contact 6 s tcp://127.0.0.1:4001"
    ) in text
    assert_self_contained(index)


# ---------------------------------------------------------------------- in the browser
def chromium() -> str:
    """Debian's chromium; skip (one line why) where it is absent, but fail in CI."""
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail(
                "chromium is not installed: CI needs it for the browser tests (make browser)"
            )
        pytest.skip("chromium is not installed (make browser installs it)")
    return exe


_PROBE = """<!doctype html><html><head><meta charset="utf-8"></head><body>
<pre id="out">pending</pre>
%s
<script>
// the window's load event comes once every frame has loaded (its images included)
window.addEventListener('load', () => {
  const out = {};
  for (const f of document.querySelectorAll('iframe')) {
    const d = f.contentDocument;
    out[f.dataset.name] = d === null ? null : {
      text: d.body.innerText,
      title: d.title,
      tables: [...d.querySelectorAll('body > table, .scroll > table')].map(
        t => [...t.rows].map(r => [...r.cells].map(c => c.innerText))),
      scroll_width: d.documentElement.scrollWidth,
      client_width: d.documentElement.clientWidth,
      images: [...d.images].map(i => [i.getAttribute('src'), i.complete, i.naturalWidth]),
    };
  }
  document.getElementById('out').textContent = JSON.stringify(out);
});
</script></body></html>
"""


def rendered(pages_: dict[str, Path], tmp_path: Path, width: int = 390) -> dict[str, dict]:
    """Each page as Chromium renders it in a phone-wide frame: its text (innerText), its tables'
    text, its width against the frame's, its images (loaded or not).

    The pages are opened in frames of a probe page (file URLs, same origin with
    --allow-file-access-from-files); --dump-dom prints the probe's findings. No DevTools.
    """
    exe = chromium()
    frames = "\n".join(
        f'<iframe data-name="{name}" src="{path.resolve().as_uri()}" '
        f'style="width:{width}px;height:900px;border:0"></iframe>'
        for name, path in pages_.items()
    )
    probe = tmp_path / "probe.html"
    probe.write_text(_PROBE % frames)
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--allow-file-access-from-files",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
        "--virtual-time-budget=20000",
        "--dump-dom",
        probe.as_uri(),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, start_new_session=True
    )
    try:
        dom, _ = proc.communicate(timeout=120)
    finally:  # chromium's helpers are in its session: none is left behind
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    m = re.search(r'<pre id="out">(.*?)</pre>', dom, re.S)
    assert m and m.group(1) != "pending", f"the probe page did not report: {dom[:3000]}"
    import html as html_lib

    return json.loads(html_lib.unescape(m.group(1)))


def check_in_browser(
    seen: dict, expectations: dict[str, list[str]], verdicts: dict[str, str]
) -> None:
    for name, page in seen.items():
        assert page is not None, f"{name}: the frame's document was not readable (file access)"
        lines = [line.strip() for line in page["text"].splitlines() if line.strip()]
        if name in verdicts:  # the verdict word right under the title
            assert verdicts[name] in lines[1].split(), (name, lines[:3])
            assert page["title"].startswith(verdicts[name])
        for e in expectations.get(name, []):
            assert e in page["text"], (name, e)
        assert page["tables"], name
        for t in page["tables"]:
            cells = " ".join(c for row in t for c in row)
            assert not RAW.search(cells), (name, cells)
        # readable on a phone: nothing wider than the screen (wide tables scroll in their box)
        assert page["scroll_width"] <= page["client_width"] + 1, (name, page["scroll_width"])
        for src, complete, natural_width in page["images"]:
            assert complete and natural_width > 0, (name, src)


@pytest.mark.slow  # one headless Chromium: a few seconds
def test_the_three_pages_read_right_in_chromium(tmp_path):
    index, results = catalogue(tmp_path / "scenarios")
    passed = tmp_path / "scenarios" / "speed_excursion" / "report.html"
    failed = tmp_path / "scenarios" / "late_warning" / "report.html"
    run = run_folder(tmp_path)
    seen = rendered({"index": index, "passed": passed, "failed": failed, "run": run}, tmp_path)
    by_name = {r["name"]: r for r in results}
    check_in_browser(
        seen,
        {
            "passed": [c["expectation"] for c in by_name["speed_excursion"]["checks"]],
            "failed": [c["expectation"] for c in by_name["late_warning"]["checks"]]
            + ["2.000 s after contact_onset (limit 1.5 s)"],
            "index": ["late_warning", "speed_excursion", "another_good_one"],
            "run": ["Steady second half of the run (t = 13 to 26 s)"],
        },
        {"index": "FAIL", "passed": "PASS", "failed": "FAIL"},
    )
    names = [row[1].split("\n")[0] for row in seen["index"]["tables"][0][1:]]
    assert names == ["late_warning", "speed_excursion", "another_good_one"]


@pytest.mark.slow  # two maps drawn: seconds
def test_sweep_plot_writes_the_index_beside_its_maps(tmp_path):
    from seal_sim_pkg.app.sweep import _PartWriter
    from seal_sim_pkg.app.sweep_plots import plot_sweep

    w = _PartWriter(tmp_path)
    for i, (n, r) in enumerate([(n, r) for n in (800.0, 1000.0) for r in (1e-4, 2e-4)]):
        w.add(
            {
                "case_index": i,
                "case_key": f"k{i}",
                "shaft_speed": n,
                "rotor_runout": r,
                "regime": "failed" if i == 2 else "no_contact",
                "status": "error: ValueError: x" if i == 2 else "ok",
                "h_min_over_sigma_min": None if i == 2 else 5.0 + i,
                "case_wall_time_s": 0.5 * (i + 1),
                "worker": "w",
            }
        )
    w.flush()
    files = plot_sweep(tmp_path, "shaft_speed", "rotor_runout", ["h_min_over_sigma_min"], {}, False)
    index = tmp_path / "maps" / "index.html"
    assert index in files
    text = text_of(index)
    assert "4 cases on the map over shaft_speed and rotor_runout; 4 cases recorded" in text
    assert "no contact 3 75 %" in text and "failed 1 25 %" in text
    assert (
        "Failed cases (1) case parameters status 2 shaft_speed = 1000, rotor_runout = 1 × 10⁻⁴"
        in text
    )
    assert "Slowest cases (4 of 4, 5 s of case time in all)" in text
    assert_self_contained(index)
    for t in read(index).tables:
        assert not RAW.search("".join(t))
