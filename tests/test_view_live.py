"""The live view against a real rig: ``seal-rig run`` streams, ``seal-rig view --domain`` serves
the viewer, a Rerun client takes what the relay serves (what a viewer receives), a real
Chromium on a virtual display draws it; the bag played into the viewer and the report's
recording.rrd hold the same entities.

The browser test skips (one line) where Chromium, Xvfb or ImageMagick's ``import`` are missing
and fails instead when CI=true (``make test`` installs them: ``make browser``).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from seal_sim_pkg.interface.recording import SERIES_COLORS, entities_of
from seal_sim_pkg.testing import BIN

pytestmark = [pytest.mark.ros, pytest.mark.slow]

RIG_SECONDS = 30.0
#: what every view of a heavy-contact run holds (the probes and all indicators among them)
EXPECTED = {
    "tilt/gamma_xi",
    "tilt/gamma_eta",
    "tilt/u_z",
    "film/h_min",
    "film/three_sigma",
    "film/four_sigma",
    "film/probe_0",
    "film/probe_1",
    "film/probe_2",
    "contact/f_z",
    "meters/shaft_speed",
    "meters/leakage",
    "meters/friction_torque",
    "meters/face_temperature",
    "orbit/path",
    "orbit/once_per_revolution",
    "spectrum/whirl",
    "alarm/overall",
    "alarm/log",
    "alarm/film_margin",
    "alarm/contact_force",
    "alarm/nonsync_fraction",
    "alarm/harmonic_count",
    "alarm/poincare_scatter",
    "alarm/torque_rise",
    "alarm/temperature_rate",
    "truth/contact",
}
BROWSER_TOOLS = ("chromium", "Xvfb", "import")
BROWSER_WAIT_S = 240.0


def _start(cmd: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen:
    return subprocess.Popen(
        cmd,
        stdout=open(log, "wb"),
        stderr=subprocess.STDOUT,
        env=env,
        start_new_session=True,  # its own process group: killed whole
    )


def _stop(proc: subprocess.Popen | None, sig: int = signal.SIGINT, timeout: float = 30.0) -> None:
    if proc is None or proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, sig)
        proc.wait(timeout)
    except (subprocess.TimeoutExpired, ProcessLookupError):
        pass
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def _wait_for(path: Path, pattern: str, timeout: float, proc: subprocess.Popen) -> re.Match:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        text = path.read_text(errors="replace") if path.exists() else ""
        m = re.search(pattern, text)
        if m:
            return m
        if proc.poll() is not None:
            raise AssertionError(f"{proc.args[:3]} exited ({proc.returncode}):\n{text[-3000:]}")
        time.sleep(0.2)
    raise AssertionError(f"timed out after {timeout:g} s waiting for {pattern!r} in {path}")


def _browser_missing() -> list[str]:
    return [t for t in BROWSER_TOOLS if shutil.which(t) is None]


def _pixels_like(png: Path, rgb: tuple[int, int, int], tol: int = 40) -> int:
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))[..., :3]
    img = (img * 255).astype(int) if img.dtype != np.uint8 else img.astype(int)
    return int((np.abs(img - np.array(rgb)).max(axis=-1) <= tol).sum())


def _not_blank(png: Path) -> bool:
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))[..., :3]
    return (
        float(img.std()) > 0.05
        and len(np.unique((img * 15).astype(int).reshape(-1, 3), axis=0)) > 8
    )


class LiveRun:
    """seal-rig run, the live view on its domain, a relay client, and (where it can) a browser."""

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.env = dict(os.environ, HOME=str(tmp / "home"), ROS_LOG_DIR=str(tmp / "ros_log"))
        (tmp / "home").mkdir()
        self.procs: list[subprocess.Popen] = []
        self.shots: list[Path] = []
        self.browser_skip: str | None = None
        self.browser_error: str | None = None


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("view_live")
    lr = LiveRun(tmp)
    exe = str(BIN / "seal-rig")
    run = view = client = xvfb = browser = None
    try:
        run = _start(
            [
                exe,
                "run",
                "set2_heavy_contact",
                "--duration",
                str(RIG_SECONDS),
                "--out",
                str(tmp / "run"),
            ],
            tmp / "run.log",
            lr.env,
        )
        domain = _wait_for(tmp / "run.log", r"ROS domain (\d+):", 300, run).group(1)
        _wait_for(tmp / "run.log", r"streaming after", 300, run)
        view = _start(
            [
                exe,
                "view",
                "--domain",
                domain,
                "--no-browser",
                "--web-port",
                "0",
                "--grpc-port",
                "0",
                "--save",
                str(tmp / "live.rrd"),
            ],
            tmp / "view.log",
            lr.env,
        )
        url = _wait_for(tmp / "view.log", r"open (http://\S+)", 120, view).group(1)
        relay = re.search(r"url=(\S+)", url).group(1).replace("%2B", "+").replace("%3A", ":")
        relay = relay.replace("%2F", "/")
        # what a viewer receives: a Rerun client on the relay, saving what it is served
        client = _start(
            [str(BIN / "rerun"), relay, "--save", str(tmp / "received.rrd"), "--port", "0"],
            tmp / "client.log",
            lr.env,
        )
        missing = _browser_missing()
        if missing:
            lr.browser_skip = "browser tools missing: " + ", ".join(missing) + " (make browser)"
        else:
            display = f":{100 + os.getpid() % 400}"
            xvfb = _start(
                ["Xvfb", display, "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                tmp / "xvfb.log",
                lr.env,
            )
            time.sleep(1.0)
            benv = dict(lr.env, DISPLAY=display)
            browser = _start(
                [
                    "chromium",
                    "--no-sandbox",
                    "--no-first-run",
                    "--test-type",
                    "--use-gl=angle",
                    "--use-angle=swiftshader",
                    "--enable-unsafe-swiftshader",
                    "--disable-background-networking",
                    "--disable-component-update",
                    "--disable-sync",
                    "--disable-quic",
                    "--window-position=0,0",
                    "--window-size=1600,1000",
                    f"--user-data-dir={tmp / 'chromium'}",
                    url,
                ],
                tmp / "chromium.log",
                benv,
            )
            # screenshots until the h_min trace is drawn (the software rasterizer takes 30 s
            # on a quiet machine, minutes on a loaded one), at most BROWSER_WAIT_S; the view
            # serves on after the run has ended
            end = time.monotonic() + BROWSER_WAIT_S
            k = 0
            while time.monotonic() < end:
                time.sleep(10.0)
                shot = tmp / f"shot_{k}.png"
                subprocess.run(
                    ["import", "-window", "root", str(shot)], env=benv, timeout=60, check=False
                )
                k += 1
                if shot.exists():
                    lr.shots.append(shot)
                    if _pixels_like(shot, SERIES_COLORS["film/h_min"]) > 50:
                        break
            # the screenshots are all the browser test reads: Chromium's software rasterizer
            # would take a core from the run's report and the replay below until the end
            _stop(browser, signal.SIGTERM)
            _stop(xvfb, signal.SIGTERM)
        _wait_for(tmp / "run.log", r"report: \S+", 600, run)
        run.wait(600)
        _stop(view)  # its final status line; live.rrd closed
        time.sleep(1.0)
        _stop(client)
        # the bag into a served viewer, as fast as it goes, saved as it is sent
        bag = _start(
            [
                exe,
                "view",
                "--bag",
                str(tmp / "run" / "bag"),
                "--rate",
                "0",
                "--no-browser",
                "--web-port",
                "0",
                "--grpc-port",
                "0",
                "--save",
                str(tmp / "bag.rrd"),
            ],
            tmp / "bag.log",
            lr.env,
        )
        _wait_for(tmp / "bag.log", r"played \d+ messages", 300, bag)
        _stop(bag)
        yield lr
    finally:
        for p in (browser, xvfb, client, view, run):
            _stop(p, signal.SIGTERM if p is browser or p is xvfb else signal.SIGINT)


def test_the_viewer_receives_the_rigs_streams_with_their_sample_times(live):
    got = entities_of(live.tmp / "received.rrd")
    assert set(got) >= EXPECTED, sorted(EXPECTED - set(got))
    view_log = (live.tmp / "view.log").read_text()
    final = re.search(
        r"data time ([0-9.]+) s, (\d+) blocks received, (\d+) view frames missed", view_log
    )
    assert final is not None, view_log[-2000:]
    t_view = float(final.group(1))
    lo, hi = got["film/h_min"]
    # the view started while the rig streamed and took it to the end of the run
    assert 0.0 <= lo < RIG_SECONDS - 5.0
    assert hi >= RIG_SECONDS - 0.5
    assert hi == pytest.approx(t_view, abs=0.3)
    for entity in ("tilt/gamma_xi", "contact/f_z", "orbit/path", "spectrum/whirl"):
        assert got[entity][0] >= lo - 0.5 and got[entity][1] == pytest.approx(hi, abs=1.0)
    assert int(final.group(2)) > 4 * 100 * (hi - lo) * 0.9  # four streams of 100 blocks/s


def test_a_browser_draws_the_live_view(live):
    if live.browser_skip:
        if os.environ.get("CI") == "true":
            pytest.fail(live.browser_skip)
        pytest.skip(live.browser_skip)
    assert live.shots, "no screenshot was taken"
    last = live.shots[-1]
    assert _not_blank(last), f"{last} is blank"
    # the h_min panel drew the h_min trace (its own colour) and its 3 sigma line
    assert _pixels_like(last, SERIES_COLORS["film/h_min"]) > 50, last
    assert _pixels_like(last, SERIES_COLORS["film/three_sigma"], tol=30) > 50, last


def test_the_bag_and_the_reports_recording_hold_the_live_views_entities(live):
    live_entities = set(entities_of(live.tmp / "live.rrd"))
    bag_entities = set(entities_of(live.tmp / "bag.rrd"))
    recording = live.tmp / "run" / "recording.rrd"
    summary = json.loads((live.tmp / "run" / "summary.json").read_text())
    assert summary["recording"] == str(recording)
    report_entities = entities_of(recording)
    assert live_entities >= EXPECTED
    assert bag_entities == live_entities
    assert set(report_entities) == live_entities
    # the recording covers the whole bag
    t_first, t_last = summary["data_time_span_s"]
    assert report_entities["film/h_min"][0] == pytest.approx(t_first, abs=1e-3)
    assert report_entities["film/h_min"][1] == pytest.approx(t_last, abs=1e-3)


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
