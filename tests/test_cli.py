"""The offline CLI writes summary, series and plots; bad input fails before running."""

import contextlib
import json
import signal
import subprocess
import sys
from pathlib import Path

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


@pytest.mark.slow  # runs with their figure worker processes
def test_figures_drawn_by_the_workers_equal_those_drawn_in_process(tmp_path):
    """`seal-rig simulate` draws in two forked workers: the very same PNG files, byte for byte."""
    from seal_sim_pkg.app.cli import FigureWorkers, simulate_to_dir
    from seal_sim_pkg.core.params import SealParameters, preset_path

    if not FigureWorkers.available(2):
        pytest.fail("this machine has fork and 2 CPUs: the workers must be available")
    p = SealParameters.from_file(preset_path("set2_heavy_contact"), {"tau_end": 30.0})
    here = simulate_to_dir(p, tmp_path / "here", progress=False, figure_workers=0)
    there = simulate_to_dir(p, tmp_path / "there", progress=False, figure_workers=2)
    names = [f.rsplit("/", 1)[-1] for f in here["plots"]]
    assert names == [f.rsplit("/", 1)[-1] for f in there["plots"]]
    assert names == [
        "h_min.png",
        "spectrum.png",
        "orbit.png",
        "contact_force.png",
        "meters.png",
        "pressure.png",
    ]
    for name in names:
        assert (tmp_path / "here" / name).read_bytes() == (tmp_path / "there" / name).read_bytes()
    here.pop("plots")
    there.pop("plots")
    for key in ("wall_time_s", "real_time_factor"):
        here.pop(key)
        there.pop(key)
    assert here == there


def test_an_error_in_a_figure_worker_is_raised_by_the_parent():
    from seal_sim_pkg.app.cli import FigureWorkers

    pool = FigureWorkers(1)
    pool.submit("no_such_figure", {}, "/nonexistent", "")
    with pytest.raises(KeyError, match="no_such_figure"):
        pool.files(timeout_s=60.0)


@pytest.mark.slow  # runs with their figure worker processes
def test_figure_workers_stop_on_terminate_with_the_command_lines_sigterm_handler():
    """The pool stops its workers with SIGTERM; the command line handles SIGTERM in Python. The
    workers must die on it however they wait (a worker that inherited the handler once waited for
    ever on the task queue's lock, and its parent with it)."""
    import signal
    import time

    from seal_sim_pkg.app import plots  # noqa: F401  (the workers' import, done once here)
    from seal_sim_pkg.app.cli import FigureWorkers, terminated

    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGTERM, terminated)
    try:
        t0 = time.monotonic()
        for _ in range(20):
            pool = FigureWorkers(2)
            pool.close()
        assert time.monotonic() - t0 < 60.0
        pool = FigureWorkers(2)
        pool.submit("h_min", {}, "/nonexistent", "")  # fails in the worker: KeyError
        with pytest.raises(KeyError):
            pool.files(timeout_s=60.0)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def test_a_dead_figure_worker_is_an_error_at_once_not_a_wait():
    import os
    import signal
    import time

    from seal_sim_pkg.app.cli import FigureWorkers

    pool = FigureWorkers(2)
    victim = pool._workers[0][0]
    os.kill(victim.pid, signal.SIGKILL)  # the OOM killer, say
    victim.join(10.0)
    pool.submit("h_min", {}, "/nonexistent", "")
    t0 = time.monotonic()
    with pytest.raises(ChildProcessError, match="before drawing h_min"):
        pool.files(timeout_s=60.0)
    assert time.monotonic() - t0 < 10.0


def test_a_worker_that_cannot_start_matplotlib_reports_why(monkeypatch):
    from seal_sim_pkg.app import plots
    from seal_sim_pkg.app.cli import FigureWorkers

    def broken() -> None:
        raise RuntimeError("no usable font")

    monkeypatch.setattr(plots, "warm_up", broken)  # the forked workers inherit it
    pool = FigureWorkers(2)
    pool.submit("h_min", {}, "/nonexistent", "")
    with pytest.raises(RuntimeError, match="no usable font"):
        pool.files(timeout_s=60.0)


