"""The rig's nodes as processes on a private ROS domain (``seal-rig run``, tests, benchmarks).

* :func:`claim_domain`: a ROS_DOMAIN_ID no other seal_rig run or test on this machine uses
  (an exclusive lock held for the run), never the caller's own;
* :func:`ros_env`: an environment with its own ROS_DOMAIN_ID (no crosstalk with other
  tests or runs), localhost-only discovery, UDP transport (no shared-memory leftovers)
  and logs in a given folder;
* :class:`NodeProcess` starts an executable of this package as a process and always
  stops it (SIGINT, then SIGKILL): nothing ever hangs on a stray node.

No rclpy here: the processes bring their own. :mod:`seal_sim_pkg.ros.listener` is the
in-process side; :mod:`seal_sim_pkg.testing` puts both together for users' tests.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from types import TracebackType

from ..interface.files import config_dir
from ..interface.lifetime import die_with_parent
from ..interface.paramspec import ParameterError
from .entry import NODE_MODULES

__all__ = [
    "BIN",
    "DOMAIN_IDS",
    "ROS_ENV_KEYS",
    "DomainLock",
    "NodeProcess",
    "apply_env",
    "claim_domain",
    "node_command",
    "release_domain",
    "ros_env",
    "signals_deferred",
]

#: folder of the running interpreter (a venv's console scripts live here)
BIN = Path(sys.executable).parent

#: domain ids safe with Fast DDS's default ports on Linux (ROS 2 docs: 0-101 and 215-232);
#: 0, every ROS install's default, is left to the user's own graph
DOMAIN_IDS = (*range(1, 102), *range(215, 233))
#: where the domain locks live (one file per id; the lock dies with its holder)
DOMAIN_LOCK_DIR = (
    Path(os.environ.get("SEAL_RIG_LOCK_DIR", tempfile.gettempdir())) / "seal_rig_domains"
)


class DomainLock:
    """An exclusive lock on a ROS domain id among seal_rig's runs and tests on this machine."""

    def __init__(self, domain_id: int, fd: int) -> None:
        self.domain_id = domain_id
        self._fd: int | None = fd

    def release(self) -> None:
        """Give the domain back (also when the process ends, by the operating system)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __enter__(self) -> DomainLock:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()


def _try_lock(domain_id: int) -> DomainLock | None:
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    fd = os.open(DOMAIN_LOCK_DIR / f"{domain_id}.lock", os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    os.ftruncate(fd, 0)
    os.write(fd, f"{os.getpid()}\n".encode())
    return DomainLock(domain_id, fd)


def claim_domain(requested: int | None = None, avoid: Iterable[int] = ()) -> DomainLock:
    """A ROS domain id no other seal_rig run or test on this machine holds, locked for the caller.

    ``requested``: that id or an error naming it; else a free one from :data:`DOMAIN_IDS`, in
    random order, never one in ``avoid`` nor the caller's own ``ROS_DOMAIN_ID``.
    """
    if requested is not None:
        if not 0 <= requested <= 232:
            raise ParameterError(f"--domain = {requested} is out of range: must be in [0, 232]")
        lock = _try_lock(requested)
        if lock is None:
            raise ParameterError(
                f"ROS domain {requested} is in use by another seal_rig run on this machine "
                f"(lock {DOMAIN_LOCK_DIR / f'{requested}.lock'}); choose another --domain"
            )
        return lock
    skip = set(avoid)
    own = os.environ.get("ROS_DOMAIN_ID", "0")
    if own.isdigit():
        skip.add(int(own))
    candidates = [d for d in DOMAIN_IDS if d not in skip]
    random.shuffle(candidates)
    for domain_id in candidates:
        lock = _try_lock(domain_id)
        if lock is not None:
            return lock
    raise RuntimeError(f"every ROS domain id is held by another seal_rig run ({DOMAIN_LOCK_DIR})")


_held: dict[int, DomainLock] = {}

#: Fast DDS participant defaults of seal_rig's runs (in config/; see :func:`ros_env`)
DISCOVERY_PROFILE = "fastdds_discovery.xml"


def release_domain(domain_id: int) -> None:
    """Release a domain :func:`ros_env` claimed (a no-op for one it did not)."""
    lock = _held.pop(domain_id, None)
    if lock is not None:
        lock.release()


def ros_env(tmp_path: Path, domain_id: int | None = None) -> dict[str, str]:
    """Environment for one test or run: its own domain, localhost discovery, UDP, temp logs.

    And Fast DDS's participant announced every 0.25 s instead of 3 s
    (``config/fastdds_discovery.xml``, unless ``FASTRTPS_DEFAULT_PROFILES_FILE`` is set): a
    node that joins running ones (the simulator after its consumers) is matched within about
    0.3 s, where it waited 1-4 s for the others' next announcement.

    Without ``domain_id`` a free one is claimed (:func:`claim_domain`) and held until
    :func:`release_domain` or the end of the process.
    """
    if domain_id is None:
        lock = claim_domain()
        _held[lock.domain_id] = lock
        domain_id = lock.domain_id
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(config_dir() / DISCOVERY_PROFILE))
    env["ROS_LOG_DIR"] = str(tmp_path / "ros_log")
    env.setdefault("HOME", str(tmp_path))
    env["PYTHONUNBUFFERED"] = "1"
    return env


#: the variables :func:`ros_env` sets
ROS_ENV_KEYS = (
    "ROS_DOMAIN_ID",
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
    "FASTDDS_BUILTIN_TRANSPORTS",
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "ROS_LOG_DIR",
    "HOME",
)


def apply_env(env: dict[str, str]) -> None:
    """Make this process use ``env``'s ROS settings (before creating a context)."""
    for k in ROS_ENV_KEYS:
        os.environ[k] = env[k]


