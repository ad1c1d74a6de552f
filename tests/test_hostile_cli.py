"""Bad command lines and files get a one-line error naming what is wrong and exit code 2, before
anything runs (no traceback); values are read as ROS reads them (docs/reliability.md)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from seal_monitor_pkg.core.bag import BagRun
from seal_monitor_pkg.core.offline import settings_for
from seal_monitor_pkg.core.settings import SettingsError
from seal_sim_pkg.interface.files import load_ros_parameters, parse_value
from seal_sim_pkg.interface.paramspec import ParameterError
from seal_sim_pkg.testing import claim_domain

from conftest import REPO

pytestmark = pytest.mark.unit


def _cli(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "seal_sim_pkg.app.cli", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
    )


def _one_line_error(r, *words):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    lines = [line for line in r.stderr.splitlines() if "error:" in line]
    assert len(lines) == 1, r.stderr
    for w in words:
        assert w in lines[0], (w, lines[0])


def test_malformed_yaml_is_named_with_its_problem(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("simulator:\n  ros__parameters: [1, 2\n")
    _one_line_error(
        _cli("simulate", str(bad), "--out", str(tmp_path / "o")), "bad.yaml", "not valid YAML"
    )
    assert not (tmp_path / "o").exists()


def test_a_yaml_list_is_not_a_parameter_file(tmp_path):
    bad = tmp_path / "list.yaml"
    bad.write_text("- 1\n- 2\n")
    _one_line_error(
        _cli("simulate", str(bad), "--out", str(tmp_path / "o")), "list.yaml", "holds a list"
    )


@pytest.mark.parametrize("out", ["FILE", "/proc/seal_rig_x", "/dev/null/x"])
def test_an_output_folder_that_cannot_be_made_is_refused_before_running(tmp_path, out):
    if out == "FILE":
        out = str(tmp_path / "a_file")
        (tmp_path / "a_file").write_text("x")
    r = _cli("simulate", "set1_light_contact", "--tau-end", "10", "--out", out)
    _one_line_error(r, "--out", out)


def test_a_run_that_would_not_fit_in_memory_is_refused_with_what_fits(tmp_path):
    r = _cli("simulate", "set1_light_contact", "--tau-end", "1e7", "--out", str(tmp_path / "o"))
    _one_line_error(r, "'tau_end'", "GB", "at most tau_end")
    assert not (tmp_path / "o").exists()


def test_values_are_read_as_ros_reads_them(tmp_path):
    assert parse_value("1e-7") == 1e-7 and parse_value("1.0e5") == 1e5 and parse_value("3") == 3
    assert parse_value("true") is True and parse_value("[0, 90]") == [0, 90]
    f = tmp_path / "p.yaml"
    f.write_text(
        "monitor:\n  ros__parameters:\n    surface_sigma: 1e-7\n    film_margin:\n      alert: 4\n"
    )
    assert load_ros_parameters(f, "monitor") == {"surface_sigma": 1e-7, "film_margin.alert": 4}
    with pytest.raises(ParameterError, match="no 'simulator: ros__parameters:'"):
        load_ros_parameters(f, "simulator")


def test_a_bag_without_the_seals_sigma_is_not_analysed_with_another_seals():
    with pytest.raises(SettingsError, match="surface_sigma and clearance"):
        settings_for(BagRun())
    s = settings_for(BagRun(), overrides={"surface_sigma": 1e-7, "clearance": 5e-6})
    assert s.surface_sigma == 1e-7
    run = BagRun(
        diagnostics=[
            {
                "hardware_id": "seal_rig_simulator",
                "values": {"surface_sigma_m": "1e-07", "clearance_m": "5e-06"},
            }
        ]
    )
    assert settings_for(run).surface_sigma == 1e-7


@pytest.mark.slow  # a command-line process that loads the monitor and the bag reader
def test_analyze_of_something_that_is_not_a_bag_is_refused(tmp_path):
    _one_line_error(
        _cli("analyze", str(tmp_path), "--out", str(tmp_path / "o")), "no metadata.yaml"
    )


def test_claimed_domains_are_exclusive_across_processes():
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "from seal_sim_pkg.testing import claim_domain\n"
        "import time\n"
        "lock = claim_domain(%d)\n"
    )
    with claim_domain() as mine:
        r = subprocess.run(
            [sys.executable, "-c", code % (str(REPO), mine.domain_id)],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode != 0 and f"ROS domain {mine.domain_id} is in use" in r.stderr
        other = claim_domain()
        assert other.domain_id != mine.domain_id
        other.release()
    # released: free again
    again = claim_domain(mine.domain_id)
    again.release()


def test_analyze_of_a_bag_without_blocks_writes_its_page_and_says_so(tmp_path):
    """A record cut short before the first block (a full disk at the start): a report, no crash."""
    from seal_monitor_pkg.core.bag import BlockBagWriter
    from seal_sim_pkg.interface.contract import TOPIC_ALARM

    bag = tmp_path / "bag"
    with BlockBagWriter(bag) as w:
        w.write_seal_report(0.0, 9e-7, 5e-6)
        w.write_status(TOPIC_ALARM, 0.0, 3, "no data yet", {"level": "STALE"})
    r = _cli("analyze", str(bag), "--out", str(tmp_path / "an"), "--quiet")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    page = (tmp_path / "an" / "report.html").read_text()
    assert "<html" in page.lower()
