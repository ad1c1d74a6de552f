"""A bag read in a second process, beside the monitor core that analyses it.

Reading a bag (the MCAP records, the blocks out of their messages), keeping its digest
(:class:`~seal_monitor_pkg.core.bag.RunDigest`) and running the monitor's check stages (the
frames joined, their data quality, the shaft angle, the probes' film, the meters paired:
:class:`~seal_monitor_pkg.core.pipeline.CheckedFrames`) are about half of what one process spends
per frame, and none of it needs the analyser's results: :class:`BagReaderProcess` reads the bag
and runs the check stages in a child process and hands the blocks, with what the stages made of
them, to the caller in recorded order, in batches, while the caller keeps the digest and runs the
rest of the monitor core (order tracking, spectra, alarms:
:meth:`~seal_monitor_pkg.core.analyser.SealAnalyser.analyse`; docs/performance.md, "Reports of
long runs"). Started without settings it reads and digests the bag and hands over the blocks.
The child also does the pre-scans (the seal's reports, the first and last tilt blocks, whether
there is a contact stream) on its one opening of the bag, which for a bag of many splits costs
seconds.

Nothing here changes a result: the blocks are those :func:`~seal_monitor_pkg.core.bag.scan_bag`
yields, in its order; the digest is fed as the in-process loop feeds it (each block judged by
:func:`~seal_monitor_pkg.core.frame.block_problem`, as the analyser judges it); the check stages
are the ones the analyser runs in one process, on the same blocks: the frames the caller gets
are those its own stages would form.

Faults: an error in the child (a bag that cannot be read) is raised in the caller as it was
raised there (as its text if it cannot be rebuilt); a child that dies (killed) is a
:class:`ReaderProcessError` at once; the child ends when the caller stops reading (an exception,
a generator closed early) or dies (its end of the connection closes). The pipe holds at most a
batch or two, so memory stays bounded whatever the caller's speed.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import pickle
import signal
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from seal_sim_pkg.interface.lifetime import interpreter_command

from .bag import (
    BagRun,
    RunDigest,
    TiltSpan,
    digest_for,
    has_block,
    opened_bag,
    scan_bag,
    scan_seal_reports,
    tilt_span,
)
from .frame import block_problem
from .pipeline import Checked, CheckedFrames, FrontCounts
from .settings import MonitorSettings

__all__ = [
    "BLOCKS_PER_BATCH",
    "READER_PROCESS_MIN_BYTES",
    "BagReaderProcess",
    "Header",
    "ReaderProcessError",
    "bag_bytes",
    "use_reader_process",
]

#: blocks sent to the caller per message (about a second of rig time at 100 frames a second):
#: a message costs the pipe a few tens of microseconds whatever its size
BLOCKS_PER_BATCH = 256
#: bags smaller than this are read in the caller's process, per way of starting the reader: a
#: fork costs 10-50 ms, a new interpreter 0.8 s; the second process saves about 40 % of the
#: 65 ms per second of set-2 rig time (2.3 MB) that one process takes
READER_PROCESS_MIN_BYTES = {"fork": 16 * 2**20, "interpreter": 128 * 2**20}


#: a block as the bag holds it: (stream kind, channel names, rows)
RawBlock = tuple[str, tuple[str, ...], np.ndarray]
#: a block, its verdict (None: usable) and what the check stages made of it; the last of a bag
#: has kind "" (no block: the frames still waiting at its end)
CheckedBlock = tuple[str, tuple[str, ...], np.ndarray, str | None, list[Checked]]
_NO_ROWS = np.empty((0, 0))


class ReaderProcessError(RuntimeError):
    """The bag reader process ended without handing over the whole bag."""


@dataclass
class Header:
    """What the reader process finds before the pass over the blocks."""

    seal_reports: BagRun  #: the recorded reports that name the seal (empty unless asked for)
    span: TiltSpan | None  #: the first and last usable tilt blocks
    use_contact: bool  #: whether the bag holds a decodable contact block


def use_reader_process(bag: str | Path) -> bool:
    """Whether :class:`BagReaderProcess` pays for ``bag``: a large bag on a machine of 2+ cores."""
    if (os.cpu_count() or 1) < 2:
        return False
    return bag_bytes(bag) >= READER_PROCESS_MIN_BYTES[_start_method()]


def bag_bytes(bag: str | Path) -> int:
    """The size of a bag's files (0 for a path that is no folder: its reader says why)."""
    try:
        return sum(f.stat().st_size for f in Path(bag).iterdir() if f.is_file())
    except OSError:
        return 0


def fork_is_safe() -> bool:
    """Whether this process may fork a child that goes on in Python: no other thread, no ROS.

    A thread of the parent (ROS nodes' executors, DDS, which outlive rclpy's shutdown) could
    hold a lock at a fork, which the child would then wait on for ever.
    """
    return (
        "fork" in multiprocessing.get_all_start_methods()
        and threading.active_count() == 1
        and "rclpy" not in sys.modules
    )


