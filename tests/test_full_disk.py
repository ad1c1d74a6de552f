"""A recorder that cannot write (a file-size limit, a full disk) says so and keeps what it
wrote; ``seal-rig run`` and scenario runs then report an incomplete record.

Two ways to refuse the recorder's writes:

* a file-size limit (RLIMIT_FSIZE), everywhere: set on the running recorder with prlimit (the
  recorder ignores SIGXFSZ, so a write beyond the limit fails with EFBIG instead of killing it),
  raised again to give the space back;
* a full disk (ENOSPC): the bag on a small tmpfs, filled by a file the test writes and removes
  again. Mounting one needs root (CAP_SYS_ADMIN): where it cannot be mounted these tests skip,
  saying why; the file-size-limit tests, which take the same write path, run everywhere. On a
  full disk the recorder does not retry while the file system says the held data cannot fit
  (``statvfs``), a path the size limit does not reach.
"""

from __future__ import annotations

import errno
import json
import os
import resource
import signal
import subprocess
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from std_srvs.srv import SetBool

from seal_monitor_pkg.core.bag import read_bag
from seal_sim_pkg.interface.contract import (
    ERROR,
    OK,
    RECORDER_HARDWARE_ID,
    RECORDER_STATUS_NAME,
    SERVICE_PAUSE,
    SIMULATOR_HARDWARE_ID,
    TOPIC_DIAGNOSTICS,
    WARN,
)
from seal_sim_pkg.testing import BIN, Listener, NodeProcess

from conftest import (
    FS,
    REPO,
    assert_every_sample_once,
    assert_no_half_splits,
    bag_count,
    bag_times,
    half_splits,
    wait_until,
)

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"
#: a split of 1 s at x1 is about 2.4 MB: a limit of 300 kB refuses every data split
LIMIT_BYTES = 300_000
UNLIMITED = resource.RLIM_INFINITY


def _statuses(msg: DiagnosticArray):
    out = {}
    for st in msg.status:
        if st.hardware_id in (RECORDER_HARDWARE_ID, SIMULATOR_HARDWARE_ID):
            values = {kv.key: kv.value for kv in st.values}
            out[st.hardware_id] = (st.level[0], st.name, st.message, values)
    return out


def _latest(box, hw: str):
    for _, d in reversed(box):
        if hw in d:
            return d[hw]
    return None


def _kept(st) -> float:
    """The data time the bag holds up to, by the recorder's status (nan before any)."""
    text = st[3]["last_data_time_s"]
    return float("nan") if text == "-" else float(text)


def _limit(pid: int, soft: int) -> None:
    resource.prlimit(pid, resource.RLIMIT_FSIZE, (soft, UNLIMITED))


def _start(L: Listener, env, tmp_path, held_mb: float, disk: Path | None = None):
    """The recorder (its bag in ``disk``, default ``tmp_path``) and a simulator at x1."""
    diags = L.subscribe(DiagnosticArray, TOPIC_DIAGNOSTICS, 100, _statuses)
    bag = (disk or tmp_path) / "bag"
    rec = NodeProcess(
        "recorder",
        ["-p", f"bag_path:={bag}", "-p", f"max_held_mb:={held_mb}"],
        env,
        tmp_path / "recorder.log",
    )
    sim = NodeProcess(
        "simulator",
        [
            "--params-file",
            str(CONFIG / "set1_light_contact.yaml"),
            "-p",
            "real_time_factor:=1.0",
            "-p",
            "wait_for_subscribers:=1",
        ],
        env,
        tmp_path / "sim.log",
    )
    return diags, bag, rec, sim


def _recorder(L, diags, predicate, timeout, what):
    def ok() -> bool:
        st = _latest(diags, RECORDER_HARDWARE_ID)
        return st is not None and predicate(st)

    L.wait_for(ok, timeout, what)
    with L.lock:
        return _latest(diags, RECORDER_HARDWARE_ID)


def _no_write_path_traceback(log: str) -> None:
    """No traceback through the write path (a SIGINT landing in the interpreter's own cleanup,
    the shutdown path's business, is not one)."""
    assert "recorder_node.py" not in log and "rosbags" not in log, log[-3000:]