def test_simulate_writes_the_series_even_when_the_figures_fail(tmp_path, monkeypatch):
    from seal_sim_pkg.app import figures
    from seal_sim_pkg.app.cli import simulate_to_dir
    from seal_sim_pkg.core.params import SealParameters, preset_path

    def broken(*args, **kwargs):
        raise ValueError("figure data failed")

    monkeypatch.setattr(figures, "figure_data", broken)
    monkeypatch.setattr("seal_sim_pkg.app.cli.figure_data", broken)
    monkeypatch.setattr("seal_sim_pkg.app.plots.figure_data", broken)
    p = SealParameters.from_file(preset_path("set1_light_contact"), {"tau_end": 6.0})
    for workers in (0, 2):
        out = tmp_path / f"w{workers}"
        with pytest.raises(ValueError, match="figure data failed"):
            simulate_to_dir(p, out, progress=False, figure_workers=workers)
        assert (out / "summary.json").is_file()
        assert np.load(out / "series.npz")["t"].size > 0


def _catches(pid: int, signum: int) -> bool:
    """Whether process ``pid`` has a handler for ``signum`` (Linux: SigCgt in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = int(next(ln.split()[1] for ln in status.splitlines() if ln.startswith("SigCgt")), 16)
    return bool(caught >> (signum - 1) & 1)


def test_simulate_stops_on_a_sigterm_to_its_process_group(tmp_path):
    """`timeout`, a CI runner or systemd signal the whole group: the workers and the run."""
    import os
    import signal
    import time

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "seal_sim_pkg.app.cli",
            "simulate",
            "set2_heavy_contact",
            "--tau-end",
            "60000",  # minutes of integration: the signal, not the run's end, must stop it
            "--out",
            str(tmp_path / "run"),
            "--quiet",
        ],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    # the run has taken SIGTERM (it does once its imports are done: a SIGTERM before that ends
    # the interpreter by the default action, which is what a loaded machine showed at 1 s),
    # and its two figure workers have started: the run integrates
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    deadline = time.monotonic() + 60.0
    while (
        time.monotonic() < deadline
        and proc.poll() is None
        and not (_catches(proc.pid, signal.SIGTERM) and len(children.read_text().split()) >= 2)
    ):
        time.sleep(0.05)
    time.sleep(0.5)
    assert proc.poll() is None, "the run ended before it was signalled"
    os.killpg(proc.pid, signal.SIGTERM)
    try:
        assert proc.wait(30) == 128 + signal.SIGTERM
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
    left = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True)
    assert left.stdout.split() == []


def test_figure_workers_end_when_the_run_is_killed_outright(tmp_path):
    """SIGKILL (the OOM killer) to the run alone: its figure workers do not linger."""
    import os
    import signal
    import time
    from pathlib import Path

    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "seal_sim_pkg.app.cli",
            "simulate",
            "set1_light_contact",
            "--tau-end",
            "60000",
            "--out",
            str(tmp_path / "run"),
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    children = Path(f"/proc/{proc.pid}/task/{proc.pid}/children")
    try:
        deadline = time.monotonic() + 60
        workers: list[int] = []
        while len(workers) < 2 and time.monotonic() < deadline:
            time.sleep(0.1)
            workers = [int(p) for p in children.read_text().split()]
        assert len(workers) == 2, workers
        proc.kill()
        proc.wait(10)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            alive = []
            for pid in workers:
                try:
                    os.kill(pid, 0)
                except ProcessLookupError:
                    continue
                with open(f"/proc/{pid}/stat") as f:  # a zombie (exited, not reaped) is gone
                    if not f.read().split(") ")[1].startswith("Z"):
                        alive.append(pid)
            if not alive:
                break
            time.sleep(0.1)
        assert not alive, f"figure workers {alive} outlived the killed run"
    finally:
        with contextlib.suppress(ProcessLookupError):
            proc.kill()
        for pid in workers:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


_SIGTERM_SCRIPT = """
import ctypes, os, signal, sys, time
from pathlib import Path
from seal_sim_pkg.app import cli

