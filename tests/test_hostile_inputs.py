"""Hostile input, second round: scenario names and paths, --junit, missing files, huge sweeps,
damaged sweep parts, what can never happen, keys given twice (docs/reliability.md).

Every refusal is one line naming the file, the entry, the value and what is allowed, exit code
2, before anything runs; each is timed in this process (the command's own work, not the
interpreter's start-up, which a loaded machine stretches to seconds) and must take under 2 s.
"""

from __future__ import annotations

import contextlib
import io
import os
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml

from seal_sim_pkg.app.cli import main
from seal_sim_pkg.app.paths import check_run_folders, run_folder
from seal_sim_pkg.app.sweep import (
    DEFAULT_MAX_CASES,
    SweepPartWarning,
    _finished_keys,
    _PartWriter,
    estimate_cost,
    load_spec,
    parse_spec,
    read_records,
    run_case,
)
from seal_sim_pkg.core.params import SealParameters
from seal_sim_pkg.core.scenario import check_scenario_name, load_scenario, simulator_timeline
from seal_sim_pkg.interface.files import load_ros_parameters
from seal_sim_pkg.interface.paramspec import ParameterError

pytestmark = pytest.mark.unit

#: a refusal takes less than this (s), in this process
REFUSED_WITHIN_S = 2.0

SCENARIO = "preset: set1_no_contact\nduration: {duration}\n{extra}expect:\n  - {{final: OK}}\n"


def _scenario(folder: Path, file: str, extra: str = "", duration: float = 1.0) -> Path:
    path = folder / file
    path.write_text(SCENARIO.format(duration=duration, extra=extra))
    return path


def _run(*argv: str | Path) -> tuple[int, str, str, float]:
    """``seal-rig ARGV`` in this process: (exit code, stdout, stderr, seconds)."""
    out, err = io.StringIO(), io.StringIO()
    handler = signal.getsignal(signal.SIGTERM)  # main() installs its own
    t0 = time.perf_counter()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            code = main([str(a) for a in argv])
    finally:
        signal.signal(signal.SIGTERM, handler)
    return code, out.getvalue(), err.getvalue(), time.perf_counter() - t0


def _refused(*argv: str | Path, words: tuple[str, ...] = ()) -> str:
    """Run ``seal-rig ARGV``: refused in one line with ``words``, rc 2, in under 2 s."""
    code, out, err, seconds = _run(*argv)
    assert code == 2, (code, out, err)
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0], err
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert seconds < REFUSED_WITHIN_S, f"refused after {seconds:.2f} s (uptime: {os.getloadavg()})"
    return lines[0]


# ---------------------------------------------------------------------- 1. names and paths
def test_a_scenario_name_that_would_write_outside_out_is_refused(tmp_path):
    """`name: "../../escape"` with --out o1/deep/out put its bag in o1/escape/bag."""
    f = _scenario(tmp_path, "escape.yaml", 'name: "../../escape"\n')
    out = tmp_path / "o1" / "deep" / "out"
    for action in ("check", "run"):
        _refused(
            "scenario", action, f, "--out", out, words=("escape.yaml", "'../../escape'", "'/'")
        )
    assert not (tmp_path / "o1").exists()


def test_names_dot_and_empty_that_aim_at_out_itself_are_refused(tmp_path):
    """`name: "."` and `name: ""` in two files of one run both aimed at o2/ itself."""
    dot = _scenario(tmp_path, "dot.yaml", 'name: "."\n')
    empty = _scenario(tmp_path, "empty.yaml", 'name: ""\n')
    out = tmp_path / "o2"
    _refused("scenario", "run", dot, empty, "--out", out, words=("dot.yaml", "'.'", "not empty"))
    _refused("scenario", "run", empty, "--out", out, words=("empty.yaml", "''", "not empty"))
    assert not out.exists()


@pytest.mark.parametrize(
    "name",
    [
        "../x",
        ".",
        "..",
        "",
        "   ",
        "a/b",
        "a\\b",
        " lead",
        "trail ",
        "tab\there",
        "nul\x00x",
        "é" * 128,
    ],
)
def test_unsafe_folder_names_are_refused(name):
    with pytest.raises(ParameterError, match="is not allowed; a scenario name is a folder name"):
        check_scenario_name("scenario 'x.yaml'", name)


@pytest.mark.parametrize("name", ["heavy_contact", "Prüfstand 3", "x" * 255, 2024])
def test_safe_names_are_kept(name):
    assert check_scenario_name("scenario 'x.yaml'", name) == str(name)


