"""A command timed as its own process, for the benchmarks that start ``seal-rig``.

:func:`timed_run` runs a command from a source tree (``PYTHONPATH`` and the working directory
that tree: the same command from this tree and from a ``git archive`` of the tree before) and
returns its wall time, its CPU time and peak memory from ``wait4`` (the process alone, not the
benchmark), raising ``SystemExit`` with the end of its stderr when it fails.
"""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path
from typing import NamedTuple


class Timed(NamedTuple):
    """What one timed process took."""

    wall_s: float
    cpu_s: float  #: user + system time of the process (its children reaped by it included)
    max_rss_mb: float


def timed_run(cmd: list[str], tree: Path) -> Timed:
    """Run ``cmd`` from ``tree`` with stdout discarded; its times (SystemExit if it fails)."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, env=env, cwd=tree, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True
    )
    assert proc.stderr is not None
    err = proc.stderr.read()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.stderr.close()
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{err[-3000:]}")
    return Timed(wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0)


def load() -> str:
    """The machine's load averages (1, 5, 15 min), to print beside the figures."""
    return " ".join(f"{v:.2f}" for v in os.getloadavg())
