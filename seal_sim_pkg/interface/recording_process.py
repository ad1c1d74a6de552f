"""A report's ``recording.rrd`` written by a process of its own while the report's analysis runs.

:func:`.recording.write_recording` plays the bag a second time, through the live view's
reducer, after the analysis (a quarter of a long report's wall time). The streams do not
depend on the analysis, only the alarm and indicator levels do (the offline timeline's): so a
child interpreter plays the streams into the file while the caller analyses, then waits for the
levels (:meth:`RecordingProcess.levels`) and ends the file. The file is what
:func:`.recording.write_recording` writes, the levels logged last instead of first (Rerun
orders by the data time).

A new interpreter (not a fork: the caller may run ROS threads) with this process's module path.
The child ends with its caller (``PR_SET_PDEATHSIG``), ignores Ctrl-C (the caller's to take), and
removes its file when the caller abandons it (closes without levels: an analysis that failed or
was interrupted).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .lifetime import die_with_parent, interpreter_command

__all__ = ["RecordingProcess"]

#: the summary's keys the levels are made of (:func:`.recording._report_levels`)
LEVEL_KEYS = ("indicators_final", "alarm_events", "indicator_events")
_CODE = (
    "import sys; from seal_sim_pkg.interface.recording_process import _serve; _serve(sys.argv[1:])"
)


class RecordingProcess:
    """``out_dir/recording.rrd`` of ``bag``, written by a child process from now on.

    ``timeline``: the report's (``offline``: the levels come from :meth:`levels`' summary;
    ``live``: those the live monitor published, in the bag). Call :meth:`levels` with the
    report's summary once its analysis is done, then :meth:`result`; :meth:`close` (or leaving
    the ``with`` block) ends a child still running and removes its unfinished file.
    ``beside=False``: no child; :meth:`result` writes the file in this process (where a child
    would take more of the cores from the analysis than it saves).
    """

    def __init__(
        self,
        bag: str | Path,
        out_dir: str | Path,
        timeline: str = "offline",
        max_points_per_channel: int = 500_000,
        max_frames: int = 3000,
        beside: bool = True,
    ) -> None:
        self.bag = Path(bag)
        self.path = Path(out_dir).resolve() / "recording.rrd"
        self.offline = timeline != "live"
        self._limits = (max_points_per_channel, max_frames)
        self._summary: Mapping[str, Any] | None = None
        self._popen: subprocess.Popen[str] | None = None
        self._talk: threading.Thread | None = None
        self._output: tuple[str, str] = ("", "")
        if not beside:  # written in this process, once the levels are known (result())
            return
        argv, env, cwd = interpreter_command(
            _CODE,
            str(self.bag.resolve()),
            str(self.path),
            "offline" if self.offline else "live",
            str(max_points_per_channel),
            str(max_frames),
        )
        try:
            self._popen = subprocess.Popen(
                argv,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
                cwd=cwd,
            )
        except OSError:  # no process to be had: written in this one, afterwards
            self._popen = None

    def levels(self, summary: Mapping[str, Any]) -> None:
        """The report's summary (its offline levels); the child ends the file with them."""
        self._summary = summary
        if self._popen is None:
            return
        levels = {k: summary.get(k) for k in LEVEL_KEYS} if self.offline else {}
        # handed over (and the child's output read) by a thread: the child takes them only
        # once its streams are in, and the caller draws its figures meanwhile
        self._talk = threading.Thread(
            target=self._communicate, args=(json.dumps(levels, default=_finite),), daemon=True
        )
        self._talk.start()

    def _communicate(self, text: str) -> None:
        assert self._popen is not None
        try:
            self._output = self._popen.communicate(text)
        except (OSError, ValueError) as exc:  # a child gone already: its code says why
            self._popen.wait()
            self._output = ("", repr(exc))

    def result(self) -> str | None:
        """The file, once written.

        None when rerun-sdk is missing or the recording failed (a warning says why), as
        :func:`.recording.write_recording` returns.
        """
        if self._popen is None:  # as the report always wrote it
            from .recording import write_recording

            return write_recording(self.bag, self.path.parent, self._summary, *self._limits)
        if self._talk is None:
            raise RuntimeError("RecordingProcess.result() before levels(summary)")
        self._talk.join()
        out, err = self._output
        lines = out.strip().splitlines()
        last = lines[-1] if lines else ""
        if self._popen.returncode == 0 and last == "ok":
            return str(self.path)
        if last == "unavailable":  # no rerun-sdk: no recording, as in this process
            return None
        why = last.removeprefix("error ") if last.startswith("error ") else err.strip()[-500:]
        why = why or f"the recording process ended with code {self._popen.returncode}"
        warnings.warn(f"recording.rrd not written: {why}", RuntimeWarning, stacklevel=2)
        return None

    def close(self) -> None:
        """End the child if it still runs; its unfinished file is removed.

        (Its result was not asked for: the report failed or was interrupted.)
        """
        if self._popen is None or self._popen.poll() is not None:
            return
        self._popen.kill()
        if self._talk is not None:
            self._talk.join()
        else:
            self._popen.communicate()
        self.path.unlink(missing_ok=True)

    def __enter__(self) -> RecordingProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _finite(value: Any) -> Any:
    """JSON for the summary's numpy numbers (NaN as null)."""
    f = float(value)
    return f if math.isfinite(f) else None


class _Abandoned(Exception):
    """The caller closed the levels' pipe without levels."""


def _serve(argv: list[str]) -> None:
    """The child: ``BAG PATH TIMELINE MAX_POINTS MAX_FRAMES``; the levels on stdin."""
    die_with_parent(os.getppid())
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # a Ctrl-C is the caller's
    bag, path = argv[0], Path(argv[1])
    offline, max_points, max_frames = argv[2] != "live", int(argv[3]), int(argv[4])
    from .recording import ViewerUnavailableError, _opened, _record, rerun_module

    try:
        rr = rerun_module()
    except ViewerUnavailableError:
        print("unavailable", flush=True)
        return

    def levels_later() -> Mapping[str, Any]:
        text = sys.stdin.read()  # the caller's word that its analysis is done
        if not text.strip():
            raise _Abandoned
        return dict(json.loads(text), timeline="offline")

    try:
        with _opened(bag) as rig_bag:
            if offline:
                _record(rr, rig_bag, path, None, max_points, max_frames, levels_later)
            else:
                _record(rr, rig_bag, path, {"timeline": "live"}, max_points, max_frames)
                levels_later()
    except _Abandoned:
        path.unlink(missing_ok=True)
        sys.exit(1)
    except Exception as exc:  # the report goes on without it: the caller warns
        path.unlink(missing_ok=True)
        print(f"error {exc!r}", flush=True)
        sys.exit(1)
    print("ok", flush=True)