def test_a_name_is_refused_as_a_file_stem_too(tmp_path):
    """Without `name:` the file's stem names the run: `..yaml` would be '.'."""
    f = _scenario(tmp_path, "..yaml")
    with pytest.raises(ParameterError, match=r"'name' = '\.' is not allowed"):
        load_scenario(f)


def test_every_run_folder_lies_inside_out_and_is_unused(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (tmp_path / "elsewhere").mkdir()
    (out / "link").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ParameterError, match="not a folder directly inside"):
        run_folder(out, "link")  # a symbolic link out of --out
    with pytest.raises(ParameterError, match="not a folder directly inside"):
        run_folder(out, "../x")
    (out / "used").mkdir()
    (out / "used" / "result.json").write_text("{}")
    with pytest.raises(ParameterError, match="holds a previous run of used"):
        run_folder(out, "used")
    assert run_folder(out, "fresh") == out / "fresh" and not (out / "fresh").exists()
    check_run_folders(tmp_path / "not_yet", ["a", "b"])  # --out need not exist yet
    with pytest.raises(ParameterError, match="would both write to"):
        check_run_folders(out, ["a", "a"])


def test_out_inside_another_runs_bag_is_refused(tmp_path):
    """A bag is its splits and metadata.yaml: --out inside one would mix files into it."""
    bag = tmp_path / "run" / "heavy_contact" / "bag"
    bag.mkdir(parents=True)
    (bag / "bag_0.mcap").write_bytes(b"")  # a bag being recorded: splits, no metadata yet
    inner = bag / "inner"
    _refused(
        "scenario",
        "run",
        "heavy_contact",
        "--out",
        inner,
        words=("--out", "inside the recorded bag", str(bag)),
    )
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    _refused("simulate", "set1_no_contact", "--out", bag, words=("--out", "recorded bag"))
    assert not inner.exists()


def test_a_rig_run_into_a_folder_holding_a_bag_is_refused_before_the_nodes_start(tmp_path):
    """The recorder refused it only once the nodes were up ("bag path not empty")."""
    (tmp_path / "prev" / "bag").mkdir(parents=True)
    (tmp_path / "prev" / "bag" / "bag_0.mcap").write_bytes(b"")
    _refused(
        "run", "set1_no_contact", "--out", tmp_path / "prev", words=("holds a previous run's bag",)
    )


# ------------------------------------------- 2. same-time calls (on the rig: test_hostile_runs.py)
def test_calls_at_one_time_share_one_hold_of_the_simulator(tmp_path):
    """The runner does same-time calls in order in one hold; the simulator holds once there."""
    f = _scenario(
        tmp_path,
        "same.yaml",
        "timeline:\n  - {at: 1.0, call: restart_simulator}\n  - {at: 1.0, call: alarm_reset}\n"
        "  - {at: 2.0, call: reset}\n",
        duration=3.0,
    )
    sc = load_scenario(f)
    assert [(c.at, c.call) for c in sc.calls] == [
        (1.0, "restart_simulator"),
        (1.0, "alarm_reset"),
        (2.0, "reset"),
    ]
    steps, _ = simulator_timeline(sc, 0.0)
    assert [(s["at"], s["name"]) for s in steps] == [
        (1.0, "call restart_simulator, alarm_reset"),
        (2.0, "call reset"),
    ]
    # the restarted simulator (scenario time 1 s = its 0) holds for the reset only
    steps, _ = simulator_timeline(sc, 1.0)
    assert [(s["at"], s["name"]) for s in steps] == [(1.0, "call reset")]


# ---------------------------------------------------------------------- 3. huge sweeps
def _spec(tmp_path: Path, doc: dict, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc))
    return path


HUGE = {
    "one axis of 10^8": {
        "axes": {"shaft_speed": {"start": 500.0, "stop": 1500.0, "num": 100_000_000}}
    },
    "two axes of 1000": {
        "axes": {
            "shaft_speed": {"start": 500.0, "stop": 1500.0, "num": 1000},
            "rotor_runout": {"start": 1.0e-3, "stop": 2.0e-3, "num": 1000},
        }
    },
    "a sample of 10^8": {"sample": {"n": 100_000_000, "bounds": {"shaft_speed": [500.0, 1500.0]}}},
}


