"""The offline CLI writes summary, series and plots; bad input fails before running."""

import json
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.unit


def _run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.app.cli", *args],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=cwd,
    )


@pytest.mark.slow
def test_simulate_writes_summary_series_and_plots(tmp_path):
    out = tmp_path / "run"
    r = _run(
        "simulate",
        "set1_light_contact",
        "--tau-end",
        "300",
        "--set",
        "rotor_runout=1.5e-3",
        "--out",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    s = json.loads((out / "summary.json").read_text())
    for key in ("r_b", "F_cls", "K_s", "D_s", "I_t", "S_y", "omega_c", "sigma_s", "y_s"):
        assert key in s["derived"]
    for key in (
        "steady_window_tau",
        "h_min_over_C0",
        "h_min_over_sigma_min",
        "contact_force_max_N",
        "contact_time_fraction",
        "thinnest_film_at",
        "spectrum_peaks",
        "poincare",
        "status",
        "fidelity",
        "wall_time_s",
        "real_time_factor",
    ):
        assert key in s, key
    assert s["status"] == "ok" and s["fidelity"] == "live"
    assert s["parameters"]["rotor_runout"] == 1.5e-3
    assert s["steady_window_tau"][0] == s["steady_window_tau"][1] / 2
    assert len(s["spectrum_peaks"]) == 8 and set(s["spectrum_peaks"][0]) == {
        "order",
        "amplitude_rad",
    }
    assert s["thinnest_film_at"] in ("inner", "outer")
    z = np.load(out / "series.npz")
    assert z["t"].size == s["samples"] and z["probes"].shape == (z["t"].size, 3)
    assert np.all(np.diff(z["t"]) > 0)
    for png in ("h_min.png", "spectrum.png", "orbit.png", "contact_force.png", "pressure.png"):
        assert (out / png).stat().st_size > 10_000
    assert "%" in r.stderr  # progress display


def test_bad_override_fails_with_a_clear_message_and_runs_nothing(tmp_path):
    out = tmp_path / "run"
    r = _run("simulate", "set1_light_contact", "--set", "clearance=-5e-6", "--out", str(out))
    assert r.returncode == 2
    assert "'clearance'" in r.stderr and "-5e-06" in r.stderr and "must be" in r.stderr
    assert not out.exists()
    r = _run("simulate", "set1_light_contact", "--set", "clearnce=5e-6", "--out", str(out))
    assert r.returncode == 2 and "clearnce" in r.stderr


def test_seal_rig_run_passes_whole_numbers_to_double_parameters_as_doubles():
    """ROS types '-p real_time_factor:=0' as an integer and the node refuses it: --set 0 works."""
    from seal_sim_pkg.app.rig import _ros_overrides

    args = _ros_overrides(
        {
            "real_time_factor": "0",
            "probe_angles_deg": "[0, 90,180.5]",
            "noise_seed": "3",
            "fidelity": "reference",
        }
    )
    assert args == [
        "-p",
        "real_time_factor:=0.0",
        "-p",
        "probe_angles_deg:=[0.0, 90.0, 180.5]",
        "-p",
        "noise_seed:=3",
        "-p",
        "fidelity:=reference",
    ]
