"""Shared fixtures: preset parameter sets, the source tree, a private ROS environment."""

import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from seal_sim_pkg import SealParameters, preset_path

#: the source tree (the repository root)
REPO = Path(__file__).resolve().parents[1]

#: the launch_testing files under launch/ run with `launch_test` (tests/test_ros2_cli.py runs
#: them) or when named (`pytest tests/launch/...`, `colcon test --pytest-args tests/launch/...`):
#: not in the suite's own pass, which need not have launch_testing installed
collect_ignore = ["launch"]

#: every test is of exactly one kind (markers in pyproject.toml); ``slow`` may come on top
KINDS = ("unit", "validation", "ros")


#: the test files that take longest, handed out first: pytest-xdist (``--dist loadfile
#: --no-loadscope-reorder``, as ``make test`` runs the ROS tests) gives out files in collection
#: order, and a long one given out last would leave the other worker idle at the end (their
#: times: docs/performance.md, "The test suite")
LONGEST_FIRST = (
    "test_view_live.py",
    "test_scenario_parallel.py",
    "test_report_pages_rig.py",
    "test_recording.py",
    "test_simulator_node.py",
    "test_ros2_cli.py",
)


def pytest_collection_modifyitems(config, items):
    """Refuse a test without its kind: ``make test-unit`` cannot miss or take one by accident.

    ``timing`` (pacing, latency, wall-time bounds) goes on ``ros`` tests only. The files of
    :data:`LONGEST_FIRST` come first, in that order (each file's tests in theirs).
    """
    rank = {name: k for k, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))
    bad = [
        item.nodeid
        for item in items
        if sum(item.get_closest_marker(k) is not None for k in KINDS) != 1
    ]
    if bad:
        raise pytest.UsageError(
            "tests need exactly one of the markers " + ", ".join(KINDS) + ":\n  " + "\n  ".join(bad)
        )
    not_ros = [
        item.nodeid
        for item in items
        if item.get_closest_marker("timing") is not None and item.get_closest_marker("ros") is None
    ]
    if not_ros:
        raise pytest.UsageError(
            "the timing marker is for ros tests (ROS-free ones measure in bench/):\n  "
            + "\n  ".join(not_ros)
        )


def pytest_collection_finish(session):
    """Refuse ``timing`` tests on more than one pytest-xdist worker (those ``-m`` selected):
    another test would share the cores they measure on (``make test`` runs them last, alone)."""
    timing = [i.nodeid for i in session.items if i.get_closest_marker("timing") is not None]
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    if timing and workers > 1:
        raise pytest.UsageError(
            f"{len(timing)} timing test(s) selected on {workers} pytest-xdist workers: they "
            "assert pacing, latency or wall-time bounds and must have the machine to "
            'themselves; run them without -n, or deselect them (-m "not timing"):\n  '
            + "\n  ".join(timing)
        )


def wait_until(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll ``predicate`` until it holds; AssertionError naming ``what`` after ``timeout`` s."""
    end = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.05)


#: the rig's sample rate (Hz): sample k of a run is at t = k / FS
FS = 20480.0


def bag_count(bag: Path, topic: str) -> int:
    """Messages of ``topic`` in the bag's completed splits (its metadata.yaml, rewritten
    atomically by the recorder at each split; 0 before the first)."""
    import yaml

    meta = bag / "metadata.yaml"
    if not meta.is_file():
        return 0
    info = yaml.safe_load(meta.read_text())["rosbag2_bagfile_information"]
    return sum(
        t["message_count"]
        for t in info["topics_with_message_count"]
        if t["topic_metadata"]["name"] == topic
    )


def bag_times(bag: Path, kind: str = "tilt") -> np.ndarray:
    """The sample times (s) of one stream of a recorded bag, in order."""
    from seal_monitor_pkg.core.bag import read_bag

    return read_bag(bag).series(kind)[1][:, 0]


def assert_every_sample_once(t: np.ndarray, fs: float = FS) -> None:
    """Sample times from t = 0 on, one 1 / ``fs`` apart: none missing, none repeated."""
    k = np.rint(t * fs)
    assert k[0] == 0, f"first sample at t = {t[0]}"
    np.testing.assert_array_equal(np.diff(k), 1.0)


def half_splits(bag: Path) -> list[str]:
    """Splits being written or left half written (the recorder writes ``.split_*``, moves the
    file into the bag and removes the folder; a failed write removes it too)."""
    return [p.name for p in bag.iterdir() if p.name.startswith(".split_")]


def assert_no_half_splits(bag: Path) -> None:
    """No split left half written (for a recorder that has stopped)."""
    assert not half_splits(bag)


def preset(name: str, **over) -> SealParameters:
    return SealParameters.from_file(preset_path(name), over)


def plausible_states(
    p: SealParameters, rng: np.random.Generator, count: int = 6
) -> list[np.ndarray]:
    """States near the operating point of ``p``, some of them in contact."""
    from seal_sim_pkg.core import model

    out = []
    for _ in range(count):
        y = model.initial_state(p)
        y[6] = rng.uniform(0, 2 * math.pi)
        rel = rng.uniform(0, 1.2e-4)
        ang = rng.uniform(0, 2 * math.pi)
        y[0] = p.rotor_runout * math.cos(y[6]) + rel * math.cos(ang)
        y[1] = p.rotor_runout * math.sin(y[6]) + rel * math.sin(ang)
        y[2] = rng.uniform(-2.5e-6, 1e-6)
        y[3:6] = rng.normal(0, [0.2, 0.2, 2e-4])
        out.append(y)
    return out


@pytest.fixture
def set1():
    return preset("set1_light_contact")


@pytest.fixture
def set2():
    return preset("set2_heavy_contact")


@pytest.fixture
def ros_env(tmp_path, monkeypatch):
    """ROS settings for one test (a domain of its own, localhost, UDP, temp logs).

    They are also applied to this process; the domain is released after the test.
    """
    from seal_sim_pkg.testing import ROS_ENV_KEYS, release_domain
    from seal_sim_pkg.testing import ros_env as make_env

    env = make_env(tmp_path)
    for k in ROS_ENV_KEYS:
        monkeypatch.setenv(k, env[k])
    yield env
    release_domain(int(env["ROS_DOMAIN_ID"]))