@pytest.mark.parametrize("what", list(HUGE))
def test_a_huge_sweep_is_refused_at_once_naming_its_size_and_the_limit(tmp_path, what):
    spec = _spec(tmp_path, {"base": "set1_light_contact", "tau_end": 100, **HUGE[what]})
    out = tmp_path / "out"
    line = _refused(
        "sweep", spec, "--out", out, "--workers", "1", words=("spec.yaml", "100,000", "--max-cases")
    )
    assert ("100,000,000" if "10^8" in what else "1,000,000") in line
    assert not out.exists()


def test_max_cases_raises_the_limit_without_making_the_cases(tmp_path):
    spec = _spec(tmp_path, {"base": "set1_light_contact", **HUGE["two axes of 1000"]})
    assert DEFAULT_MAX_CASES == 100_000
    t0 = time.perf_counter()
    big = load_spec(spec, max_cases=10**6)
    assert big.count() == 10**6 and time.perf_counter() - t0 < REFUSED_WITHIN_S
    with pytest.raises(ParameterError, match="1,000,000 cases is more than the limit of 999,999"):
        load_spec(spec, max_cases=999_999)
    _refused("sweep", spec, "--out", tmp_path / "o", "--max-cases", "0", words=("--max-cases", "0"))


def test_a_sweep_prints_its_cases_and_estimated_cost_before_validating_them(tmp_path):
    """The count and the cost come first; the bad case 1 is then refused, nothing run."""
    spec = _spec(
        tmp_path,
        {
            "base": "set1_light_contact",
            "tau_end": 3000,
            "axes": {"static_misalignment": [5e-3, 0.019]},
        },
    )
    code, _, err, _ = _run("sweep", spec, "--out", tmp_path / "out", "--workers", "2")
    assert code == 2
    first, last = err.strip().splitlines()
    assert "2 cases of" in first and "estimated cost" in first and "on 2 workers" in first
    assert "case 1" in last and "0.019" in last
    est = estimate_cost(load_spec(spec))
    # 3000 rad = 477 revolutions at 1000 rad/s: 3 s of rig time, a few tenths of a core-second
    assert est.cases == 2 and est.rig_time_s == pytest.approx(2 * 3.0)
    assert 0.1 < est.per_case_core_s() < 2.0


# ---------------------------------------------------------------------- 4. --junit
@pytest.mark.parametrize("where", ["/proc/nope/r.xml", "A_FOLDER"])
def test_an_unwritable_junit_path_is_refused_before_any_scenario_runs(tmp_path, where):
    if where == "A_FOLDER":
        where = str(tmp_path / "results")
        Path(where).mkdir()
    out = tmp_path / "o"
    _refused(
        "scenario",
        "run",
        "no_contact_steady",
        "--junit",
        where,
        "--out",
        out,
        words=("--junit", where.rsplit("/", 1)[0]),
    )
    _refused("scenario", "run", "--all", "--junit", where, "--out", out, words=("--junit",))
    assert not out.exists()


def test_a_writable_junit_path_is_left_untouched_by_the_check(tmp_path):
    from seal_sim_pkg.app.paths import check_output_file

    target = tmp_path / "new" / "r.xml"
    check_output_file(target, "--junit")
    assert target.parent.is_dir() and not target.exists() and not list(target.parent.iterdir())
    target.write_text("<old/>")
    check_output_file(target, "--junit")
    assert target.read_text() == "<old/>"


# ---------------------------------------------------------------------- 5. a missing file
def test_a_missing_scenario_file_is_not_taken_for_the_catalogue_scenario():
    """`scenario check /nonexistent/dir/heavy_contact.yaml` printed `ok heavy_contact`."""
    for action in ("check", "run"):
        _refused(
            "scenario",
            action,
            "/nonexistent/dir/heavy_contact.yaml",
            "--out",
            "/nonexistent/out",
            words=("'/nonexistent/dir/heavy_contact.yaml' does not exist", "heavy_contact"),
        )
    _refused("scenario", "check", "heavy_contact.yaml", words=("does not exist",))
    code, out, _, _ = _run("scenario", "check", "heavy_contact")  # the catalogue's, by name
    assert code == 0 and out.startswith("ok heavy_contact")


# ---------------------------------------------------------------------- 6. damaged sweep parts
@pytest.fixture(scope="module")
def two_records():
    """Two real records (set 1, 20 rad of tau), as a sweep's workers return them."""
    recs = []
    for i, speed in enumerate((900.0, 1100.0)):
        values = SealParameters(tau_end=20.0, shaft_speed=speed).as_dict()
        recs.append(run_case(values, i, f"key{i}"))
    assert all(r["status"] == "ok" for r in recs)
    return recs