def _refused_then_resumed(
    L: Listener,
    diags,
    bag: Path,
    rec: NodeProcess,
    refuse: Callable[[], None],
    give_back: Callable[[], None],
    reason: str,
) -> int:
    """Refuse the recorder's writes, check what it says and holds, give the space back, check
    it writes again and loses nothing; returns the blocks the simulator published."""
    _recorder(L, diags, lambda st: _kept(st) > 1.0, 120, "a bag with a second of data")
    refuse()
    st = _recorder(L, diags, lambda st: st[0] == ERROR, 30, "the recorder's ERROR")
    assert st[1] == RECORDER_STATUS_NAME
    assert f"cannot write the bag: {reason}" in st[2], st[2]
    held = int(st[3]["messages_held"])
    # while it cannot write: a later status, more held; the bag opens, holds what it says,
    # nothing half written
    level, _, message, values = _recorder(
        L, diags, lambda st: int(st[3]["messages_held"]) > held + 100, 30, "messages held"
    )
    assert level == ERROR and "cannot write the bag" in message, message
    kept = float(values["last_data_time_s"])
    assert f"up to t = {kept:.3f} s" in message
    t = bag_times(bag)
    assert abs(t[-1] - kept) < 1e-6, (t[-1], kept)
    # a write it is trying meanwhile has its .split_N folder until it fails: then it is gone
    wait_until(lambda: not half_splits(bag), 10, "the failed split's folder removed")
    assert rec.alive()
    give_back()  # the space is back
    st = _recorder(
        L,
        diags,
        lambda st: st[0] == OK and st[3]["messages_held"] == "0",
        30,
        "the recorder writing again",
    )
    assert st[3]["messages_lost"] == "0" and st[2] == "recording"
    assert L.call(SetBool, SERVICE_PAUSE, SetBool.Request(data=True)).success
    L.wait_for(
        lambda: (
            (_latest(diags, SIMULATOR_HARDWARE_ID) or (0, "", "", {}))[3].get("paused") == "true"
        ),
        10,
        "the simulator paused",
    )
    with L.lock:
        published = int(_latest(diags, SIMULATOR_HARDWARE_ID)[3]["blocks_published"])
    # the recorder takes what is in flight (on a loaded machine it runs behind)
    L.wait_for(
        lambda: bag_count(bag, "/seal/tilt") == published,
        60,
        "every published block in the bag's splits",
    )
    assert rec.stop() == 0  # nothing lost: a clean exit
    return published


def _every_sample_once(bag: Path, published: int) -> None:
    run = read_bag(bag)
    assert run.topics["/seal/tilt"]["count"] == published
    assert_every_sample_once(run.series("tilt")[1][:, 0])  # the held ones included
    assert_no_half_splits(bag)


def test_a_size_limit_is_reported_the_bag_stays_readable_and_recording_resumes_losing_nothing(
    ros_env, tmp_path
):
    with Listener() as L:
        diags, bag, rec, sim = _start(L, ros_env, tmp_path, held_mb=256.0)
        with rec, sim:

            def refuse() -> None:
                _limit(rec.proc.pid, LIMIT_BYTES)

            def give_back() -> None:
                # an EFBIG write is tried again at each split: three failures before the space
                # comes back
                _recorder(L, diags, lambda st: int(st[3]["write_failures"]) >= 3, 30, "3 failures")
                _limit(rec.proc.pid, UNLIMITED)

            published = _refused_then_resumed(
                L, diags, bag, rec, refuse, give_back, "File too large"
            )
    _every_sample_once(bag, published)
    _no_write_path_traceback(rec.log())