signal.signal(signal.SIGTERM, cli.terminated)
sys.unraisablehook = cli._unraisable
out = Path(sys.argv[1])


@ctypes.CFUNCTYPE(None)
def called_from_c():  # numba's compiler calls llvmlite's object cache so
    os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(1)  # the handler runs here: its SystemExit is "ignored" by ctypes


try:
    if sys.argv[2] == "in_a_callback_from_c":
        called_from_c()
    else:
        os.kill(os.getpid(), signal.SIGTERM)
    time.sleep(30)  # (the SIGTERM ends this)
    (out / "slept").write_text("the SIGTERM was lost")
finally:  # the nodes stopped in order: a Ctrl-C and a SIGTERM on top change nothing
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGINT):
        os.kill(os.getpid(), sig)
        time.sleep(0.05)
    (out / "stopped").write_text("to the end")
"""


@pytest.mark.parametrize("where", ["in_python", "in_a_callback_from_c"])
def test_a_sigterm_ends_the_command_and_stop_signals_after_it_are_the_same_request(tmp_path, where):
    """The command line's SIGTERM handler: exit 128 + 15 once the finally blocks have run to
    their end, whatever Ctrl-C or SIGTERM arrives meanwhile (a Ctrl-C there once ended
    `seal-rig run` with 130 and another message); a SIGTERM handled inside a callback from C,
    where its SystemExit is swallowed, still ends the command (`simulate` ran on and failed on
    its killed figure workers)."""
    r = subprocess.run(
        [sys.executable, "-c", _SIGTERM_SCRIPT, str(tmp_path), where],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 128 + signal.SIGTERM, r.stderr
    assert "Traceback" not in r.stderr and "KeyboardInterrupt" not in r.stderr, r.stderr
    assert (tmp_path / "stopped").read_text() == "to the end"
    assert not (tmp_path / "slept").exists()


_EXIT_SCRIPT = """
import atexit, sys, tempfile, threading, time
from pathlib import Path
from seal_sim_pkg.app.cli import _exit_without_teardown

out = Path(sys.argv[1])
atexit.register(lambda: (out / "atexit").write_text("ran"))
tmp = tempfile.TemporaryDirectory(dir=out)  # removed by a weakref finalizer at exit
(out / "tmp_name").write_text(tmp.name)
if sys.argv[2] == "thread":  # a thread that is no daemon: the interpreter's exit waits for it
    threading.Thread(target=lambda: (time.sleep(0.3), (out / "thread").write_text("done"))).start()
if sys.argv[2] == "signal":  # a SIGTERM on the way out (its default action would be to die)
    import os, signal
    atexit.register(lambda: (os.kill(os.getpid(), signal.SIGTERM), time.sleep(0.2)))
sys.stdout.write("no newline at the end")  # a pipe: held in the buffer until flushed
_exit_without_teardown(7)
"""


@pytest.mark.parametrize("thread", ["none", "thread", "signal"])
def test_the_exit_without_teardown_runs_the_exit_functions_and_flushes(tmp_path, thread):
    """`seal-rig simulate|analyze|run` end by os._exit: what is registered for the exit still runs.

    The exit functions (atexit, weakref finalizers such as a temporary folder's removal) run,
    the buffered output reaches the pipe, the code is the command's; a thread that is no daemon
    is waited for (the interpreter's own exit then); a stop signal on the way out changes
    nothing.
    """
    r = subprocess.run(
        [sys.executable, "-c", _EXIT_SCRIPT, str(tmp_path), thread],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 7, r.stderr
    assert r.stdout == "no newline at the end"
    assert (tmp_path / "atexit").read_text() == "ran"
    assert not Path((tmp_path / "tmp_name").read_text()).exists()
    assert (tmp_path / "thread").exists() == (thread == "thread")
