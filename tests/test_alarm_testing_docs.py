"""The pytest-plugin example of docs/alarm_testing.md, run as a user would run it.

The two files of the example are copied out of the document into a fresh folder and pytest runs
them there, in its own process: the ``seal_rig_scenario`` fixture must come from the installed
plugin (the ``pytest11`` entry point), not from this suite.
"""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import REPO

pytestmark = [pytest.mark.ros, pytest.mark.slow]

DOC = REPO / "docs" / "alarm_testing.md"


def examples() -> dict[str, str]:
    """The files of the document: ``<!-- example: NAME -->`` followed by a python block."""
    text = DOC.read_text()
    found = re.findall(r"<!-- example: (\S+) -->\s*```python\n(.*?)```", text, re.S)
    return dict(found)


def test_the_document_holds_the_consumer_and_its_tests():
    files = examples()
    assert set(files) == {"trip_bridge.py", "test_trip_bridge.py"}
    assert "seal_rig_scenario" in files["test_trip_bridge.py"]


def test_the_plugin_is_registered_by_the_installed_package():
    from importlib.metadata import entry_points

    names = {ep.name: ep.value for ep in entry_points(group="pytest11")}
    assert names.get("seal_rig") == "seal_sim_pkg.testing.plugin"


def test_the_example_runs_and_passes(tmp_path):
    for name, code in examples().items():
        (tmp_path / name).write_text(code)
    res = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stdout[-4000:] + res.stderr[-2000:]
    assert "2 passed" in res.stdout
