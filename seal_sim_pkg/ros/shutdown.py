"""How a node process takes SIGINT and SIGTERM: one orderly stop, whatever arrives and when.

Signals reach a node in bursts: ``timeout -s INT`` signals ``ros2 launch`` and its whole process
group, and launch then forwards its own SIGINT; a user presses Ctrl-C twice; launch escalates to
SIGTERM after 5 s; ``docker stop`` and systemd send SIGTERM. Python's default turns each SIGINT
into a ``KeyboardInterrupt`` raised wherever the process happens to be -- inside
``destroy_node``, inside the recorder's metadata write -- and rclpy's own handler shuts the
context down under the node's feet. So the nodes take the signals themselves (:func:`install`):

* SIGINT and SIGTERM are blocked in every thread and taken by one thread of ours
  (``sigwait``), so no signal ever interrupts the node's own code;
* during start-up (imports, node construction, a numba compile) the first signal ends the
  process at once, exit code 0: nothing has been published or recorded yet;
* while the node runs, the first signal asks for the stop (:attr:`StopSignals.requested`): the
  node's ``main`` leaves its spin loop and shuts down in order (the recorder writes its last
  split and the bag's metadata); every later signal, SIGINT or SIGTERM, is noted and ignored.

Started by ``ros2 launch``, ``ros2 run`` or ``launch_test``, a node also stops (as on SIGTERM)
when that process dies: ``ros2 launch`` ends on SIGTERM without stopping its processes, and
``ros2 run`` forwards no signal.

Standard library only: it is installed before the node's modules (numpy, rclpy) are imported.
"""

from __future__ import annotations

import contextlib
import faulthandler
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

from ..interface.lifetime import die_with_parent

__all__ = [
    "STOP_SIGNALS",
    "TEARDOWN_LIMIT_S",
    "StopSignals",
    "TeardownWatchdog",
    "ignore_from_now_on",
    "install",
    "installed",
    "tell",
]

#: the signals that stop a node (SIGQUIT and SIGHUP keep Python's default)
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: executables whose death stops a node they started (see the module docstring)
LAUNCHERS = ("ros2", "launch_test")

STARTING, RUNNING, STOPPING = "starting", "running", "stopping"
#: how long rclpy's teardown of a stopped node may take before the process ends itself (s);
#: it takes milliseconds, and ros2 launch allows 5 s after its SIGINT
TEARDOWN_LIMIT_S = 3.0
#: ... and how much longer faulthandler waits, should the GIL be held (s; :class:`TeardownWatchdog`)
HARD_LIMIT_EXTRA_S = 1.0


class StopSignals:
    """The stop signals of one node process and what they asked for."""

    def __init__(self, name: str) -> None:
        self.name = name
        #: set by the first stop signal while the node runs
        self.requested = threading.Event()
        #: every stop signal received, in order, and when the first came (monotonic s)
        self.received: list[int] = []
        self.first_at = 0.0
        self.phase = STARTING
        self._lock = threading.Lock()
        self._wake: Callable[[], None] | None = None
        #: the signals are this process's own (installed from its main thread): the process
        #: is the node's, and may end itself (:meth:`exit_if_teardown_hangs`)
        self.owns_process = False

    def running(self, wake: Callable[[], None] | None = None) -> None:
        """The node is up: a signal now asks for an orderly stop (``wake`` is called then)."""
        with self._lock:
            self.phase = RUNNING
            self._wake = wake

    def stopping(self) -> None:
        """The node is shutting down: every signal from now on is ignored."""
        with self._lock:
            self.phase = STOPPING
            self._wake = None

    def exit_if_teardown_hangs(
        self, code: int, limit_s: float = TEARDOWN_LIMIT_S
    ) -> TeardownWatchdog | None:
        """End the process with ``code`` should rclpy's teardown not be done in ``limit_s``.

        Called once the node's own work is done (the recorder's bag closed, the stop logged):
        what is left, ``remove_node``, ``destroy_node``, the executor's and the context's
        shutdown, holds no data. It was seen to block for good (the monitor once, the
        simulator once), after the "stopped" line, with every later signal ignored by design:
        only launch's SIGKILL ended it. Returns the watchdog, to cancel once the teardown is
        done (None: a process that is not the node's, a node run inside a test, is never
        ended).
        """
        if not self.owns_process:
            return None
        return TeardownWatchdog(self.name, code, limit_s)

    def signal_name(self) -> str:
        """The name of the first stop signal received ('' for none)."""
        return signal.Signals(self.received[0]).name if self.received else ""

    def take(self, signum: int) -> None:
        """What a stop signal does (called by the signal thread, or Python's handler)."""
        with self._lock:
            self.received.append(signum)
            first = len(self.received) == 1
            if first:
                self.first_at = time.monotonic()
            phase, wake = self.phase, self._wake
        if phase == STARTING:
            tell(f"{self.name}: {signal.Signals(signum).name} during start-up: stopped")
            os._exit(0)
        if first and phase == RUNNING:
            self.requested.set()
            if wake is not None:
                with contextlib.suppress(Exception):  # the spin loop's timeout wakes it anyway
                    wake()

    # ------------------------------------------------------------------ delivery
    def _wait(self) -> None:
        while True:
            signum = signal.sigwait(STOP_SIGNALS)
            self.take(signum)

    def _handler(self, signum: int, frame: object) -> None:
        # a signal delivered to a thread that started before the mask was set runs Python's
        # handler in the main thread instead: the same, without the sigwait thread
        self.take(signum)