def node_command(exe: str) -> list[str]:
    """How to start one of this package's executables, whatever the install mode.

    The console script next to the interpreter (venv / pip), else under an
    ``AMENT_PREFIX_PATH`` prefix's ``lib/seal_rig`` (colcon), else ``python -m`` the entry
    module (:mod:`.entry`) with the executable's name.
    """
    candidates = [BIN / exe, Path(sys.argv[0]).resolve().parent / exe]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            candidates.append(Path(prefix) / "lib" / "seal_rig" / exe)
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return [str(c)]
    if exe not in NODE_MODULES:
        raise KeyError(f"{exe!r} is not an executable of seal_rig: {', '.join(NODE_MODULES)}")
    return [sys.executable, "-m", "seal_sim_pkg.ros.entry", exe]


def _die_with_parent(parent_pid: int) -> Callable[[], None] | None:
    """A ``preexec_fn`` that makes the node get SIGTERM when its parent dies (Linux).

    (:func:`~seal_sim_pkg.interface.lifetime.die_with_parent`: an orphaned simulator would
    stream on a domain forever.) Elsewhere, None (the orderly stop still applies).
    """
    if not sys.platform.startswith("linux"):
        return None
    return functools.partial(die_with_parent, parent_pid)


class NodeProcess:
    """A node of this package started as its own process, stopped (SIGINT, then SIGKILL) on exit."""

    def __init__(
        self,
        exe: str,
        ros_args: list[str],
        env: dict[str, str],
        log_path: Path,
        extra_args: tuple[str, ...] | list[str] = (),
    ) -> None:
        self.name = exe
        self.cmd = [*node_command(exe), *extra_args, "--ros-args", *ros_args]
        self.env = env
        self.log_path = log_path
        self.proc: subprocess.Popen[bytes] | None = None
        self._signalled = False

    def __enter__(self) -> NodeProcess:
        self._log = open(self.log_path, "wb")
        # own session: a Ctrl-C at the terminal reaches only the parent, which stops the nodes
        # in order
        self.proc = subprocess.Popen(
            self.cmd,
            env=self.env,
            stdout=self._log,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            preexec_fn=_die_with_parent(os.getpid()),
        )
        return self

    def stop(self, sig: int = signal.SIGINT, timeout: float = 15.0) -> int:
        """Send ``sig`` and wait for the exit (SIGKILL after ``timeout`` s); returns the exit code.

        A process that was never started counts as exit code 0.
        """
        if self.proc is None:
            return 0
        if self.proc.poll() is None:
            if not self._signalled:
                self.begin_stop(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        return self.proc.returncode

    def begin_stop(self, sig: int = signal.SIGINT) -> None:
        """Send ``sig`` once, without waiting (:meth:`stop` then waits): stop several at once."""
        if self.proc is not None and self.proc.poll() is None and not self._signalled:
            self._signalled = True
            self.proc.send_signal(sig)

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()
        self._log.close()

    def log(self) -> str:
        """The node's output so far (stdout and stderr), or "" when there is no log file."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def alive(self) -> bool:
        """Whether the process was started and has not exited yet."""
        return self.proc is not None and self.proc.poll() is None


@contextlib.contextmanager
def signals_deferred(signals: tuple[int, ...] = (signal.SIGINT, signal.SIGTERM)) -> Iterator[None]:
    """Hold ``signals`` while the nodes are stopped in order; handle them once it is done.

    A second Ctrl-C or a SIGTERM (``docker stop``, systemd) arriving while ``seal-rig run``
    stops its nodes would otherwise raise in the middle of the stop and leave nodes behind
    unwaited. Each signal held is handled afterwards by the handler that was installed (at
    most once per signal). Outside the main thread (where Python takes no signals) nothing
    changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    held: list[int] = []
    old = {s: signal.signal(s, lambda signum, frame: held.append(signum)) for s in signals}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
        for signum in dict.fromkeys(held):
            handler = old[signum]
            if callable(handler):
                handler(signum, None)
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), signum)
