"""`seal-rig run` and `seal-rig scenario run` under the signals a user or a script sends.

A second Ctrl-C while the rig stops, SIGTERM (systemd, a CI runner's timeout) and SIGINT mixed:
the command stops its nodes in order and to the end, every node exits 0 within 5 s without a
traceback, and the bag lists every split. (``ros2 launch`` and ``ros2 run`` under the same
signals: tests/test_ros2_cli.py.)
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml

from seal_sim_pkg.testing import BIN

from conftest import wait_until

# timing: every node stops within 5 s
pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timing]

STOP_WITHIN_S = 5.0
STOPPED = re.compile(r"stopped \((SIG[A-Z]+)\) in ([0-9.]+) s, exit code (-?[0-9]+)")


def _streaming(logs: Path) -> bool:
    """The simulator of a run whose node logs are in ``logs`` streams."""
    log = logs / "simulator.log"
    return log.is_file() and "matched on every stream: starting" in log.read_text()


def _assert_nodes_stopped_cleanly(logs: Path, nodes: tuple[str, ...]) -> None:
    for name in nodes:
        text = (logs / f"{name}.log").read_text()
        assert "Traceback" not in text and "KeyboardInterrupt" not in text, text[-3000:]
        found = STOPPED.findall(text)
        assert found, (name, text[-3000:])
        _, took, code = found[-1]
        assert code == "0" and float(took) <= STOP_WITHIN_S, (name, found)


def _assert_bag_closed(bag: Path) -> None:
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    listed = info["relative_file_paths"]
    assert listed and sorted(listed) == sorted(p.name for p in bag.glob("*.mcap")), listed
    assert not [p.name for p in bag.iterdir() if p.name.startswith(".")]


def _start(args: list[str]) -> subprocess.Popen:
    return subprocess.Popen(
        [str(BIN / "seal-rig"), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a terminal's job: its own process group
    )


def _signals(proc: subprocess.Popen, plan: list[tuple[float, int]]) -> None:
    t0 = time.monotonic()
    for at, sig in plan:
        time.sleep(max(0.0, t0 + at - time.monotonic()))
        proc.send_signal(sig)


def _storm(proc: subprocess.Popen, signals: tuple[int, ...], every_s: float, for_s: float) -> None:
    """``signals`` in turn every ``every_s`` until ``proc`` has exited (at most ``for_s``)."""
    deadline = time.monotonic() + for_s
    n = 0
    while proc.poll() is None and time.monotonic() < deadline:
        proc.send_signal(signals[n % len(signals)])  # (nothing once it has exited)
        n += 1
        time.sleep(every_s)


def _finish(proc: subprocess.Popen, timeout: float = 120) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_seal_rig_run_takes_ctrl_c_three_times(tmp_path):
    out = tmp_path / "run"
    proc = _start(["run", "set2_heavy_contact", "--duration", "600", "--out", str(out)])
    try:
        wait_until(lambda: _streaming(out / "logs"), 240, "the stream")
        time.sleep(2.5)  # two splits of stream in the bag
        # Ctrl-C, and twice more while the rig stops (the simulator first, then the others)
        _signals(proc, [(0.0, signal.SIGINT), (0.3, signal.SIGINT), (1.5, signal.SIGINT)])
    finally:
        stdout, stderr = _finish(proc)
    assert proc.returncode == 0, stdout + stderr
    assert "Traceback" not in stderr, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stop_reason"] == "interrupted (Ctrl-C)"
    assert summary["exit_codes"] == {"simulator": 0, "monitor": 0, "recorder": 0}
    _assert_nodes_stopped_cleanly(out / "logs", ("simulator", "monitor", "recorder"))
    _assert_bag_closed(out / "bag")


def test_a_ctrl_c_while_the_report_is_written_ends_the_report_and_keeps_the_run(tmp_path):
    """The run ended by its duration; a Ctrl-C during its report (no repeat of a stop's)."""
    import threading

    out = tmp_path / "run"
    flat_out = ["--set", "real_time_factor=0.0"]
    proc = _start(["run", "set2_heavy_contact", "--duration", "20", *flat_out, "--out", str(out)])
    lines: list[str] = []
    reporting = threading.Event()

    def read_stderr() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            if line.startswith("writing the report"):
                reporting.set()

    reader = threading.Thread(target=read_stderr, daemon=True)
    reader.start()
    try:
        assert reporting.wait(240), "".join(lines)
        time.sleep(0.2)  # into the bag's analysis
        assert proc.poll() is None, "the report was written before the Ctrl-C"
        t0 = time.monotonic()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(30)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        reader.join(10)
    stderr = "".join(lines)
    assert code == 130, stderr
    assert took < 5.0, (took, stderr)
    assert "Traceback" not in stderr and "report interrupted (Ctrl-C)" in stderr, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["report_interrupted"] is True
    assert summary["stop_reason"] != "interrupted (Ctrl-C)", summary["stop_reason"]
    assert summary["exit_codes"] == {"simulator": 0, "monitor": 0, "recorder": 0}
    assert summary["bag_path"] == str(out / "bag")
    _assert_bag_closed(out / "bag")
    # the report's process went with it, and its bag reader and recording processes
    left = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True)
    assert left.stdout.split() == []
    # (their command lines: `python -c "from seal_sim_pkg... import _serve; ..."`)
    left = subprocess.run(
        ["pgrep", "-f", r"(report_process|recording_process|core\.reader) import _serve"],
        capture_output=True,
        text=True,
    )
    assert left.stdout.split() == []
    assert not (out / "recording.rrd").exists()  # no unfinished recording