def _parts(out: Path, records: list[dict]) -> list[Path]:
    w = _PartWriter(out, flush_seconds=1e9)
    for r in records:
        w.add(r)
        w.flush()
    return sorted((out / "parts").glob("part-*.parquet"))


def test_a_truncated_part_is_named_and_skipped_by_the_readers(tmp_path, two_records):
    """A parts/*.parquet truncated to half gave a pyarrow traceback on `sweep plot`."""
    good, bad = _parts(tmp_path, two_records)[::-1]  # the second part is damaged here
    bad.write_bytes(bad.read_bytes()[: bad.stat().st_size // 2])
    with pytest.warns(SweepPartWarning, match=bad.name):
        t = read_records(tmp_path)
    assert t.column("case_key").to_pylist() == [pq.read_table(good).column("case_key")[0].as_py()]
    damaged: list = []
    read_records(tmp_path, damaged)
    assert [p for p, _ in damaged] == [bad] and "magic bytes" in damaged[0][1]


def test_sweep_plot_names_every_damaged_part_and_never_raises(tmp_path, two_records):
    parts = _parts(tmp_path, two_records)
    for p in parts:
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    code, _, err, _ = _run("sweep", "plot", tmp_path, "--x", "shaft_speed", "--y", "rotor_runout")
    assert code == 2 and "Traceback" not in err  # (no time bound: it imports matplotlib)
    lines = err.strip().splitlines()
    assert [ln for ln in lines if "warning: damaged record part skipped" in ln] == [
        ln for ln in lines if "warning" in ln
    ]
    for p in parts:
        assert sum(p.name in ln for ln in lines) == 1, err
    assert "error: no records" in lines[-1]


def test_foreign_and_mismatched_parts_are_damaged_parts_too(tmp_path, two_records):
    parts = _parts(tmp_path, two_records[:1])
    pq.write_table(pa.table({"x": [1, 2]}), tmp_path / "parts" / "part-9-foreign.parquet")
    table = pa.Table.from_pylist([two_records[1]])
    clash = table.set_column(
        table.column_names.index("case_index"), "case_index", pa.array(["one"])
    )
    pq.write_table(clash, tmp_path / "parts" / "part-8-clash.parquet")
    damaged: list = []
    t = read_records(tmp_path, damaged)
    assert t.num_rows == 1 and t.column("case_key").to_pylist() == ["key0"]
    why = {p.name: w for p, w in damaged}
    assert "no column case_key" in why["part-9-foreign.parquet"]
    assert "do not fit" in why["part-8-clash.parquet"], why
    assert parts[0].name not in why


def test_a_rerun_moves_damaged_parts_aside_and_runs_their_cases_again(tmp_path, two_records):
    _, second = _parts(tmp_path, two_records)
    second.write_bytes(b"not parquet at all")
    stream = io.StringIO()
    done = _finished_keys(tmp_path, stream)
    assert done == {"key0"}  # key1 runs again
    assert not second.exists() and (tmp_path / "parts" / "damaged" / second.name).is_file()
    assert second.name in stream.getvalue() and "run again" in stream.getvalue()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SweepPartWarning)  # nothing damaged is left to read
        assert read_records(tmp_path).num_rows == 1


# ---------------------------------------------------------------------- 7. what can never happen
NEVER = {
    "a reset expectation without calls": (
        "expect:\n  - {reset: refused, at_call: 3}\n",
        ("expectation 1", "'at_call' = 3", "alarm_reset 0 time(s)", "allowed: none"),
    ),
    "a fault at 5 s of 2 s": (
        "faults:\n  - {type: stuck, channel: probe_0, at: 5.0, duration: 1.0}\n",
        ("fault 1", "stuck:probe_0", "'at' = 5 s", "allowed: [0, 2) s"),
    ),
    "a step at 10 s of 2 s": (
        "timeline:\n  - {at: 10.0, set: {shaft_speed: 900.0}}\n",
        ("timeline entry 1", "'at' = 10.0 s", "never happen", "allowed: [0, 2) s"),
    ),
    "a call at 3 s of 2 s": (
        "timeline:\n  - {at: 3.0, call: alarm_reset}\n",
        ("timeline entry 1", "'at' = 3.0 s", "call alarm_reset", "allowed: [0, 2] s"),
    ),
    "an alarm after a call that never comes": (
        "expect:\n  - {alarm: WARN, after: call, within_s: 1.0}\n",
        ("expectation 1", "'after' = call", "no call"),
    ),
    "a stale after a fault that never comes": (
        "expect:\n  - {stale: true, after: fault_start, within_s: 1.0}\n",
        ("expectation 1", "'after' = fault_start", "no faults"),
    ),
}


@pytest.mark.parametrize("what", list(NEVER))
def test_check_refuses_what_can_never_happen(tmp_path, what):
    extra, words = NEVER[what]
    f = tmp_path / "never.yaml"
    body = "preset: set1_no_contact\nduration: 2.0\n" + extra
    f.write_text(body if "expect:" in extra else body + "expect:\n  - {final: OK}\n")
    _refused("scenario", "check", f, words=("never.yaml", *words))


def test_a_key_given_twice_is_refused_in_every_file_the_project_reads(tmp_path):
    scen = tmp_path / "dup.yaml"
    scen.write_text(
        "preset: set1_no_contact\nduration: 2.0\nduration: 3.0\nexpect: [{final: OK}]\n"
    )
    _refused("scenario", "check", scen, words=("dup.yaml", "line 3", "'duration' is given twice"))
    spec = tmp_path / "spec.yaml"
    spec.write_text(
        "base: set1_light_contact\naxes:\n  shaft_speed: [900.0]\n  shaft_speed: [1000.0]\n"
    )
    _refused(
        "sweep", spec, "--out", tmp_path / "o", words=("spec.yaml", "'shaft_speed' is given twice")
    )
    params = tmp_path / "params.yaml"
    params.write_text(
        "simulator:\n  ros__parameters:\n    shaft_speed: 900.0\n    rotor_runout: 1.0e-3\n"
        "    shaft_speed: 1100.0\n"
    )
    _refused(
        "simulate",
        params,
        "--out",
        tmp_path / "s",
        words=("params.yaml", "line 5", "'shaft_speed'"),
    )
    monitor = tmp_path / "monitor.yaml"
    monitor.write_text(
        "monitor:\n  ros__parameters:\n    stale_timeout_s: 1.0\n    stale_timeout_s: 5.0\n"
    )
    with pytest.raises(ParameterError, match="'stale_timeout_s' is given twice"):
        load_ros_parameters(monitor, "monitor")
    chart = tmp_path / "chart.yaml"
    chart.write_text("base: set1_light_contact\nbase: set2_heavy_contact\n")
    _refused("chart", chart, "--out", tmp_path / "c", words=("chart.yaml", "'base' is given twice"))
    # a scenario's own maps too (faults, monitor, set): a nested mapping
    nested = tmp_path / "nested.yaml"
    nested.write_text(
        "preset: set1_no_contact\nduration: 2.0\n"
        "set: {probe_noise_std: 1.0e-8, probe_noise_std: 0.0}\nexpect: [{final: OK}]\n"
    )
    _refused("scenario", "check", nested, words=("nested.yaml", "'probe_noise_std' is given twice"))


def test_merged_keys_may_still_be_overridden(tmp_path):
    """YAML's merge key (<<) is no duplicate: an explicit key overrides the merged one."""
    f = tmp_path / "merge.yaml"
    f.write_text(
        "defaults: &d {shaft_speed: 900.0, rotor_runout: 1.0e-3}\n"
        "simulator:\n  ros__parameters:\n    <<: *d\n    shaft_speed: 1100.0\n"
    )
    assert load_ros_parameters(f, "simulator") == {"shaft_speed": 1100.0, "rotor_runout": 1e-3}


@pytest.mark.parametrize(
    "file, text",
    [
        ("scen.yaml", "preset: set1_no_contact\nduration: [2.0\nexpect:\n  - {final: OK}\n"),
        ("params.yaml", "simulator:\n  ros__parameters: [1, 2\n"),
        ("spec.yaml", "base: set1_light_contact\naxes: {shaft_speed: [1, 2}\n"),
    ],
)
def test_malformed_yaml_is_refused_in_one_line(tmp_path, file, text):
    """PyYAML's own message is about 7 lines (the line quoted, a caret under it)."""
    f = tmp_path / file
    f.write_text(text)
    argv = {
        "scen.yaml": ("scenario", "check", f),
        "params.yaml": ("simulate", f, "--out", tmp_path / "o"),
        "spec.yaml": ("sweep", f, "--out", tmp_path / "o"),
    }[file]
    _refused(*argv, words=(file, "not valid YAML", "line ", "column "))


SWEEP_MINOR = {
    "a value in both set and axes": (
        {"set": {"shaft_speed": 800.0}, "axes": {"shaft_speed": [900.0, 1000.0]}},
        ("'shaft_speed' is in both 'set' (800.0) and 'axes'",),
    ),
    "a value in both set and the sample": (
        {
            "set": {"rotor_runout": 1e-3},
            "sample": {"n": 4, "bounds": {"rotor_runout": [1e-3, 2e-3]}},
        },
        ("'rotor_runout' is in both 'set'", "sample.bounds"),
    ),
    "tau_end twice": ({"tau_end": 300, "set": {"tau_end": 600}}, ("'tau_end' is given twice",)),
    "a repeated axis value": (
        {"axes": {"shaft_speed": [900.0, 1000.0, 900.0]}},
        ("axes.shaft_speed", "value 900.0 (number 3) repeats value number 1"),
    ),
    "a whole number repeating a float": (
        {"axes": {"shaft_speed": [1000.0, 1000]}},
        ("axes.shaft_speed", "value 1000 (number 2)"),
    ),
    "a range of equal values": (
        {"axes": {"shaft_speed": {"start": 900.0, "stop": 900.0, "num": 3}}},
        ("axes.shaft_speed", "start = stop = 900", "3 equal values"),
    ),
}


@pytest.mark.parametrize("what", list(SWEEP_MINOR))
def test_a_sweep_value_given_twice_is_refused(tmp_path, what):
    doc, words = SWEEP_MINOR[what]
    spec = _spec(tmp_path, {"base": "set1_light_contact", **doc})
    _refused("sweep", spec, "--out", tmp_path / "o", words=("spec.yaml", *words))


def test_a_sample_point_rounded_onto_another_is_one_case():
    """Integer parameters of a sample are rounded: a repeated case runs once."""
    spec = parse_spec(
        {
            "base": "set1_light_contact",
            "fidelity": "custom",
            "sample": {"method": "lhs", "n": 16, "bounds": {"n_radial": [4.0, 6.0]}},
        }
    )
    cases = spec.cases()
    assert len(spec.points()) == 16 and len(cases) == len({c.key for c in cases}) <= 3


def test_the_refusals_are_one_line_across_processes_too(tmp_path):
    """The same refusal from the `seal-rig` executable's process: rc 2, one stderr line."""
    f = _scenario(tmp_path, "escape.yaml", 'name: "../../escape"\n')
    r = subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.app.cli", "scenario", "check", str(f)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "'../../escape' is not allowed" in r.stderr


@pytest.mark.slow
def test_a_rerun_of_a_sweep_with_a_damaged_part_records_its_cases_again(tmp_path):
    """The truncated part of a real sweep: the re-run names it, runs its cases, reads clean."""
    from seal_sim_pkg.app.sweep import run_sweep

    spec = load_spec(
        _spec(
            tmp_path,
            {"base": "set1_light_contact", "tau_end": 20, "axes": {"shaft_speed": [900.0, 1100.0]}},
        )
    )
    out = tmp_path / "sweep"
    assert run_sweep(spec, out, workers=1, stream=io.StringIO()).ran == 2
    parts = sorted((out / "parts").glob("part-*.parquet"))
    for p in parts:
        p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    stream = io.StringIO()
    again = run_sweep(spec, out, workers=1, stream=stream)
    assert (again.total, again.skipped, again.ran, again.failed) == (2, 0, 2, 0)
    for p in parts:
        assert p.name in stream.getvalue() and (out / "parts" / "damaged" / p.name).is_file()
    with warnings.catch_warnings():
        warnings.simplefilter("error", SweepPartWarning)
        t = read_records(out)
    assert t.column("case_key").to_pylist() == [c.key for c in spec.cases()]


def test_a_missing_config_file_with_a_folder_is_an_error_not_the_shipped_preset(tmp_path):
    from seal_sim_pkg.interface.files import preset_path
    from seal_sim_pkg.interface.paramspec import ParameterError

    assert preset_path("set1_no_contact").name == "set1_no_contact.yaml"  # a name: the preset
    assert preset_path("set1_no_contact.yaml").name == "set1_no_contact.yaml"
    for given in (tmp_path / "set1_no_contact.yaml", "./set1_no_contact.yaml"):
        with pytest.raises(ParameterError, match="does not exist"):
            preset_path(given)
