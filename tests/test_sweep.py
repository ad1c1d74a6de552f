"""Design sweeps (app/sweep.py): spec checks, records equal to seal-rig simulate, a local
cluster and separately started scheduler + worker processes, resumption after a kill, maps."""

import contextlib
import io
import json
import math
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from seal_sim_pkg.app.runs import TIMING_KEYS, summary_of_run
from seal_sim_pkg.app.sweep import (
    _PartWriter,
    flatten_summary,
    load_spec,
    parse_spec,
    read_records,
    run_case,
    run_sweep,
)
from seal_sim_pkg.core.params import SealParameters

from conftest import REPO, wait_until

SPEC6 = {
    "base": "set1_light_contact",
    "tau_end": 300,
    "fidelity": "live",
    "set": {"surface_sigma": 7.0e-7},
    "axes": {"shaft_speed": {"start": 800, "stop": 1200, "num": 3}, "rotor_runout": [1e-3, 2e-3]},
}


def _cli(*args, timeout=300, **kw):
    return subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.app.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        **kw,
    )


def _write(tmp_path, spec, name="spec.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(spec))
    return path


def _same_figures(record, summary):
    """Every summary figure (flattened) equals the record's, timings aside.

    Floats to 1e-6 relative, not to the bit: a kernel compiled in the process and the same kernel
    loaded from numba's cache differ in the last bits (fastmath; SPEC6's case 3: h_min / C0 at
    least 0.4985039506996856 compiled, 0.4985039506933095 loaded, even from the cache that
    compile had just written), and which a process gets depends on the cache's state when it
    starts. Between a pytest worker and a fresh process CI saw 4e-12 of h_min / C0, 1.6e-9 of
    u_z / C0's minimum (a small number: 4e-12 of C0) and 1.2e-9 of a spectrum peak's amplitude,
    and the Poincare points differed too (lists of floats: to 1e-6 of their largest).
    """
    flat = flatten_summary(summary)
    for k, v in flat.items():
        if k in TIMING_KEYS or k.split(".")[0] == "plots":
            continue
        r = record[k]
        if isinstance(v, float) and math.isnan(v):
            assert math.isnan(r), k
        elif isinstance(v, float):
            assert r == pytest.approx(v, rel=1e-6, abs=1e-300), k
        elif isinstance(v, list) and np.asarray(v).dtype.kind == "f":  # e.g. Poincare points
            expected = np.asarray(v, dtype=float)
            scale = float(np.nanmax(np.abs(expected))) if expected.size else 0.0
            np.testing.assert_allclose(
                np.asarray(r, dtype=float), expected, rtol=1e-6, atol=1e-6 * scale, err_msg=k
            )
        else:
            assert r == v, k
    for k, v in summary["parameters"].items():
        assert record[k] == v, k


# ---------------------------------------------------------------------------- spec
@pytest.mark.unit
def test_a_grid_spec_gives_the_product_of_its_axes_validated():
    spec = parse_spec(SPEC6)
    cases = spec.cases()
    assert len(cases) == 6 and spec.varied == ["shaft_speed", "rotor_runout"]
    assert [c.overrides for c in cases[:2]] == [
        {"shaft_speed": 800.0, "rotor_runout": 1e-3},
        {"shaft_speed": 800.0, "rotor_runout": 2e-3},
    ]
    assert all(c.values["tau_end"] == 300.0 and c.values["coning"] == 1e-4 for c in cases)
    assert len({c.key for c in cases}) == 6
    assert [c.key for c in parse_spec(SPEC6).cases()] == [c.key for c in cases]  # stable keys


@pytest.mark.unit
def test_a_sobol_sample_lies_in_its_bounds_and_is_reproducible():
    raw = {
        "base": "set1_light_contact",
        "sample": {
            "method": "sobol",
            "n": 20,
            "seed": 3,
            "bounds": {"shaft_speed": [500, 2500], "rotor_runout": [5e-4, 4e-3]},
        },
    }
    a = parse_spec(raw).cases()
    assert len(a) == 20
    assert all(500 <= c.values["shaft_speed"] <= 2500 for c in a)
    assert all(5e-4 <= c.values["rotor_runout"] <= 4e-3 for c in a)
    assert [c.overrides for c in parse_spec(raw).cases()] == [c.overrides for c in a]
    raw["sample"]["method"] = "lhs"
    assert len(parse_spec(raw).cases()) == 20


@pytest.mark.unit
@pytest.mark.parametrize(
    "change, words",
    [
        ({"axes": {"rotor_runout": [1e-3, 0.05]}}, ["case 1", "rotor_runout", "0.05", "0.02"]),
        ({"axes": {"clearnce": [1e-6]}}, ["clearnce", "axes"]),
        ({"set": {"clearance": -1.0}}, ["clearance", "-1.0"]),
        ({"axes": {"shaft_speed": {"start": 1, "stop": 2}}}, ["axes.shaft_speed", "num"]),
        ({"colour": "red"}, ["colour"]),
        ({"sample": {"n": 4, "bounds": {"coning": [0, 1e-3]}}}, ["not both"]),
        ({"base": "no_such_preset"}, ["no_such_preset"]),
    ],
)
def test_a_bad_spec_names_what_is_wrong(change, words):
    raw = {**SPEC6, **change}
    with pytest.raises(Exception) as exc:
        parse_spec(raw).cases()
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


@pytest.mark.unit
def test_the_cli_refuses_a_bad_case_before_anything_runs(tmp_path):
    spec = _write(tmp_path, {**SPEC6, "axes": {"static_misalignment": [5e-3, 0.019]}})
    out = tmp_path / "out"
    r = _cli("sweep", str(spec), "--out", str(out), "--workers", "1", timeout=120)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert "case 1" in line and "static_misalignment" in line and "0.019" in line
    assert not out.exists()


@pytest.mark.unit
def test_regime_labels_follow_their_documented_criteria():
    from seal_sim_pkg.core.analysis import classify_regime

    p = SealParameters()
    base = {
        "status": "ok",
        "derived": {"F_cls": 720.0},
        "contact_force_max_N": 0.0,
        "poincare": {"return_error_rel": 1e-4},
        "h_min_over_C0": {"max": 0.7},
        "relative_tilt_rad": {"min": 1e-4, "max": 2e-4},
        "u_z_over_C0": {"min": 0.0},
    }

    def label(**change):
        s = {**base, **change}
        return classify_regime(s, p)

    assert label() == "no_contact"
    assert label(contact_force_max_N=16.0) == "light_contact"
    assert label(contact_force_max_N=80.0) == "heavy_contact"  # > 10 % of F_cls
    assert label(contact_force_max_N=16.0, poincare={"return_error_rel": 0.1}) == "heavy_contact"
    cocked = {"relative_tilt_rad": {"min": 2e-3, "max": 9e-3}, "u_z_over_C0": {"min": 15.0}}
    assert label(contact_force_max_N=150.0, **cocked) == "film_lost"
    assert label(contact_force_max_N=150.0, h_min_over_C0={"max": 6.0}) == "film_lost"
    assert label(status="failed: step size collapsed at t = 0.1 s") == "failed"


# ---------------------------------------------------------------------------- records
@pytest.mark.unit
def test_a_failing_case_is_a_record_with_its_status(tmp_path):
    bad = run_case({"fidelity": "bogus"}, 7, "k7")
    assert bad["status"].startswith("error:") and bad["regime"] == "failed"
    assert bad["case_index"] == 7 and bad["case_key"] == "k7"
    good = run_case(SealParameters(tau_end=40.0).as_dict(), 8, "k8")
    assert good["status"] == "ok" and "h_min_over_C0.min" in good
    w = _PartWriter(tmp_path, flush_seconds=1e9)
    w.add(bad)
    w.flush()
    w.add(good)
    w.flush()
    t = read_records(tmp_path)
    assert t.num_rows == 2 and t.column("case_key").to_pylist() == ["k7", "k8"]
    assert t.column("h_min_over_C0.min").to_pylist()[0] is None
    assert not list((tmp_path / "parts").glob(".*.tmp"))


@pytest.mark.unit
@pytest.mark.slow
def test_a_local_cluster_sweep_records_what_seal_rig_simulate_writes(tmp_path):
    spec = load_spec(_write(tmp_path, SPEC6))
    out = tmp_path / "sweep"
    rep = run_sweep(spec, out, workers=2, stream=io.StringIO())
    assert (rep.total, rep.ran, rep.failed, rep.workers) == (6, 6, 0, 2)
    t = read_records(out)
    assert t.num_rows == 6 and t.column("case_index").to_pylist() == list(range(6))
    records = t.to_pylist()
    assert len({r["worker"] for r in records}) == 2  # both workers ran cases
    for case, rec in zip(spec.cases(), records, strict=True):
        assert rec["case_key"] == case.key and rec["regime"] in ("light_contact", "no_contact")
        summary, _, _ = summary_of_run(SealParameters.from_mapping(case.values), spec.base)
        _same_figures(rec, summary)
    # and one case against seal-rig simulate run as a command, every figure of its summary.json
    case = spec.cases()[3]
    sim_out = tmp_path / "simulate"
    r = _cli(
        "simulate",
        "set1_light_contact",
        "--tau-end",
        "300",
        "--set",
        f"shaft_speed={case.values['shaft_speed']!r}",
        "--set",
        f"rotor_runout={case.values['rotor_runout']!r}",
        "--set",
        "surface_sigma=7.0e-7",
        "--out",
        str(sim_out),
        "--quiet",
    )
    assert r.returncode == 0, r.stderr
    _same_figures(records[3], json.loads((sim_out / "summary.json").read_text()))
    # re-run: everything is recorded, nothing runs
    again = run_sweep(spec, out, workers=2, stream=io.StringIO())
    assert (again.skipped, again.ran) == (6, 0)
    # maps of the sweep
    r = _cli("sweep", "plot", str(out), "--x", "shaft_speed", "--y", "rotor_runout")
    assert r.returncode == 0, r.stderr
    for name in ("regimes.png", "map_h_min_over_sigma_min.png", "index.html", "maps.json"):
        assert (out / "maps" / name).stat().st_size > 500, name
    maps = json.loads((out / "maps" / "maps.json").read_text())
    assert maps["cases"] == 6 and maps["linear_stability"] == "unstable"


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.unit
@pytest.mark.slow
def test_a_sweep_runs_on_a_separately_started_scheduler_and_workers(tmp_path):
    bindir = Path(sys.executable).parent
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = []
    with contextlib.ExitStack() as files:
        try:
            _run_on_scheduler(tmp_path, bindir, port, address, procs, files)
        finally:
            for p in reversed(procs):
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
            for p in procs:
                try:
                    p.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()


def _run_on_scheduler(tmp_path, bindir, port, address, procs, files):
    """Scheduler and two workers as processes (in ``procs``), then the sweep against them."""
    log = files.enter_context((tmp_path / "scheduler.log").open("w"))
    procs.append(
        subprocess.Popen(
            [str(bindir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", str(port)],
            stdout=log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    )
    for i in range(2):
        log = files.enter_context((tmp_path / f"worker{i}.log").open("w"))
        procs.append(
            subprocess.Popen(
                [
                    str(bindir / "dask"),
                    "worker",
                    address,
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                ],
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        )
    wait_until(
        lambda: (
            (tmp_path / "worker1.log").read_text().count("Registered to") >= 1
            and (tmp_path / "worker0.log").read_text().count("Registered to") >= 1
        ),
        60,
        "two workers registered with the scheduler",
    )
    spec = _write(tmp_path, SPEC6)
    out = tmp_path / "sweep"
    r = _cli("sweep", str(spec), "--out", str(out), "--scheduler", address)
    assert r.returncode == 0, r.stderr
    assert "6 cases run (0 failed)" in r.stdout
    records = read_records(out).to_pylist()
    assert len(records) == 6
    assert {rec["worker"] for rec in records} <= {
        line.split("Start worker at:")[1].split()[0]
        for i in range(2)
        for line in (tmp_path / f"worker{i}.log").read_text().splitlines()
        if "Start worker at:" in line
    }
    loaded = load_spec(spec)
    case = loaded.cases()[5]
    summary, _, _ = summary_of_run(SealParameters.from_mapping(case.values), loaded.base)
    _same_figures(records[5], summary)


@pytest.mark.unit
@pytest.mark.slow
def test_a_killed_sweep_resumes_and_records_every_case_once(tmp_path):
    spec = _write(
        tmp_path,
        {
            "base": "set1_light_contact",
            # cases long enough that the 16 outlast the first part (written 2 s after the first
            # case ends) on a fast machine too: at 4000 all were done there before it
            "tau_end": 16000,
            "axes": {
                "shaft_speed": {"start": 800, "stop": 1600, "num": 8},
                "rotor_runout": [1e-3, 2e-3],
            },
        },
    )
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "seal_sim_pkg.app.cli", "sweep", str(spec), "--out", str(out)]
    cmd += ["--workers", "2"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        wait_until(
            lambda: any((out / "parts").glob("part-*.parquet")) or proc.poll() is not None,
            180,
            "the first recorded part",
        )
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its cluster, as a batch system would
        proc.wait()
    first = read_records(out).num_rows
    assert 1 <= first < 16, "the kill came too late to test resumption"
    r = _cli("sweep", str(spec), "--out", str(out), "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert f"{16 - first} cases run (0 failed), {first} recorded before" in r.stdout
    rows = sum(pq.read_table(p).num_rows for p in (out / "parts").glob("part-*.parquet"))
    t = read_records(out)
    assert rows == 16 and t.num_rows == 16
    assert sorted(t.column("case_index").to_pylist()) == list(range(16))


@pytest.mark.unit
@pytest.mark.slow  # a CLI process drawing the chart: 4-5 s (make test)
def test_the_chart_command_draws_the_linear_theory_of_a_spec(tmp_path):
    spec = _write(tmp_path, SPEC6)
    r = _cli("chart", str(spec), "--out", str(tmp_path / "chart"), timeout=120)
    assert r.returncode == 0, r.stderr
    assert "none in range" in r.stdout
    doc = json.loads((tmp_path / "chart" / "chart.json").read_text())
    assert doc["runouts_rad"] == [1e-3, 2e-3] and len(doc["speeds_rad_s"]) == 81
    assert min(doc["growth_rate_per_s"]) > 0
    r = _cli("chart", "set2_heavy_contact", "--out", str(tmp_path / "c2"), timeout=120)
    assert r.returncode == 0 and "threshold: 3318" in r.stdout, r.stdout


@pytest.mark.unit
def test_the_sweep_module_is_the_only_one_that_needs_dask():
    code = (
        "import sys\n"
        "sys.modules['dask'] = sys.modules['distributed'] = sys.modules['pyarrow'] = None\n"
        "import seal_sim_pkg.app.cli, seal_sim_pkg.app.sweep\n"
        "from seal_sim_pkg.app.sweep import parse_spec\n"
        f"parse_spec({SPEC6!r}).cases()\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO)
    assert r.returncode == 0, r.stderr