def _start_method() -> str:
    """``fork`` where :func:`fork_is_safe`, else ``interpreter``.

    The other way is a new interpreter that imports this module (0.8 s more) -- not
    multiprocessing's spawn, which imports the caller's main script again (a script without a
    ``__main__`` guard would run a second time).
    """
    return "fork" if fork_is_safe() else "interpreter"


class _Interpreter:
    """The child as a new interpreter (subprocess), with multiprocessing.Process's methods."""

    def __init__(self, bag: str, seal_reports: bool, fd: int) -> None:
        code = "import sys; from seal_monitor_pkg.core.reader import _serve; _serve(sys.argv[1:])"
        # the seal_monitor_pkg its caller runs (the bag's absolute path: the child may run in /)
        argv, env, cwd = interpreter_command(
            code, str(fd), os.path.abspath(bag), "1" if seal_reports else "0"
        )
        self._popen = subprocess.Popen(
            argv, pass_fds=(fd,), stdin=subprocess.DEVNULL, env=env, cwd=cwd
        )
        self.pid = self._popen.pid

    def is_alive(self) -> bool:
        return self._popen.poll() is None

    def terminate(self) -> None:
        self._popen.terminate()

    def kill(self) -> None:
        self._popen.kill()

    def join(self, timeout: float | None = None) -> None:
        with contextlib.suppress(subprocess.TimeoutExpired):
            self._popen.wait(timeout)

    @property
    def exitcode(self) -> int | None:
        return self._popen.returncode


def _forked(bag: str, seal_reports: bool, conn: Connection, callers: Connection) -> None:
    """The forked child's entry point; the caller's end of the connection closed here first.

    So the caller's death closes the connection, and this process then ends.
    """
    callers.close()
    _read(bag, seal_reports, conn)


def _serve(argv: list[str]) -> None:
    """The child's entry point in a new interpreter: ``FD BAG SEAL_REPORTS``."""
    fd, bag, seal_reports = int(argv[0]), argv[1], argv[2] == "1"
    _read(bag, seal_reports, Connection(fd))


def _read(bag: str, seal_reports: bool, conn: Connection) -> None:
    """The child: pre-scans, then the blocks (or their checked frames) in batches, the digest.

    With the settings the caller sends back after the header, the blocks go through the check
    stages here and the caller gets their checked frames (each block's followed by None, where
    the in-process loop offers its waterfall); without, the blocks.
    """
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    # a Ctrl-C is the caller's to take: it stops reading (or ignores it), and this process ends
    # when the caller ends it or its end of the connection closes
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with opened_bag(bag) as rig_bag:
            seal = scan_seal_reports(rig_bag) if seal_reports else BagRun()
            span = tilt_span(rig_bag)
            use_contact = has_block(rig_bag, "contact")
            conn.send(("header", Header(seal, span, use_contact)))
            settings, per_batch = conn.recv()
            run = BagRun()
            blocks = scan_bag(rig_bag, run, keep_diagnostics=False)
            digest: RunDigest | None = None
            if settings is None:
                digest = digest_for(span)
                _send_blocks(conn, blocks, digest, per_batch)
            else:  # the caller keeps the digest (the two processes' shares balanced)
                checks = CheckedFrames(settings, use_contact, snapshots=True)
                _send_checked(conn, blocks, per_batch, checks)
            # the run and its digest (the tails' ring buffers: some 15 MB) with their arrays as
            # buffers of their own, received into place (no second copy of them in the caller)
            buffers: list[pickle.PickleBuffer] = []
            data = pickle.dumps((run, digest), protocol=5, buffer_callback=buffers.append)
            raws = [b.raw() for b in buffers]
            conn.send(("end", [r.nbytes for r in raws]))
            conn.send_bytes(data)
            for raw in raws:
                conn.send_bytes(raw)
    except BrokenPipeError:  # the caller stopped reading
        pass
    except BaseException as exc:  # handed over to be raised in the caller
        text = f"{type(exc).__name__}: {exc}"
        try:
            pickled = pickle.dumps(exc)
            pickle.loads(pickled)  # one the caller can rebuild
        except Exception:  # not: its text then
            pickled = None
        conn.send(("error", pickled, text))
    finally:
        conn.close()


def _send_blocks(
    conn: Connection, blocks: Iterator[RawBlock], digest: RunDigest, per_batch: int
) -> None:
    """The blocks in batches, each judged for the digest as the analyser judges it."""
    batch: list[RawBlock] = []
    for kind, channels, rows in blocks:
        digest.add(kind, channels, rows, block_problem(kind, channels, rows))
        batch.append((kind, channels, rows))
        if len(batch) >= per_batch:
            conn.send(("blocks", batch))
            batch = []
    conn.send(("blocks", batch))