# ---------------------------------------------------------------------- a full disk (ENOSPC)
def _mount_tmpfs(where: Path, size_bytes: int) -> str | None:
    """Mount a tmpfs of ``size_bytes`` at ``where``; None, or why it cannot be mounted."""
    if not hasattr(os, "geteuid") or os.geteuid() != 0:
        return (
            "mounting a small tmpfs needs root: the full-disk (ENOSPC) tests do not run here "
            "(the file-size-limit tests cover the write path)"
        )
    where.mkdir(parents=True, exist_ok=True)
    try:
        res = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size_bytes},mode=0755", "tmpfs", str(where)],
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"cannot mount a tmpfs ({exc}): the full-disk (ENOSPC) tests do not run here"
    if res.returncode != 0:
        why = (res.stderr.strip().splitlines() or [f"exit code {res.returncode}"])[0]
        return f"cannot mount a tmpfs ({why}): the full-disk (ENOSPC) tests do not run here"
    return None


@pytest.fixture
def small_tmpfs(tmp_path):
    """Mounts a tmpfs of the size asked for (bytes) and returns its folder; unmounted after."""
    mounted: list[Path] = []

    def mount(size_bytes: int) -> Path:
        where = tmp_path / f"tmpfs{len(mounted)}"
        why = _mount_tmpfs(where, size_bytes)
        if why is not None:
            pytest.skip(why)
        mounted.append(where)
        return where

    yield mount
    for where in mounted:
        res = subprocess.run(["umount", str(where)], capture_output=True, timeout=30)
        if res.returncode != 0:  # a process still holds a file there: detach it
            subprocess.run(["umount", "-l", str(where)], capture_output=True, timeout=30)


def _fill(path: Path) -> int:
    """Take every free byte of the file system that holds ``path`` with that file (bytes)."""
    n = 0
    with open(path, "ab", buffering=0) as f:
        for size in (1 << 20, 1 << 12):
            chunk = b"\0" * size
            while True:
                try:
                    n += f.write(chunk) or 0
                except OSError as exc:
                    if exc.errno != errno.ENOSPC:
                        raise
                    break
    return n


def test_a_full_disk_is_reported_the_bag_stays_readable_and_recording_resumes_losing_nothing(
    ros_env, tmp_path, small_tmpfs
):
    disk = small_tmpfs(192 * 1024 * 1024)  # about 70 s of data at x1
    fillers = [disk / "filler_0", disk / "filler_1"]
    with Listener() as L:
        diags, bag, rec, sim = _start(L, ros_env, tmp_path, held_mb=256.0, disk=disk)
        with rec, sim:

            def refuse() -> None:
                assert _fill(fillers[0]) > 0
                # the split that failed is removed again, its space free: taken too, so that
                # the bag stays as the status says while the test reads it
                _recorder(L, diags, lambda st: st[0] == ERROR, 30, "the recorder's ERROR")
                _fill(fillers[1])

            def give_back() -> None:
                # the recorder does not try while the file system says the held data cannot
                # fit (an attempt a split would fail each time): at most the one it may have
                # begun as the disk filled up, in 4 s
                with L.lock:
                    failures = int(_latest(diags, RECORDER_HARDWARE_ID)[3]["write_failures"])
                t_full = time.monotonic()
                st = _recorder(
                    L, diags, lambda st: time.monotonic() > t_full + 4.0, 30, "4 s of a full disk"
                )
                assert st[0] == ERROR and int(st[3]["free_bytes"]) < int(st[3]["bytes_held"])
                assert int(st[3]["write_failures"]) <= failures + 1, (failures, st[3])
                for f in fillers:
                    f.unlink()

            published = _refused_then_resumed(
                L, diags, bag, rec, refuse, give_back, "No space left on device"
            )
    _every_sample_once(bag, published)
    _no_write_path_traceback(rec.log())


def _seal_rig(*args: str, limit_bytes: int | None = None) -> subprocess.CompletedProcess:
    """``seal-rig ARGS`` to its end; with ``limit_bytes``, it and its nodes under a file-size
    limit (SIGXFSZ ignored: a write beyond it fails with EFBIG instead of killing the writer)."""

    def limited() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, UNLIMITED))

    return subprocess.run(
        [str(BIN / "seal-rig"), *args],
        capture_output=True,
        text=True,
        timeout=600,
        preexec_fn=None if limit_bytes is None else limited,
    )


