"""The report of ``seal-rig run``, written by a process of its own, started while the rig runs.

The run's process has rclpy loaded and, once a node ran, DDS threads that outlive rclpy's
shutdown: its report's bag reader would be a new interpreter (0.8 s to start and import;
:mod:`seal_monitor_pkg.core.reader` forks only a process with no ROS in it). A new interpreter
started once the stream runs, with the monitor core imported and idle until the rig has stopped,
runs :func:`~seal_monitor_pkg.core.offline.analyze_to_dir` on the bag as ``seal-rig analyze``
does: it forks its reader. The summary comes back as JSON (what summary.json holds anyway).

The child ends with its caller (``PR_SET_PDEATHSIG``) and ignores Ctrl-C: the caller takes it,
ends the child and the processes it started, in a process group of their own
(:meth:`ReportProcess.close`), and says the report was interrupted.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from types import FrameType, TracebackType
from typing import IO, Any

from ..interface.lifetime import die_with_parent, interpreter_command

__all__ = ["ReportProcess", "ReportProcessError"]

_CODE = "from seal_sim_pkg.app.report_process import _serve; _serve()"
#: how long a child asked to stop (SIGTERM) has to unwind before it is killed (s)
TERM_WAIT_S = 3.0


class ReportProcessError(RuntimeError):
    """The report process failed (its error's text) or ended without a summary.

    ``reported``: the child's analysis raised it and said so (where it ended with no answer,
    False: the report may be written elsewhere).
    """

    def __init__(self, message: str, reported: bool) -> None:
        super().__init__(message)
        self.reported = reported


class ReportProcess:
    """A child interpreter that writes one bag's report (:meth:`analyze`); start it early.

    Use as a context manager, or call :meth:`close`: a child still running is ended then.
    """

    def __init__(self) -> None:
        self._out_dir: Path | None = None  # the report's folder, once asked for
        self._answered = False  # the child has sent its summary or its error
        argv, env, cwd = interpreter_command(_CODE, str(os.getpid()))
        # a session (and process group) of its own: ending the group ends its bag reader and
        # recording processes too; a terminal's Ctrl-C does not reach it (the caller's to take)
        self._popen: subprocess.Popen[str] = subprocess.Popen(
            argv,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            cwd=cwd,
            text=True,
            start_new_session=True,
        )

    def analyze(
        self,
        bag: str | Path,
        out_dir: str | Path,
        monitor_config: Path | None,
        overrides: Mapping[str, Any],
        title: str,
        progress: Callable[[float, float], None] | None = None,
    ) -> dict[str, Any]:
        """``analyze_to_dir(bag, out_dir, monitor_config, overrides, title=title)`` in the child.

        Returns its summary; raises OSError for the child's OSError (a full disk, say), else
        :class:`ReportProcessError`. ``progress(fraction, data time done in s)`` as the pass
        goes on.
        """
        self._out_dir = Path(os.path.abspath(out_dir))
        request = {
            "bag": os.path.abspath(bag),
            "out_dir": str(self._out_dir),
            "monitor_config": None if monitor_config is None else os.path.abspath(monitor_config),
            "overrides": dict(overrides),
            "title": title,
        }
        try:
            return self._answer(request, progress)
        except BaseException:  # a Ctrl-C, say: the child ends before the caller goes on
            self.close()
            raise

    def _answer(
        self, request: Mapping[str, Any], progress: Callable[[float, float], None] | None
    ) -> dict[str, Any]:
        stdin, stdout = self._popen.stdin, self._popen.stdout
        assert stdin is not None and stdout is not None  # both are pipes
        try:
            stdin.write(json.dumps(request) + "\n")
            stdin.close()
        except OSError:  # the child is gone: its exit code below
            pass
        for line in stdout:
            try:
                msg = json.loads(line)
            except ValueError:
                msg = None
            if not isinstance(msg, dict):  # not an answer (the channel is the child's alone)
                print(f"report process: {line.rstrip()}", file=sys.stderr)
                continue
            if "progress" in msg:
                if progress is not None:
                    progress(*msg["progress"])
                continue
            self._answered = True
            if "summary" in msg:
                return dict(msg["summary"])
            if msg.get("error") == "OSError":
                if msg["errno"] is None:
                    raise OSError(msg["message"])
                raise OSError(msg["errno"], msg["strerror"], msg["filename"])
            raise ReportProcessError(msg.get("message", repr(msg)), reported=True)
        code = self._popen.wait()
        raise ReportProcessError(
            f"the report process ended (exit code {code}) with no report", reported=False
        )

    def close(self) -> None:
        """End the child if it still runs (with the processes it started), and wait for it.

        SIGTERM first: the child unwinds its analysis, which ends its reader and recording
        processes and removes the unfinished ``recording.rrd``; what is left after
        :data:`TERM_WAIT_S` is killed with its process group, and the recording removed here.
        """
        if self._answered:  # it ends by itself once it has answered
            with contextlib.suppress(subprocess.TimeoutExpired):
                self._popen.wait(TERM_WAIT_S)
        if self._popen.poll() is None:
            self._popen.terminate()
            with contextlib.suppress(subprocess.TimeoutExpired):  # killed below
                self._popen.wait(TERM_WAIT_S)
            killed = False
            with contextlib.suppress(ProcessLookupError):  # the group is gone: nothing left
                os.killpg(self._popen.pid, signal.SIGKILL)
                killed = self._popen.poll() is None
            self._popen.wait()
            if killed and self._out_dir is not None:  # its recording was not ended
                (self._out_dir / "recording.rrd").unlink(missing_ok=True)
        for stream in (self._popen.stdin, self._popen.stdout):
            if stream is not None:
                with contextlib.suppress(OSError):  # a pipe the child left unread
                    stream.close()

    def __enter__(self) -> ReportProcess:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _send(channel: IO[str], msg: Mapping[str, Any]) -> None:
    channel.write(json.dumps(msg, default=float) + "\n")
    channel.flush()


def _stop(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


def _serve() -> None:
    """The child: import the monitor core, wait for the request, write the report."""
    die_with_parent(int(sys.argv[1]))
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller's to take
    # asked to stop (or the caller died): unwind, so that the analysis ends what it started
    signal.signal(signal.SIGTERM, _stop)
    # the answers on a descriptor of their own: whatever prints goes to stderr, this process's
    # and its children's (descriptor 1 is stderr from here on)
    channel = os.fdopen(os.dup(sys.stdout.fileno()), "w")
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())
    sys.stdout = sys.stderr
    from seal_monitor_pkg.core.offline import analyze_to_dir

    line = sys.stdin.readline()
    if not line:  # the caller closed without a request
        return
    req = json.loads(line)
    try:
        summary = analyze_to_dir(
            req["bag"],
            req["out_dir"],
            None if req["monitor_config"] is None else Path(req["monitor_config"]),
            req["overrides"],
            title=req["title"],
            progress=lambda fraction, data_s: _send(channel, {"progress": [fraction, data_s]}),
        )
        answer: dict[str, Any] = {"summary": summary}
    except OSError as exc:
        answer = {
            "error": "OSError",
            "errno": exc.errno,
            "strerror": exc.strerror,
            "filename": None if exc.filename is None else str(exc.filename),
            "message": str(exc),
        }
    except Exception as exc:
        answer = {"error": type(exc).__name__, "message": f"{type(exc).__name__}: {exc}"}
    _send(channel, answer)
    # answered, the work's processes joined: no teardown (a stop signal now finds it gone)
    sys.stderr.flush()
    os._exit(0)
