"""Benchmark of the live view (docs/viewing.md, "What it costs").

    .venv/bin/python bench/bench_view.py [--config set2_heavy_contact] [--seconds 30]
        [--skip-live]

1. In this process, on rig-like streams (20480 Hz, 10 ms blocks: tilt, film with three
   probes, contact, meters every 10th sample) for 10 s of data: the reduction alone
   (ViewReducer, the baseline), then the reduction and the sending to Rerun (a file sink: the
   same encoding and batching as a relay), taken every 1 s of data as the node does. CPU
   per second of data, in % of a core, and the ratio to the baseline.
2. Live: ``seal-rig run CONFIG --domain N`` (simulator, monitor, recorder at x1) and
   ``seal-rig view --domain N --no-browser`` as processes. Over the window after the view's
   first block: the view process's CPU (utime + stime from /proc) per wall second, the blocks
   it received against the rig's, the view frames it missed, and the simulator's
   "cannot keep up" warnings with the view on.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np

from seal_sim_pkg.core.rig import block_rows
from seal_sim_pkg.interface.contract import (
    CONTACT_CHANNELS,
    METER_CHANNELS,
    TILT_CHANNELS,
    film_channels,
)
from seal_sim_pkg.interface.view import ViewReducer

FS = 20480
SPEED = 2000.0


def proc_cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def streams(seconds: float):
    n = int(seconds * FS)
    t = np.arange(n) / FS
    th = SPEED * t
    rng = np.random.default_rng(0)
    tilt = block_rows(
        TILT_CHANNELS,
        t=t,
        shaft_angle=np.mod(th, 2 * math.pi),
        gamma_xi=1e-4 * np.cos(th),
        gamma_eta=1e-4 * np.sin(th),
        u_z=1e-7 * np.sin(t),
    )
    h = 1e-6 + 1e-7 * np.sin(th)
    film_ch = film_channels(3)
    film = block_rows(film_ch, t=t, h_min=h, probe_0=h + 1e-6, probe_1=h + 2e-6, probe_2=h + 3e-6)
    f_z = np.maximum(0.0, rng.normal(size=n))
    contact = block_rows(CONTACT_CHANNELS, t=t, f_z=f_z, m_xi=t, m_eta=t)
    meters = block_rows(METER_CHANNELS, t=t, **dict.fromkeys(METER_CHANNELS[1:], 1.0))
    for i in range(0, n, 205):
        s = slice(i, i + 205)
        yield (
            ("tilt", TILT_CHANNELS, tilt[s]),
            ("film", film_ch, film[s]),
            ("contact", CONTACT_CHANNELS, contact[s]),
            ("meters", METER_CHANNELS, meters[s][::10]),
        )


def in_process(seconds: float = 10.0) -> None:
    import rerun as rr

    from seal_sim_pkg.interface.recording import APPLICATION_ID, RerunSink

    blocks = list(streams(seconds))
    results = {}
    for send in (False, True):
        red = ViewReducer()
        red.add_seal({"surface_sigma_m": "7e-7"})
        sink = None
        if send:
            rec = rr.RecordingStream(APPLICATION_ID)
            rec.save(os.path.join(tempfile.mkdtemp(), "bench.rrd"))
            sink = RerunSink(rec)
        t0 = time.process_time()
        for k, group in enumerate(blocks):
            for stream, channels, rows in group:
                red.add_block(stream, channels, rows)
            if k % 100 == 99:
                batch = red.take()
                if sink is not None:
                    sink.send(batch)
        if sink is not None:
            sink.send(red.take(final=True))
            rec.flush()
        results[send] = time.process_time() - t0
    base, full = results[False], results[True]
    print(f"in process, {seconds:g} s of data ({len(blocks)} blocks of each stream):")
    print(f"  reduction alone (baseline):       {100 * base / seconds:5.1f} % of a core")
    print(
        f"  reduction and sending to Rerun:   {100 * full / seconds:5.1f} % of a core "
        f"({full / base:.1f} x the baseline)"
    )


def live(config: str, seconds: float) -> None:
    from seal_sim_pkg.ros.processes import claim_domain

    lock = claim_domain()
    domain = lock.domain_id
    lock.release()  # seal-rig run claims it again
    tmp = Path(tempfile.mkdtemp(prefix="bench_view_"))
    exe = str(Path(sys.executable).parent / "seal-rig")
    env = dict(os.environ, ROS_LOG_DIR=str(tmp / "ros_log"), HOME=str(tmp))
    run_log = open(tmp / "run.log", "wb")  # noqa: SIM115 (closed with the process)
    run = subprocess.Popen(
        [
            exe,
            "run",
            config,
            "--duration",
            str(seconds + 40),
            "--domain",
            str(domain),
            "--out",
            str(tmp / "run"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=run_log,
        env=env,
        start_new_session=True,
    )
    view = None
    try:
        deadline = time.monotonic() + 240
        while b"streaming after" not in (tmp / "run.log").read_bytes():
            if time.monotonic() > deadline or run.poll() is not None:
                raise RuntimeError("the rig did not stream: " + str(tmp / "run.log"))
            time.sleep(0.5)
        view_log = open(tmp / "view.log", "wb")  # noqa: SIM115 (closed with the process)
        view = subprocess.Popen(
            [
                exe,
                "view",
                "--domain",
                str(domain),
                "--no-browser",
                "--web-port",
                "0",
                "--grpc-port",
                "0",
            ],
            stdout=view_log,
            stderr=subprocess.STDOUT,
            env=env,
            start_new_session=True,
        )
        started = time.monotonic()
        time.sleep(8.0)  # start-up and discovery
        c0, w0 = proc_cpu_s(view.pid), time.monotonic()
        time.sleep(seconds)
        c1, w1 = proc_cpu_s(view.pid), time.monotonic()
        view.send_signal(signal.SIGINT)
        view.wait(30)
        lifetime = time.monotonic() - started
        log = (tmp / "view.log").read_text()
        final = [ln for ln in log.splitlines() if ln.startswith("seal-rig view: data time")]
        print(f"live, {config} at x1, {seconds:g} s measured (load {os.getloadavg()[0]:.1f}):")
        print(f"  view process CPU: {100 * (c1 - c0) / (w1 - w0):5.1f} % of a core")
        print("  " + (final[-1] if final else "(no final status)"))
        got = re.search(r"(\d+) blocks received", final[-1]) if final else None
        if got:
            pace = int(got.group(1)) / lifetime / 400.0  # four streams of 100 blocks/s at x1
            cpu = (c1 - c0) / (w1 - w0)
            print(
                f"  the rig's achieved pace x{pace:.2f} (blocks received / 400 a second): "
                f"at x1, at most {100 * cpu / pace:.1f} % of a core (the cost per block)"
            )
    finally:
        if view is not None and view.poll() is None:
            view.kill()
        run.send_signal(signal.SIGINT)
        try:
            run.wait(120)
        except subprocess.TimeoutExpired:
            os.killpg(run.pid, signal.SIGKILL)
    rig = (tmp / "run.log").read_text()
    print(f"  rig: {len(re.findall('cannot keep up', rig))} 'cannot keep up' lines in its log")
    sim_log = tmp / "run" / "logs" / "simulator.log"
    if sim_log.exists():
        lags = re.findall(r"achieved x([0-9.]+)", sim_log.read_text())
        print(
            f"  simulator: {len(lags)} lag warnings" + (f" (x{min(lags)} at worst)" if lags else "")
        )


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default="set2_heavy_contact")
    ap.add_argument("--seconds", type=float, default=30.0, help="wall seconds measured live")
    ap.add_argument("--skip-live", action="store_true")
    args = ap.parse_args()
    print(f"uptime: {os.getloadavg()}")
    in_process()
    if not args.skip_live:
        live(args.config, args.seconds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
