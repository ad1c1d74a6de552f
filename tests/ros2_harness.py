"""The real ROS 2 command line driven from tests: a colcon install, shells, jobs, signals.

Used by tests/test_ros2_cli.py. The tools are the ``ros2``, ``launch_test`` and ``colcon``
executables next to the interpreter (``.ci/run`` installs them into the project's environment)
or on PATH (a ROS 2 install, sourced). Without them the tests skip with one line saying so;
with ``CI=true`` they fail instead.

* :func:`colcon_install` builds this tree with colcon into a folder (``ros2 run`` needs the
  ament index an install has) and returns the environment ``source install/setup.bash`` gives;
* :class:`Shell` runs commands as a user types them (bash, ``cwd`` a folder where ``config/`` is
  the package's), on the test's private ROS domain; the discovery verbs get ``--no-daemon``,
  and ``ros2 daemon stop`` runs at the end all the same;
* :class:`Job` is a long-running command (``ros2 run``, ``ros2 launch``) in its own process
  group, as a terminal runs it: :meth:`Job.ctrl_c` is a terminal's Ctrl-C;
* :func:`reaped` makes this process adopt orphaned descendants (``PR_SET_CHILD_SUBREAPER``)
  while a block runs, so the exit codes of nodes whose launcher died can still be read.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import REPO

BIN = Path(sys.executable).parent
IN_CI = os.environ.get("CI") == "true"
#: verbs of ros2 that take --no-daemon
NO_DAEMON_VERBS = {
    ("node", "list"),
    ("node", "info"),
    ("topic", "list"),
    ("topic", "echo"),
    ("topic", "info"),
    ("service", "list"),
    ("param", "get"),
    ("param", "set"),
    ("param", "dump"),
    ("param", "list"),
    ("param", "describe"),
}


def tool(name: str) -> str | None:
    """The executable ``name`` next to this interpreter or on PATH (None: not installed)."""
    found = BIN / name
    if found.is_file() and os.access(found, os.X_OK):
        return str(found)
    return shutil.which(name)


def require_tools(*names: str) -> None:
    """Skip (fail with ``CI=true``) unless every executable in ``names`` is installed."""
    missing = [n for n in names if tool(n) is None]
    if not missing:
        return
    reason = (
        f"the ROS 2 command line is not installed ({', '.join(missing)} not found; .ci/run "
        "installs it, a ROS 2 install has it once sourced)"
    )
    if IN_CI:
        pytest.fail(f"{reason}; CI=true: a CI run must not skip it")
    pytest.skip(reason)


@dataclass
class Install:
    """A colcon install of this tree: its prefix, the sourced environment, the build time."""

    root: Path
    env: dict[str, str]
    build_s: float

    @property
    def share(self) -> Path:
        return self.root / "install" / "seal_rig" / "share" / "seal_rig"

    @property
    def site_packages(self) -> Path:
        (found,) = (self.root / "install" / "seal_rig" / "lib").glob("python3*/site-packages")
        return found


def sourced_env(setup_bash: Path, base: dict[str, str]) -> dict[str, str]:
    """The environment after ``source setup_bash`` in bash."""
    out = subprocess.run(
        ["bash", "-c", f"source {shlex.quote(str(setup_bash))} && env -0"],
        env=base,
        capture_output=True,
        check=True,
        timeout=60,
    ).stdout
    env = {}
    for item in out.split(b"\0"):
        if b"=" in item:
            k, v = item.split(b"=", 1)
            env[k.decode()] = v.decode()
    return env


def tools_env() -> dict[str, str]:
    """This environment with the interpreter's folder (the tools, the venv) first on PATH.

    With ROS 2 from the PyPI wheels the ROS packages' ament index is the environment's own
    (``<venv>/share/ament_index``): it joins ``AMENT_PREFIX_PATH``, as sourcing
    ``/opt/ros/jazzy/setup.bash`` does on a ROS install (``ros2 launch`` of an XML file, and
    ``ros2 interface``, look packages up there).
    """
    env = dict(os.environ)
    env["PATH"] = os.pathsep.join([str(BIN), env.get("PATH", "")])
    prefixes = [p for p in env.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if (Path(sys.prefix) / "share" / "ament_index").is_dir() and sys.prefix not in prefixes:
        env["AMENT_PREFIX_PATH"] = os.pathsep.join([*prefixes, sys.prefix])
    return env


def colcon_install(root: Path, extra_env: dict[str, str] | None = None) -> Install:
    """``colcon build`` of this tree into ``root`` (build/, install/, log/ there)."""
    root.mkdir(parents=True, exist_ok=True)
    env = {**tools_env(), **(extra_env or {})}
    cmd = [
        tool("colcon") or "colcon",
        "build",
        "--base-paths",
        str(REPO),
        "--build-base",
        str(root / "build"),
        "--install-base",
        str(root / "install"),
    ]
    t0 = time.monotonic()
    with open(root / "colcon_build.log", "w") as log:
        res = subprocess.run(
            cmd, cwd=root, env=env, stdout=log, stderr=subprocess.STDOUT, timeout=1500
        )
    build_s = time.monotonic() - t0
    assert res.returncode == 0, (root / "colcon_build.log").read_text()[-4000:]
    return Install(root, sourced_env(root / "install" / "setup.bash", env), build_s)


def _no_daemon(cmd: str) -> str:
    """``cmd`` with ``--no-daemon`` after each ros2 verb that has it."""
    words = shlex.split(cmd)
    out: list[str] = []
    i = 0
    while i < len(words):
        out.append(words[i])
        if words[i] == "ros2" and tuple(words[i + 1 : i + 3]) in NO_DAEMON_VERBS:
            out += [words[i + 1], words[i + 2], "--no-daemon"]
            i += 3
            continue
        i += 1
    return shlex.join(out).replace("'>'", ">")


@dataclass
class Job:
    """A long-running command in its own process group (as a terminal's foreground job)."""

    cmd: str
    proc: subprocess.Popen
    log_path: Path
    started: float = field(default_factory=time.monotonic)

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def wait_for(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.log():
            ended = self.proc.poll() is not None
            if ended or time.monotonic() > deadline:
                why = (
                    f"ended ({self.proc.returncode})" if ended else f"no {text!r} in {timeout:g} s"
                )
                raise AssertionError(f"{self.cmd}: {why}:\n{self.log()[-4000:]}")
            time.sleep(0.1)

    def signal_group(self, sig: int) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, sig)

    def ctrl_c(self) -> None:
        """A terminal's Ctrl-C: SIGINT to the whole foreground process group."""
        self.signal_group(signal.SIGINT)

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.signal_group(signal.SIGKILL)
            self.proc.wait(10)
            tail = self.log()[-4000:]
            raise AssertionError(f"{self.cmd} did not end within {timeout:g} s:\n{tail}") from None

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.signal_group(signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(10)


class Shell:
    """Commands as a user types them, on one test's private ROS domain, in ``cwd``."""

    def __init__(self, install: Install, ros_env: dict[str, str], cwd: Path) -> None:
        self.env = dict(install.env)
        for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "FASTDDS_BUILTIN_TRANSPORTS"):
            self.env[k] = ros_env[k]
        self.env["ROS_LOG_DIR"] = str(cwd / "ros_log")
        self.env["PYTHONUNBUFFERED"] = "1"
        self.cwd = cwd
        (cwd / "config").symlink_to(REPO / "config")
        self.jobs: list[Job] = []

    def run(
        self,
        cmd: str,
        timeout: float = 60.0,
        until: Callable[[subprocess.CompletedProcess], bool] | None = None,
        patience: float = 45.0,
    ) -> subprocess.CompletedProcess:
        """Run ``cmd`` (bash) until ``until`` holds of its result (default: exit code 0).

        Discovery is slower than a command's own wait on a loaded machine: a result that
        does not hold is retried for ``patience`` s, then returned as it is.
        """
        until = until or (lambda r: r.returncode == 0)
        t0 = time.monotonic()
        deadline = t0 + patience
        attempts = 0
        while True:
            attempts += 1
            res = subprocess.run(
                ["bash", "-c", _no_daemon(cmd)],
                cwd=self.cwd,
                env=self.env,
                capture_output=True,
                text=True,
                timeout=timeout,
            )
            if until(res) or time.monotonic() > deadline:
                with open(self.cwd / "commands.log", "a") as log:
                    log.write(f"{time.monotonic() - t0:6.1f} s {attempts} x {cmd}\n")
                return res
            time.sleep(0.5)

    def start(self, cmd: str, name: str) -> Job:
        """``cmd`` as a job of its own (process group), output in ``<cwd>/<name>.log``."""
        log_path = self.cwd / f"{name}.log"
        with open(log_path, "w") as log:
            proc = subprocess.Popen(
                ["bash", "-c", "exec " + cmd],
                cwd=self.cwd,
                env=self.env,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        job = Job(cmd, proc, log_path)
        self.jobs.append(job)
        return job

    def close(self) -> None:
        for job in self.jobs:
            job.kill()
        subprocess.run(
            ["bash", "-c", "ros2 daemon stop"],
            env=self.env,
            capture_output=True,
            timeout=60,
            check=False,
        )


# ---------------------------------------------------------------------- orphans
_PR_SET_CHILD_SUBREAPER = 36


def _subreaper(on: bool) -> None:
    libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    if libc.prctl(_PR_SET_CHILD_SUBREAPER, int(on), 0, 0, 0) != 0:
        raise OSError(ctypes.get_errno(), "prctl(PR_SET_CHILD_SUBREAPER)")


@contextlib.contextmanager
def reaped() -> Iterator[None]:
    """While the block runs, orphaned descendants become this process's children."""
    _subreaper(True)
    try:
        yield
    finally:
        _subreaper(False)


def node_processes(root_pid: int) -> dict[str, int]:
    """The seal_rig nodes below ``root_pid``: executable name -> pid."""
    import psutil

    out = {}
    for p in psutil.Process(root_pid).children(recursive=True):
        with contextlib.suppress(psutil.Error):
            for arg in p.cmdline()[:2]:
                name = os.path.basename(arg)
                if "seal_rig" in arg and name in ("simulator", "monitor", "recorder"):
                    out[name] = p.pid
    return out


def wait_exits(pids: dict[str, int], timeout: float) -> dict[str, tuple[int | None, float]]:
    """Exit code and time (monotonic) of each process in ``pids``.

    The code of a child of this process (one adopted by :func:`reaped`) is its own; that of
    another's child (the launcher's, which reaps it) is None here: read it from the launcher.
    A process still running after ``timeout`` s is killed and reported with code -9.
    """
    import psutil

    out: dict[str, tuple[int | None, float]] = {}
    deadline = time.monotonic() + timeout
    while len(out) < len(pids):
        for name, pid in pids.items():
            if name in out:
                continue
            try:
                done, status = os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:  # the launcher's: ended once gone or a zombie
                try:
                    ended = psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
                except psutil.NoSuchProcess:
                    ended = True
                if ended:
                    out[name] = (None, time.monotonic())
                continue
            if done:
                out[name] = (os.waitstatus_to_exitcode(status), time.monotonic())
        if time.monotonic() > deadline:
            for name, pid in pids.items():
                if name not in out:
                    with contextlib.suppress(OSError):
                        os.kill(pid, signal.SIGKILL)
                    out[name] = (-9, time.monotonic())
            break
        time.sleep(0.01)
    return out


def launch_exit_codes(log: str, pids: dict[str, int]) -> dict[str, int | None]:
    """Exit codes ``ros2 launch`` reported for each node (None where it reported none)."""
    out: dict[str, int | None] = {}
    for name, pid in pids.items():
        code = None
        for line in log.splitlines():
            if f"process has finished cleanly [pid {pid}]" in line:
                code = 0
            elif f"process has died [pid {pid}, exit code " in line:
                code = int(line.split(f"[pid {pid}, exit code ")[1].split(",")[0])
        out[name] = code
    return out


#: the line a node logs as it stops (seal_sim_pkg.ros.nodeutil.run_node): its exit code
STOPPED = r"stopped \(SIG[A-Z]+\) in [0-9.]+ s, exit code (-?[0-9]+)"


def logged_exit_codes(ros_log: Path, pids: dict[str, int]) -> dict[str, int | None]:
    """Exit codes the nodes logged on their way out (their ROS log files, ``python_<pid>_*``)."""
    out: dict[str, int | None] = {}
    for name, pid in pids.items():
        code = None
        for f in ros_log.glob(f"python_{pid}_*.log"):
            found = re.findall(
                r"stopped \(SIG[A-Z]+\) in [0-9.]+ s, exit code (-?[0-9]+)", f.read_text()
            )
            if found:
                code = int(found[-1])
        out[name] = code
    return out