class TeardownWatchdog:
    """Ends the process should a stopped node's rclpy teardown hang (:meth:`cancel` once done).

    After ``limit_s`` a thread of ours ends it with the node's ``code``. A teardown blocked in
    C++ while it holds the GIL lets no Python thread run (seen once, it seems: a simulator
    whose thread of ours never ended it, SIGKILLed 15 s later): one second later
    faulthandler's own thread, which needs no GIL, writes every thread's stack to stderr (the
    node's log: where it hung) and ends the process with exit code 1.
    """

    def __init__(self, name: str, code: int, limit_s: float) -> None:
        def overdue() -> None:
            tell(f"{name}: rclpy's teardown still not done after {limit_s:g} s: exiting")
            os._exit(code)

        self._timer = threading.Timer(limit_s, overdue)
        self._timer.name, self._timer.daemon = "teardown-watchdog", True
        self._timer.start()
        faulthandler.dump_traceback_later(limit_s + HARD_LIMIT_EXTRA_S, exit=True)

    def cancel(self) -> None:
        """The teardown is done: neither watchdog ends the process."""
        self._timer.cancel()
        faulthandler.cancel_dump_traceback_later()


def tell(line: str) -> None:
    """Write a line to stderr, if there still is one (a dead launcher leaves a broken pipe)."""
    try:
        sys.stderr.write(line + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):  # no stderr left: nothing to tell
        pass


def _started_by_launcher() -> bool:
    """Whether the parent process is ``ros2 ...`` or ``launch_test`` (Linux /proc)."""
    try:
        argv = Path(f"/proc/{os.getppid()}/cmdline").read_bytes().split(b"\0")
    except OSError:
        return False
    return any(os.path.basename(a.decode(errors="replace")) in LAUNCHERS for a in argv[:2])


_installed: StopSignals | None = None


def installed() -> StopSignals | None:
    """The process's :class:`StopSignals`, if :func:`install` was called."""
    return _installed


def install(name: str) -> StopSignals:
    """Take SIGINT and SIGTERM for the node ``name`` in this process (idempotent).

    Call it first thing in the process, before modules that start threads (numpy's BLAS,
    rclpy, numba) are imported: threads inherit the blocked signals from the main thread. A
    call from another thread than the main one (a node run inside a test) changes nothing.
    """
    global _installed
    if _installed is not None:
        _installed.name = name
        return _installed
    guard = StopSignals(name)
    if threading.current_thread() is threading.main_thread():
        guard.owns_process = True
        signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
        threading.Thread(target=guard._wait, name="stop-signals", daemon=True).start()
        for s in STOP_SIGNALS:
            signal.signal(s, guard._handler)
        if _started_by_launcher():
            die_with_parent(os.getppid())
    _installed = guard
    return guard


def ignore_from_now_on() -> None:
    """Ignore the stop signals for the rest of the process (the node has shut down).

    Python's exit gives a signal it handled back its default action (to die), and a thread
    that does not block the signals (one started before :func:`install`) would then take a
    late one; ignored, it does nothing. Only from the main thread, where signals are set.
    """
    if _installed is not None:
        _installed.stopping()
    if threading.current_thread() is threading.main_thread():
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
