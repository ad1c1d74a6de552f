"""The simulator node in its own process, observed by a real rclpy subscriber."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger

from seal_sim_pkg.ros.qos import block_qos
from seal_sim_pkg.testing import BIN, Listener, NodeProcess, block_rows, stacked

from conftest import REPO, wait_until

pytestmark = [pytest.mark.ros, pytest.mark.slow]

CONFIG = REPO / "config"

SET1 = CONFIG / "set1_light_contact.yaml"
FS = 20480.0


def _subscribe_streams(L: Listener) -> dict[str, list]:
    return {
        "tilt": L.subscribe(Float64MultiArray, "seal/tilt", block_qos(), block_rows),
        "film": L.subscribe(Float64MultiArray, "seal/film_thickness", block_qos(), block_rows),
        "contact": L.subscribe(Float64MultiArray, "seal/contact_force", block_qos(), block_rows),
    }


def _assert_gapless(t: np.ndarray, fs: float = FS, start: float | None = 0.0) -> None:
    """Uniform spacing 1/fs, no missing or repeated sample."""
    assert t.size > 1
    k = np.rint(t * fs)
    if start is not None:
        assert k[0] == round(start * fs), f"first sample at t = {t[0]}"
    np.testing.assert_array_equal(np.diff(k), 1.0)
    np.testing.assert_allclose(t, k / fs, rtol=0, atol=1e-9)


def _diag_values(msg: DiagnosticArray) -> tuple[int, str, dict[str, str]]:
    st = next(s for s in msg.status if s.hardware_id == "seal_rig_simulator")
    level = st.level if isinstance(st.level, int) else st.level[0]
    return level, st.message, {kv.key: kv.value for kv in st.values}


def _wait_until_stopped(L: Listener, boxes, diags, state) -> int:
    """Wait until the node reports ``state`` with the same block count in two diagnostics (1 s
    apart) and every one of those blocks has arrived here; returns the block count."""

    def stopped() -> bool:
        reports = [int(v[2]["blocks_published"]) for _, v in diags if state(v)]
        return len(reports) >= 2 and reports[-1] == reports[-2] == len(boxes["tilt"])

    L.wait_for(stopped, timeout=20, what="a stopped stream, every block received")
    with L.lock:
        return len(boxes["tilt"])


@pytest.mark.timing  # paced to wall time within 2 %
def test_stream_is_complete_paced_to_wall_time_and_equal_to_offline(ros_env, tmp_path):
    # the offline run of the same config, through the CLI
    subprocess.run(
        [
            str(BIN / "seal-rig"),
            "simulate",
            str(SET1),
            "--tau-end",
            "11000",
            "--out",
            str(tmp_path / "offline"),
            "--quiet",
        ],
        check=True,
        env=ros_env,
        timeout=600,
        capture_output=True,
    )
    ref = np.load(tmp_path / "offline" / "series.npz")
    n_blocks = 1050  # 10.5 s of 10 ms blocks
    with Listener() as L:
        boxes = _subscribe_streams(L)
        args = ["--params-file", str(SET1), "-p", "wait_for_subscribers:=1"]
        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log") as sim:
            L.wait_for(
                lambda: all(len(b) >= n_blocks for b in boxes.values()),
                timeout=90,
                what="10.5 s of blocks",
            )
            assert sim.alive()
        with L.lock:
            data = {k: stacked(b[:n_blocks]) for k, b in boxes.items()}
            arrivals = np.array([w for w, _ in boxes["tilt"][:n_blocks]])
            block_end_t = np.array([a[-1, 0] for _, a in boxes["tilt"][:n_blocks]])

    tilt, film, contact = data["tilt"], data["film"], data["contact"]
    for arr in (tilt, film, contact):
        _assert_gapless(arr[:, 0])
        assert arr[-1, 0] >= 10.4
    n = min(len(tilt), len(film), len(contact))
    np.testing.assert_array_equal(tilt[:n, 0], film[:n, 0])
    np.testing.assert_array_equal(tilt[:n, 0], contact[:n, 0])

    # paced to wall time: simulated time advances with wall time within 2 %
    slope = np.polyfit(arrivals - arrivals[0], block_end_t, 1)[0]
    assert abs(slope - 1.0) < 0.02, slope
    span = (block_end_t[-1] - block_end_t[0]) / (arrivals[-1] - arrivals[0])
    assert abs(span - 1.0) < 0.02, span

    # the same samples as the offline run
    def same(live, offline):
        scale = max(np.max(np.abs(offline)), 1e-300)
        np.testing.assert_allclose(live, offline, rtol=1e-9, atol=1e-12 * scale)

    same(tilt[:, 0], ref["t"][: len(tilt)])
    same(tilt[:, 1], np.mod(ref["shaft_angle"][: len(tilt)], 2 * math.pi))
    same(tilt[:, 2], ref["gamma_xi"][: len(tilt)])
    same(tilt[:, 3], ref["gamma_eta"][: len(tilt)])
    same(tilt[:, 4], ref["u_z"][: len(tilt)])
    same(film[:, 1], ref["h_min"][: len(film)])
    same(film[:, 2:], ref["probes"][: len(film)])
    same(contact[:, 1], ref["contact_f_z"][: len(contact)])
    same(contact[:, 2], ref["contact_m_xi"][: len(contact)])
    same(contact[:, 3], ref["contact_m_eta"][: len(contact)])
    assert contact[:, 1].max() > 0.1  # set 1 does touch: the comparison covers contact


@pytest.mark.timing  # flat out faster than wall time
def test_clock_mode_runs_faster_than_wall_time_without_gaps(ros_env, tmp_path):
    with Listener(use_sim_time=True) as L:
        boxes = _subscribe_streams(L)
        clocks = L.subscribe(Clock, "/clock", 100, lambda m: m.clock.sec + 1e-9 * m.clock.nanosec)
        # every test that checks the stream from t = 0 lets the node wait for its subscriber:
        # flat out, the first seconds of rig time are published before discovery would match it.
        # Reference fidelity (about 2.5x real time on a free core, 1.4x with the other core
        # busy): flat out at live (9x, 3600 messages/s on four topics) a Python listener on a
        # loaded machine falls more than the 1000-block queue behind and loses blocks, which is
        # the subscriber's limit, not the node's
        args = [
            "--params-file",
            str(SET1),
            "-p",
            "real_time_factor:=0.0",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "fidelity:=reference",
        ]
        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log"):
            L.wait_for(lambda: len(boxes["tilt"]) > 5, timeout=60, what="first blocks")

            def sim_now() -> float:
                return L.node.get_clock().now().nanoseconds * 1e-9

            w0, c0 = time.monotonic(), sim_now()
            # 6 s of simulated time (faster than wall time: under 6 s of wall time)
            L.wait_for(lambda: sim_now() >= c0 + 6.0, timeout=60, what="6 s of /clock")
            w1, c1 = time.monotonic(), sim_now()
        with L.lock:
            tilt = stacked(boxes["tilt"])
            film = stacked(boxes["film"])
            clock_values = np.array([c for _, c in clocks])
            block_last = {round(a[-1, 0] * FS) for _, a in boxes["tilt"]}
    assert c0 > 0.0, "use_sim_time clock did not follow /clock"
    assert (c1 - c0) / (w1 - w0) > 1.0, (c1 - c0) / (w1 - w0)
    _assert_gapless(tilt[:, 0])
    _assert_gapless(film[:, 0])
    assert np.all(np.diff(clock_values) > 0)
    # /clock is published after each block, at the block's end time T (the block holds the
    # samples with t < T), so every clock value closes a block and no sample is ahead of the
    # clock by more than the blocks still in flight when the node stopped (topics are not
    # ordered with each other)
    assert {math.ceil(c * FS - 1e-6) - 1 for c in clock_values} <= block_last
    assert tilt[-1, 0] < clock_values[-1] + 0.02 + 1e-9


@pytest.mark.timing  # x2 without a lag WARN
def test_runtime_control_ramps_and_rejects_bad_changes_while_streaming(ros_env, tmp_path):
    with Listener() as L:
        boxes = _subscribe_streams(L)
        diags = L.subscribe(DiagnosticArray, "/diagnostics", 50, _diag_values)
        # x2, not flat out: over the tens of seconds of rig time of this test a flat-out stream
        # would outrun the test's own Python subscriber (see the /clock test), and at x4 a
        # machine loaded by other jobs can leave the node behind its pace (a lag WARN)
        args = [
            "--params-file",
            str(SET1),
            "-p",
            "real_time_factor:=2.0",
            "-p",
            "speed_ramp_rate:=4000.0",
            "-p",
            "wait_for_subscribers:=1",
        ]

        def speed_now() -> float:
            a = boxes["tilt"][-1][1]
            return float(np.median(np.diff(np.unwrap(a[:, 1]))) * FS)

        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log") as sim:
            L.wait_for(lambda: len(boxes["tilt"]) > 10, timeout=60, what="stream")
            # shut down to standstill, start up to 1000 rad/s, and back to 0
            for target in (0.0, 1000.0, 0.0):
                res = L.set_parameters("simulator", shaft_speed=target)
                assert res[0].successful, res[0].reason
                L.wait_for(
                    lambda target=target: abs(speed_now() - target) < 1.0,
                    timeout=60,
                    what=f"shaft speed {target}",
                )
            # bad changes are refused with a reason naming the parameter; the stream goes on
            for name, value, word in (
                ("rotor_runout", 0.05, "rotor_runout"),
                ("shaft_speed", -5.0, "shaft_speed"),
                ("real_time_factor", -1.0, "real_time_factor"),
                ("clearance", 1.0e-6, "clearance"),  # read-only at run time
            ):
                res = L.set_parameters("simulator", **{name: value})
                assert not res[0].successful and word in res[0].reason, (name, res[0].reason)
            res = L.set_parameters(
                "simulator", static_misalignment=0.019
            )  # combined tilt limit 0.02 rad
            assert not res[0].successful and "static_misalignment" in res[0].reason
            count = len(boxes["tilt"])
            L.wait_for(
                lambda: len(boxes["tilt"]) > count + 20, timeout=30, what="stream after rejections"
            )
            L.wait_for(lambda: len(diags) > 0, timeout=10, what="diagnostics")
            assert sim.alive()
        with L.lock:
            tilt = stacked(boxes["tilt"])
            levels = [lvl for _, (lvl, _, _) in diags]
            last = diags[-1][1][2]
    _assert_gapless(tilt[:, 0])
    assert levels and all(lvl == 0 for lvl in levels)  # OK throughout: no failure, no lag
    assert last["solver_status"] == "ok"
    speed = np.diff(np.unwrap(tilt[:, 1])) * FS
    assert (
        speed.max() > 990.0 and speed.min() < 1.0
    )  # went through standstill and back to 1000 rad/s


def test_pause_reset_and_solver_failure(ros_env, tmp_path):
    with Listener() as L:
        boxes = _subscribe_streams(L)
        diags = L.subscribe(DiagnosticArray, "/diagnostics", 50, _diag_values)
        args = ["--params-file", str(SET1), "-p", "wait_for_subscribers:=1"]
        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log") as sim:
            L.wait_for(lambda: len(boxes["tilt"]) > 20, timeout=60, what="stream")
            # pause: nothing arrives; resume: the stream continues without a gap
            assert L.call(SetBool, "seal/pause", SetBool.Request(data=True)).success
            n_paused = _wait_until_stopped(L, boxes, diags, lambda v: v[2]["paused"] == "true")
            assert L.call(SetBool, "seal/pause", SetBool.Request(data=False)).success
            L.wait_for(
                lambda: len(boxes["tilt"]) > n_paused + 20, timeout=20, what="stream after resume"
            )
            # reset: restarts from the initial state, node time keeps running
            res = L.call(Trigger, "seal/reset", Trigger.Request())
            assert res.success and "initial state" in res.message
            n_reset = len(boxes["tilt"])
            L.wait_for(
                lambda: len(boxes["tilt"]) > n_reset + 20, timeout=20, what="stream after reset"
            )
            # injected solver failure: ERROR with the reason, stream stops, node stays up
            assert L.call(Trigger, "seal/inject_fault", Trigger.Request()).success
            n_failed = _wait_until_stopped(L, boxes, diags, lambda v: v[0] == 2)
            assert sim.alive()
            assert L.call(Trigger, "seal/reset", Trigger.Request()).success
            L.wait_for(
                lambda: len(boxes["tilt"]) > n_failed + 20,
                timeout=20,
                what="stream after reset from failure",
            )
            L.wait_for(lambda: diags[-1][1][0] == 0, timeout=10, what="OK diagnostics after reset")
        with L.lock:
            tilt = stacked(boxes["tilt"])
            error = next(v for _, v in diags if v[0] == 2)
    _assert_gapless(tilt[:, 0])  # pause, reset and failure never leave a hole in t
    # each reset restarts at the paper's initial condition gamma_xi = gamma_r, at a block boundary
    restarts = np.flatnonzero(tilt[:, 2] == 2.0e-3)
    assert restarts.size >= 3  # start, reset, reset after failure
    assert (
        "failed" in error[1]
        and error[2]["solver_status"].startswith("failed: ")
        and " at t = " in error[1]
    )


def test_a_pace_the_core_cannot_keep_is_reported_and_no_sample_is_skipped(ros_env, tmp_path):
    # set 2 at reference fidelity cannot run 50 x real time here: the node must say so
    with Listener() as L:
        boxes = _subscribe_streams(L)
        diags = L.subscribe(DiagnosticArray, "/diagnostics", 50, _diag_values)
        args = [
            "--params-file",
            str(CONFIG / "set2_heavy_contact.yaml"),
            "-p",
            "fidelity:=reference",
            "-p",
            "real_time_factor:=50.0",
            "-p",
            "wait_for_subscribers:=1",
        ]
        with NodeProcess("simulator", args, ros_env, tmp_path / "sim.log") as sim:
            L.wait_for(
                lambda: any(v[0] == 1 for _, v in diags), timeout=60, what="WARN diagnostics"
            )
            count = len(boxes["tilt"])
            L.wait_for(lambda: len(boxes["tilt"]) > count + 50, timeout=30, what="more blocks")
        with L.lock:
            tilt = stacked(boxes["tilt"])
            warn = [v for _, v in diags if v[0] == 1][-1]
        assert "cannot keep up" in sim.log()
    assert "cannot keep up" in warn[1]
    achieved = float(warn[2]["achieved_real_time_factor"])
    assert 0.2 < achieved < 50.0 and warn[2]["requested_real_time_factor"] == "50"
    _assert_gapless(tilt[:, 0])


@pytest.mark.parametrize(
    "override, words",
    [
        ("clearance:=-1.0", ("clearance", "-1.0")),
        ("surface_sigma:=0.0", ("surface_sigma", "0.0")),
        ("rotor_runout:=0.019", ("rotor_runout", "0.019", "0.02")),
        ("fidelity:=fast", ("fidelity", "fast", "live")),
        ("probe_radius:=5.0", ("probe_radius", "5.0")),
        ("block_duration:=0.0", ("block_duration", "0.0")),
    ],
)
def test_bad_startup_parameters_stop_the_node_with_a_clear_message(
    ros_env, tmp_path, override, words
):
    proc = subprocess.run(
        [str(BIN / "simulator"), "--ros-args", "--params-file", str(SET1), "-p", override],
        env=ros_env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stdout + proc.stderr
    for w in words:
        assert w in proc.stderr, (w, proc.stderr)


def test_colcon_build_installs_a_runnable_simulator(ros_env, tmp_path):
    src = tmp_path / "ws" / "src" / "seal_rig"
    files = subprocess.run(
        ["git", "ls-files", "-co", "--exclude-standard"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    for rel in files.stdout.split():
        if (REPO / rel).is_file():
            (src / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / rel, src / rel)
    ws = tmp_path / "ws"
    subprocess.run(
        [str(BIN / "colcon"), "build", "--base-paths", "src"],
        cwd=ws,
        check=True,
        env=ros_env,
        capture_output=True,
        timeout=600,
    )
    prefix = ws / "install" / "seal_rig"
    exe = prefix / "lib" / "seal_rig" / "simulator"
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert (prefix / "share" / "ament_index" / "resource_index" / "packages" / "seal_rig").is_file()
    installed_cfg = prefix / "share" / "seal_rig" / "config" / "set1_light_contact.yaml"
    assert installed_cfg.is_file()
    # what `source install/setup.bash` would set
    env = dict(ros_env)
    sites = list(
        prefix.glob("lib/python3*/site-packages")
    )  # whatever the interpreter (Jazzy runs 3.12)
    assert len(sites) == 1, sites
    site = sites[0]
    env["PYTHONPATH"] = f"{site}:{env.get('PYTHONPATH', '')}"
    env["AMENT_PREFIX_PATH"] = f"{prefix}:{env.get('AMENT_PREFIX_PATH', '')}"
    where = subprocess.run(
        [
            str(BIN / "python"),
            "-c",
            "import seal_sim_pkg; print(seal_sim_pkg.__file__); print(seal_sim_pkg.config_dir())",
        ],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=tmp_path,
    )
    assert str(ws / "install") in where.stdout.splitlines()[0], where.stdout
    with Listener() as L:
        tilt = L.subscribe(Float64MultiArray, "seal/tilt", block_qos(), block_rows)
        proc = subprocess.Popen(
            [str(exe), "--ros-args", "--params-file", str(installed_cfg)],
            env=env,
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
        )
        try:
            L.wait_for(
                lambda: len(tilt) >= 5,
                timeout=60,
                what="blocks from the colcon-installed simulator",
            )
        finally:
            proc.send_signal(2)
            try:
                out, _ = proc.communicate(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, _ = proc.communicate()
    assert proc.returncode == 0, out.decode(errors="replace")


def test_seal_rig_run_streams_for_the_requested_rig_time(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run(
        [str(BIN / "seal-rig"), "run", "set1_light_contact", "--duration", "2", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rig_time_s"] >= 2.0 and summary["exit_codes"] == {
        "recorder": 0,
        "monitor": 0,
        "simulator": 0,
    }
    assert "WARN" in [
        e["level"] for e in summary["alarm_events"]
    ]  # light contact: alert from the monitor
    assert 0.3 < summary["h_min_over_C0_min"] < 0.7 and summary["contact_force_max_N"] > 0.1
    assert (out / "logs" / "simulator.log").is_file()
    # bad input is refused before any process starts
    bad = subprocess.run(
        [
            str(BIN / "seal-rig"),
            "run",
            "set1_light_contact",
            "--set",
            "clearance=-1",
            "--out",
            str(tmp_path / "bad"),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        bad.returncode == 2
        and "clearance" in bad.stderr
        and not (tmp_path / "bad" / "logs").exists()
    )


def test_the_subscriber_example_in_interfaces_md_runs(ros_env, tmp_path):
    import re

    doc = (REPO / "docs" / "interfaces.md").read_text()
    code = re.search(r"### Subscriber example\s+```python\n(.*?)```", doc, re.S).group(1)
    script = tmp_path / "film_watcher.py"
    script.write_text(code)
    out_path = tmp_path / "film_watcher.log"

    def lines(text: str) -> list[str]:
        return [ln for ln in text.splitlines() if ln.startswith("[INFO]") and "h_min =" in ln]

    with (
        NodeProcess("simulator", ["--params-file", str(SET1)], ros_env, tmp_path / "sim.log"),
        open(out_path, "w") as out_file,
    ):
        proc = subprocess.Popen(
            [str(BIN / "python"), str(script)],
            env=ros_env,
            stdout=out_file,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        try:  # until it has logged more than 20 blocks, then a Ctrl-C as a user would stop it
            wait_until(
                lambda: len(lines(out_path.read_text())) > 20 or proc.poll() is not None,
                120,
                "the example's lines",
            )
        finally:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    out = out_path.read_text()
    logged = lines(out)
    assert len(logged) > 20, out[-2000:]
    assert "Traceback" not in out, out[-2000:]
    assert re.search(r"t = \d+\.\d{3} s, h_min = \d+\.\d{3} um", logged[-1])