def test_seal_rig_run_takes_sigterm_and_a_ctrl_c_while_it_stops(tmp_path):
    """systemd / a CI timeout: SIGTERM; Ctrl-Cs on top while the nodes stop, and after.

    The same request, to the end: a Ctrl-C every 50 ms until the command has exited, so that
    some land after the nodes have stopped (one there once ended it with 130, as if before the
    stream; a SIGTERM held during the stop hid that). A SIGTERM on top: tests/test_cli.py.
    """
    out = tmp_path / "run"
    proc = _start(["run", "set2_heavy_contact", "--duration", "600", "--out", str(out)])
    try:
        wait_until(lambda: _streaming(out / "logs"), 240, "the stream")
        time.sleep(2.5)
        proc.send_signal(signal.SIGTERM)
        _storm(proc, (signal.SIGINT,), every_s=0.05, for_s=30.0)
    finally:
        stdout, stderr = _finish(proc)
    assert proc.returncode == 128 + signal.SIGTERM, stdout + stderr
    assert "Traceback" not in stderr and "interrupted" not in stderr, stderr
    _assert_nodes_stopped_cleanly(out / "logs", ("simulator", "monitor", "recorder"))
    _assert_bag_closed(out / "bag")


def test_seal_rig_scenario_run_takes_ctrl_c_twice(tmp_path):
    out = tmp_path / "runs"
    proc = _start(["scenario", "run", "speed_excursion", "--out", str(out)])
    bag = out / "speed_excursion" / "bag"
    try:
        wait_until(lambda: _streaming(out / "speed_excursion" / "logs"), 240, "the stream")
        time.sleep(2.5)
        _signals(proc, [(0.0, signal.SIGINT), (0.4, signal.SIGINT)])
    finally:
        stdout, stderr = _finish(proc)
    assert proc.returncode == 130, stdout + stderr  # interrupted
    assert "Traceback" not in stderr, stderr
    _assert_nodes_stopped_cleanly(out / "speed_excursion" / "logs", ("simulator", "monitor"))
    _assert_nodes_stopped_cleanly(out / "speed_excursion" / "logs", ("recorder",))
    assert "interrupted; nodes stopped" in stderr
    _assert_bag_closed(bag)