def _assert_reported_incomplete(res: subprocess.CompletedProcess, out: Path) -> None:
    """``seal-rig run`` said the record is incomplete, exited 1, and its bag opens."""
    assert res.returncode == 1, res.stdout + res.stderr
    assert "the record is incomplete: the recorder exited with code 1" in res.stderr, res.stderr
    assert "INCOMPLETE" in res.stdout
    assert "Traceback" not in res.stderr, res.stderr
    read_bag(out / "bag")  # what it holds opens


def test_seal_rig_run_on_a_full_disk_reports_an_incomplete_record_and_exits_non_zero(
    small_tmpfs,
):
    disk = small_tmpfs(16 * 1024 * 1024)  # the bag of 10 s at x1 is about 24 MB
    out = disk / "run"
    res = _seal_rig("run", "set1_light_contact", "--duration", "10", "--out", str(out))
    _assert_reported_incomplete(res, out)
    assert "cannot write the bag: No space left on device" in res.stderr, res.stderr


def test_more_than_it_can_hold_is_dropped_counted_and_the_exit_code_says_so(ros_env, tmp_path):
    with Listener() as L:
        diags, bag, rec, sim = _start(L, ros_env, tmp_path, held_mb=3.0)
        with rec, sim:
            _recorder(
                L,
                diags,
                lambda st: _kept(st) > 1.0,
                120,
                "a bag with a second of data",
            )
            _limit(rec.proc.pid, LIMIT_BYTES)
            st = _recorder(
                L, diags, lambda st: int(st[3]["messages_lost"]) > 0, 60, "messages dropped"
            )
            assert st[0] == ERROR
            _limit(rec.proc.pid, UNLIMITED)
            st = _recorder(
                L,
                diags,
                lambda st: st[0] == WARN and st[3]["messages_held"] == "0",
                30,
                "the recorder writing again, the record incomplete",
            )
            _, _, message, values = st
            assert "the record is incomplete" in message and "could not be written" in message
            lost_from, lost_to = float(values["lost_data_from_s"]), float(values["lost_data_to_s"])
            assert 0.0 < lost_from < lost_to
            _recorder(
                L,
                diags,
                lambda st: _kept(st) > lost_to + 1.0,
                30,
                "data after the loss in the bag",
            )
            assert rec.stop() == 1  # data was lost: whoever ran it must know
    t = bag_times(bag)
    k = np.rint(t * FS)
    jumps = np.flatnonzero(np.diff(k) != 1)
    assert len(jumps) >= 1  # the lost data is missing, what came before and after is there
    gap_from, gap_to = t[jumps[0]], t[jumps[-1] + 1]
    assert gap_from <= lost_from + 0.02 and gap_to >= lost_to - 0.02, (gap_from, gap_to)
    assert t[-1] > lost_to
    _no_write_path_traceback(rec.log())


def test_seal_rig_run_reports_an_incomplete_record_and_exits_non_zero(tmp_path):
    out = tmp_path / "run"
    res = _seal_rig(
        "run", "set1_light_contact", "--duration", "3", "--out", str(out), limit_bytes=1_000_000
    )
    _assert_reported_incomplete(res, out)
    # why, in the recorder's own words (on /diagnostics while it runs, in its log at the end)
    log = (out / "logs" / "recorder.log").read_text()
    assert "cannot write the bag" in log and "File too large" in log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["record_incomplete"] and summary["exit_codes"]["recorder"] == 1
    assert summary["alarm_changes_missed"] == 0
    _no_write_path_traceback(log)


def test_a_scenario_run_fails_on_an_incomplete_record(tmp_path):
    out = tmp_path / "scen"
    res = _seal_rig(
        "scenario",
        "run",
        "no_contact_steady",
        "--no-report",
        "--out",
        str(out),
        limit_bytes=1_000_000,
    )
    assert res.returncode == 1, res.stdout + res.stderr
    result = json.loads((out / "no_contact_steady" / "result.json").read_text())
    assert not result["passed"]
    failed = [c for c in result["checks"] if not c["passed"]]
    assert [c["expectation"] for c in failed] == ["the record is complete"], failed
    assert "the recorder exited with code 1" in failed[0]["why"]
    log = (out / "no_contact_steady" / "logs" / "recorder.log").read_text()
    assert "File too large" in log
    _no_write_path_traceback(log)
