"""``seal-rig run``'s report written by a process of its own (no ROS in it: it forks its reader).

The same report as ``analyze_to_dir`` in the caller's process, the errors handed over (a disk's
OSError as an OSError), progress on the way, and a child ended with what it started.
"""

import contextlib
import json
import os
import signal
import subprocess
import threading
import time

import pytest
from test_report_streaming import C0, SIGMA, write_bag

from seal_monitor_pkg.core.offline import analyze_to_dir
from seal_sim_pkg.app.report_process import ReportProcess, ReportProcessError

pytestmark = pytest.mark.unit

SEAL = {"surface_sigma": SIGMA, "clearance": C0}


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bags") / "bag"
    write_bag(path, 2.0)
    return path


@pytest.mark.slow  # two reports with their figures: 4-6 s (make test)
def test_the_report_process_writes_the_report_analyze_to_dir_writes(bag, tmp_path):
    here = analyze_to_dir(bag, tmp_path / "here", None, SEAL, title="t")
    seen: list[tuple[float, float]] = []
    with ReportProcess() as child:
        there = child.analyze(
            bag, tmp_path / "there", None, SEAL, "t", lambda f, t: seen.append((f, t))
        )
    # summary.json as both processes wrote it, and the summary handed over
    # the files' paths differ by their folder
    assert [p.replace("/there/", "/here/") for p in there.pop("report")] == here.pop("report")
    recording = there.pop("recording")
    assert (recording and recording.replace("/there/", "/here/")) == here.pop("recording")
    assert json.dumps(there, default=float) == json.dumps(here, default=float)
    written = json.loads((tmp_path / "there" / "summary.json").read_text())
    assert written["alarm_events"] == here["alarm_events"]
    for name in ("h_min.png", "spectrum.png", "alarms.png"):
        assert (tmp_path / "there" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()
    assert seen and seen[-1][0] == 1.0


def test_a_disk_error_in_the_report_process_is_an_oserror_here(bag, tmp_path):
    out = tmp_path / "out"
    (out / "summary.json").mkdir(parents=True)  # the summary cannot be written
    with ReportProcess() as child, pytest.raises(OSError) as err:
        child.analyze(bag, out, None, SEAL, "t")
    assert err.type is IsADirectoryError and str(out / "summary.json") in str(err.value)


def test_another_error_is_named_and_a_killed_child_is_an_error(bag, tmp_path):
    """The analysis's own error is reported (seal-rig run records it: no second attempt); a
    child that ended with no answer is not (the run's process writes the report then)."""
    with ReportProcess() as child, pytest.raises(ReportProcessError, match="surface_sigma") as err:
        child.analyze(bag, tmp_path / "out", None, {"surface_sigma": -1.0, "clearance": C0}, "t")
    assert err.value.reported is True
    assert child._popen.returncode == 0  # it ended by itself once it had answered
    with ReportProcess() as child:
        os.kill(child._popen.pid, signal.SIGKILL)
        with pytest.raises(ReportProcessError, match="exit code -9") as err:
            child.analyze(bag, tmp_path / "out2", None, SEAL, "t")
    assert err.value.reported is False


@pytest.mark.slow  # a report begun: 2-3 s
def test_closing_ends_the_child_and_the_processes_it_started(tmp_path):
    """Ended while its bag reader and recording processes run: none of them is left."""
    big = tmp_path / "big"
    write_bag(big, 20.0)  # a bag of 16 MB and more: a forked reader
    child = ReportProcess()
    pid = child._popen.pid
    done = threading.Event()

    def analyse() -> None:
        with contextlib.suppress(Exception):  # the child is ended below
            child.analyze(big, tmp_path / "out", None, SEAL, "t", lambda f, t: done.set())

    worker = threading.Thread(target=analyse, daemon=True)
    worker.start()
    assert done.wait(120), "no progress from the report process"
    group = subprocess.run(["pgrep", "-g", str(pid)], capture_output=True, text=True)
    assert len(group.stdout.split()) >= 2, group.stdout  # the child and its reader
    child.close()
    worker.join(30)
    deadline = time.monotonic() + 5.0
    while time.monotonic() < deadline:
        left = subprocess.run(["pgrep", "-g", str(pid)], capture_output=True, text=True)
        if not left.stdout.split():
            break
        time.sleep(0.05)
    assert left.stdout.split() == []


@pytest.mark.slow  # two reports with their figures: 4-6 s (make test)
def test_the_figures_drawn_in_a_forked_child_are_those_drawn_here(bag, tmp_path, monkeypatch):
    """Where a fork is safe, a child draws half of the report's figures: the same files."""
    from seal_monitor_pkg.core import report

    forked: list[bool] = []
    answers: list[object] = []
    start, result = report._FigureChild.__init__, report._FigureChild.result

    def counted(self, *args):
        forked.append(True)
        start(self, *args)

    def kept(self, *args):
        answers.append(result(self, *args))
        return answers[-1]

    monkeypatch.setattr(report._FigureChild, "__init__", counted)
    monkeypatch.setattr(report._FigureChild, "result", kept)
    monkeypatch.setattr(report, "fork_is_safe", lambda: True)  # whatever else ran in this process
    split = analyze_to_dir(bag, tmp_path / "split", None, SEAL, title="t")
    assert forked == [True]
    # the child drew its figures (it did not leave them to this process)
    assert isinstance(answers[0], dict) and answers[0]["h_min.png"], answers
    monkeypatch.setattr(report, "fork_is_safe", lambda: False)
    here = analyze_to_dir(bag, tmp_path / "here", None, SEAL, title="t")
    assert forked == [True]
    names = [p.rsplit("/", 1)[-1] for p in here["report"]]
    assert names == [p.rsplit("/", 1)[-1] for p in split["report"]]
    # the synthetic bag has no meter stream: no meters.png
    assert set(names) >= {"h_min.png", "waterfall.png", "spectrum.png", "report.html"}
    for name in names:
        assert (tmp_path / "split" / name).read_bytes() == (tmp_path / "here" / name).read_bytes()


@pytest.mark.slow  # two reports with their figures: 4-6 s (make test)
@pytest.mark.parametrize("reader_process", [False, True], ids=["rrd_beside", "rrd_after"])
def test_the_report_links_the_files_its_folder_holds_once_written(bag, tmp_path, reader_process):
    """summary.json and recording.rrd are in the folder before the page that links them.

    (The page linked what was there when it was written: the recording process's file only if
    that had begun it, summary.json only in a folder analysed before.)
    """
    import re

    from seal_monitor_pkg.core.pages import RUN_FILES

    out = tmp_path / "out"
    summary = analyze_to_dir(bag, out, None, SEAL, title="t", reader_process=reader_process)
    assert summary["recording"] == str((out / "recording.rrd").resolve())
    page = (out / "report.html").read_text(encoding="utf-8")
    files = re.search(r'<ul class="files">(.*?)</ul>', page)
    assert files, "no Files list"
    linked = re.findall(r'<a href="([^"]+)">', files.group(1))
    assert linked == ["summary.json", "recording.rrd"]
    # and what it links is what the folder holds of the run's files
    assert linked == [n for n, _ in RUN_FILES if (out / n.rstrip("/")).exists()]
    assert json.loads((out / "summary.json").read_text())["report"] == summary["report"]


def test_a_figure_child_that_dies_leaves_its_figures_to_the_parent(bag, tmp_path, monkeypatch):
    from seal_monitor_pkg.core import report

    def dies(figures, jobs, conn, parent_pid):
        os._exit(3)

    monkeypatch.setattr(report, "_child_draws", dies)
    monkeypatch.setattr(report, "fork_is_safe", lambda: True)
    summary = analyze_to_dir(bag, tmp_path / "out", None, SEAL, title="t")
    names = [p.rsplit("/", 1)[-1] for p in summary["report"]]
    assert {"h_min.png", "waterfall.png"} <= set(names)  # the child's (no meter stream here)
    for name in ("h_min.png", "waterfall.png"):
        assert (tmp_path / "out" / name).stat().st_size > 1000


@pytest.mark.slow  # a report begun: 3-6 s
def test_a_report_ended_midway_leaves_no_recording_and_no_process(tmp_path):
    """A small bag: analysed in the child with its recording process beside (recording.rrd written
    meanwhile); ended once the file is begun, as a Ctrl-C ends it: the child unwinds, its
    recording process is ended and the unfinished file removed."""
    small = tmp_path / "small"
    write_bag(small, 6.0)  # below 16 MB: analysed in the child, the recording beside it
    out = tmp_path / "out"
    out.mkdir()
    child = ReportProcess()
    pid = child._popen.pid

    def stop_once_the_recording_is_begun(fraction: float, data_s: float) -> None:
        # the child held at its first progress (mid-analysis) until its recording process has
        # begun the file, then let go and ended at once
        os.kill(pid, signal.SIGSTOP)
        try:
            end = time.monotonic() + 30.0
            while not (out / "recording.rrd").exists() and time.monotonic() < end:
                time.sleep(0.01)
        finally:
            os.kill(pid, signal.SIGCONT)
        assert (out / "recording.rrd").exists(), "no recording begun"
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        child.analyze(small, out, None, SEAL, "t", stop_once_the_recording_is_begun)
    assert child._popen.poll() is not None  # ended before the caller went on
    assert child._popen.returncode == 128 + signal.SIGTERM  # it unwound (not killed)
    assert not (out / "recording.rrd").exists()
    left = subprocess.run(["pgrep", "-g", str(pid)], capture_output=True, text=True)
    assert left.stdout.split() == []
