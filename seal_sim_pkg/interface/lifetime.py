"""A child process's lifetime tied to its parent's (no ROS, no third-party modules)."""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys

__all__ = ["die_with_parent", "interpreter_command"]


def die_with_parent(parent_pid: int) -> None:
    """Have this process get SIGTERM when its parent dies (Linux; elsewhere it does nothing).

    Call it first thing in a child: a child must not outlive the process that started it, even
    when that one is killed outright (SIGKILL, an out-of-memory kill), which leaves it no time
    to stop its children -- an orphaned node would stream on a domain for ever, a figure worker
    would wait for jobs for ever. Linux sends the signal when the *thread* that started the
    child ends: start children from a thread that lives as long as they should. ``parent_pid``:
    the parent's pid, to catch a parent that died before the request took effect.
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        return
    if os.getppid() != parent_pid:  # the parent died before the prctl took effect
        os.kill(os.getpid(), signal.SIGTERM)


def interpreter_command(code: str, *args: str) -> tuple[list[str], dict[str, str], str | None]:
    """(argv, environment, working directory) of a new interpreter that runs ``code``.

    With this process's module path, and not the working directory first: the child imports
    the packages its caller runs, not ones that happen to be in the cwd (``-P``; before Python
    3.11, which lacks it, the child runs in ``/``: give it absolute paths). Not
    multiprocessing's spawn, which imports the caller's main script again (a script without a
    ``__main__`` guard would run a second time).
    """
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    safe = sys.version_info >= (3, 11)
    flags = ["-P"] if safe else []
    return [sys.executable, *flags, "-c", code, *args], env, None if safe else "/"