def _send_checked(
    conn: Connection, blocks: Iterator[RawBlock], per_batch: int, checks: CheckedFrames
) -> None:
    """The blocks through the check stages, in batches of ``per_batch`` blocks.

    Each block with its verdict (:func:`~seal_monitor_pkg.core.frame.block_problem`) and what
    the stages made of it (:data:`CheckedBlock`); the stages' counts after each batch; at the
    end the frames still waiting (with no block).
    """
    batch: list[CheckedBlock] = []
    for kind, channels, rows in blocks:
        checked = list(checks.feed(kind, channels, rows))
        batch.append((kind, channels, rows, checks.assembler.last_block_problem, checked))
        if len(batch) >= per_batch:
            conn.send(("checked", batch, checks.counts()))
            batch = []
    batch.append(("", (), _NO_ROWS, None, list(checks.flush())))  # the end of the bag
    conn.send(("checked", batch, checks.counts()))


class BagReaderProcess:
    """Read bag ``bag`` in a child process: :meth:`header`, :meth:`blocks`, :meth:`finish`.

    Use as a context manager (the child is ended on leaving it).
    """

    def __init__(self, bag: str | Path, seal_reports: bool = False) -> None:
        self._process: Any  # a multiprocessing.Process or an _Interpreter
        if _start_method() == "fork":
            ctx = multiprocessing.get_context("fork")
            self._conn, child_end = ctx.Pipe()
            forked = ctx.Process(
                target=_forked, args=(str(bag), seal_reports, child_end, self._conn), daemon=True
            )
            forked.start()
            self._process = forked
            child_end.close()
        else:
            mine, theirs = socket.socketpair()
            try:
                self._process = _Interpreter(str(bag), seal_reports, theirs.fileno())
            finally:
                theirs.close()
            self._conn = Connection(mine.detach())
        self._end: tuple[BagRun, RunDigest | None] | None = None
        #: the check stages' counts after the last batch of checked frames received
        self.counts: FrontCounts | None = None

    def _receive(self, expected: str) -> tuple[Any, ...]:
        """The next message, which must be ``expected`` (or the end after the batches)."""
        try:
            msg = self._conn.recv()
        except (EOFError, OSError):
            self._process.join(timeout=5.0)
            raise ReaderProcessError(
                f"the bag reader process ended (exit code {self._process.exitcode}) before "
                "handing over the whole bag"
            ) from None
        if msg[0] == "error":
            _, pickled, text = msg
            raise (pickle.loads(pickled) if pickled is not None else ReaderProcessError(text))
        if msg[0] != expected and not (expected in ("blocks", "checked") and msg[0] == "end"):
            raise ReaderProcessError(f"the bag reader process sent {msg[0]!r}, not {expected!r}")
        if msg[0] == "end":  # the run and the digest, their arrays' buffers after them
            try:
                data = self._conn.recv_bytes()
                buffers = [bytearray(n) for n in msg[1]]
                for buf in buffers:
                    self._conn.recv_bytes_into(buf)
            except (EOFError, OSError):
                raise ReaderProcessError(
                    "the bag reader process ended while handing over the run's digest"
                ) from None
            return ("end", *pickle.loads(data, buffers=buffers))
        return msg

    def header(self) -> Header:
        """The pre-scans' results (waits for the bag to be opened)."""
        return self._receive("header")[1]

    def start(
        self, settings: MonitorSettings | None, blocks_per_batch: int = BLOCKS_PER_BATCH
    ) -> None:
        """Start the pass over the blocks; with ``settings``, through the check stages there.

        Then read :meth:`checked` (with settings) or :meth:`blocks` (without).
        """
        self._conn.send((settings, max(1, int(blocks_per_batch))))

    def blocks(self) -> Iterator[RawBlock]:
        """The bag's blocks (kind, channels, rows) in recorded order (started without settings)."""
        while True:
            msg = self._receive("blocks")
            if msg[0] == "end":
                self._end = (msg[1], msg[2])
                return
            batch = msg[1]
            del msg  # each batch let go before the next is received: at most one held
            yield from batch
            del batch

    def checked(self) -> Iterator[CheckedBlock]:
        """The bag's blocks with what the check stages made of them, in recorded order.

        (Started with settings.) :attr:`counts` holds the stages' counts after the last batch
        received.
        """
        while True:
            msg = self._receive("checked")
            if msg[0] == "end":
                self._end = (msg[1], msg[2])
                return
            batch = msg[1]
            self.counts = msg[2]
            del msg
            yield from batch
            del batch

    def finish(self, run: BagRun) -> RunDigest | None:
        """After the blocks: the header, alarms, truth, counts into ``run``; the digest.

        The digest is None after :meth:`checked` (the caller kept it).
        """
        if self._end is None:
            raise ReaderProcessError("finish() before the blocks were all read")
        got, digest = self._end
        run.__dict__.update(got.__dict__)
        return digest

    def close(self) -> None:
        """End the child (at once unless it has handed everything over) and wait for it."""
        self._conn.close()
        if self._process.is_alive() and self._end is None:
            self._process.terminate()
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.kill()
            self._process.join()

    def __enter__(self) -> BagReaderProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
