"""A pytest plugin that records every SealAnalyser's inputs while the monitor's tests run.

Used by bench/monitor_equivalence.py (``capture``): the tests of a source tree run with
``-p monitor_capture``; every SealAnalyser they make is recorded with its constructor's
arguments and every call that feeds it or changes its state (feed, flush, check_stale,
take_changes, reset_alarms, configure, reject, note_seal, reset_state), the arrays copied at the
call. At the end of the session the distinct call sequences are pickled to
``$MONITOR_CAPTURE`` (one per analyser; analysers fed the same are kept once). The result is a
set of recorded streams -- the tests' hostile input, probe, meter, late-block and stream cases --
that can be replayed through any tree's analyser.
"""

from __future__ import annotations

import copy
import hashlib
import os
import pickle
from pathlib import Path
from typing import Any

import numpy as np

#: per analyser (in creation order): [test id, constructor args, [ops]]
_LOG: list[list[Any]] = []
_CURRENT_TEST = [""]
_RECORDED = (
    "feed",
    "flush",
    "check_stale",
    "take_changes",
    "reset_alarms",
    "configure",
    "reject",
    "note_seal",
    "reset_state",
)


def _copied(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.copy()
    if isinstance(value, tuple | list):
        return type(value)(_copied(v) for v in value)
    if isinstance(value, dict):
        return {k: _copied(v) for k, v in value.items()}
    return copy.deepcopy(value)


def _patch() -> None:
    from seal_monitor_pkg.core import analyser

    cls = analyser.SealAnalyser
    init = cls.__init__

    def __init__(self, *args: Any, **kwargs: Any) -> None:  # noqa: N807
        self._capture = None  # set after the constructor's own reset_state
        init(self, *args, **kwargs)
        entry = [_CURRENT_TEST[0], _copied(args), _copied(kwargs), []]
        _LOG.append(entry)
        self._capture = entry[3]

    cls.__init__ = __init__
    for name in _RECORDED:
        original = getattr(cls, name)

        def wrapped(self: Any, *args: Any, _f: Any = original, _n: str = name, **kw: Any) -> Any:
            log = getattr(self, "_capture", None)
            if log is not None:
                log.append((_n, _copied(args), _copied(kw)))
                # a nested call (configure -> reset_state) is the outer call's
                self._capture = None
                try:
                    return _f(self, *args, **kw)
                finally:
                    self._capture = log
            return _f(self, *args, **kw)

        setattr(cls, name, wrapped)


def pytest_configure(config: Any) -> None:
    _patch()


def pytest_runtest_setup(item: Any) -> None:
    _CURRENT_TEST[0] = item.nodeid


def pytest_sessionfinish(session: Any, exitstatus: int) -> None:
    out = os.environ.get("MONITOR_CAPTURE")
    if not out:
        return
    seen: dict[str, int] = {}
    streams = []
    for test, args, kwargs, ops in _LOG:
        if not ops:
            continue
        blob = pickle.dumps((args, kwargs, ops), protocol=5)
        key = hashlib.sha1(blob).hexdigest()
        if key in seen:
            continue
        seen[key] = len(streams)
        streams.append({"test": test, "args": args, "kwargs": kwargs, "ops": ops})
    path = Path(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "wb") as f:
        pickle.dump(streams, f, protocol=5)
    print(f"\nmonitor_capture: {len(streams)} distinct analyser streams -> {path}")
