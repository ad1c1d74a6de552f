"""pytest plugin: the ``seal_rig_scenario`` fixture, for testing your own alarm consumers.

Registered through the ``pytest11`` entry point, so it is active wherever seal_rig is installed.
It imports nothing heavy until a test uses the fixture. A typical test::

    def test_trip_on_error(seal_rig_scenario, tmp_path):
        rig = seal_rig_scenario("heavy_contact")           # nodes up, stream not yet started
        with my_consumer_process(env=rig.env) as consumer:  # your node, on the rig's domain
            rig.wait_until_done(timeout_s=120)              # the scenario plays to its end
            assert consumer.tripped()
        assert rig.truth.contact_onsets                     # the answer key, for your asserts

Everything the fixture started is stopped when the test ends, passed or failed. The monitor stays
up until then, holding its last state (after the scenario's end the simulator goes on at the last
operating point, paced to wall time). See docs/alarm_testing.md.

``seal_rig_catalogue`` plays whole scenarios to their verdicts, several side by side (as
``seal-rig scenario run --jobs N``), for tests of a catalogue of your own::

    def test_my_catalogue(seal_rig_catalogue):
        results = seal_rig_catalogue(["heavy_contact", "probe_stuck", "my/own.yaml"], jobs=2)
        assert all(r.passed for r in results), [r.name for r in results if not r.passed]
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest

from ..interface.contract import LEVEL_NAMES

if TYPE_CHECKING:
    from ..app.scenario import ScenarioResult, ScenarioRun

__all__ = ["ScenarioRig", "Truth", "seal_rig_catalogue", "seal_rig_scenario"]


@dataclass
class Truth:
    """The ground truth of a scenario so far (the answer key: your consumer must not read it).

    ``contact_spans`` and ``contact_onsets`` in data time (s, across simulator restarts);
    ``fault_windows`` as (fault name, start, end); ``records`` one per block.
    """

    contact_spans: list[tuple[float, float]] = field(default_factory=list)
    fault_windows: list[tuple[str, float, float]] = field(default_factory=list)
    records: list[Any] = field(default_factory=list)

    @property
    def contact_onsets(self) -> list[float]:
        """Data times at which contact began."""
        return [a for a, _ in self.contact_spans]

    @property
    def in_contact(self) -> bool:
        """Whether the faces touch in the latest block."""
        return bool(self.records and self.records[-1].contact)


class ScenarioRig:
    """A scenario's rig (simulator, monitor, recorder) on a private ROS domain, for one test."""

    def __init__(self, run: ScenarioRun) -> None:
        self._run = run
        self.scenario = run.scenario
        #: the run's folder: node logs, the bag (``bag/``), parameter files
        self.out_dir: Path = run.out_dir

    # ------------------------------------------------------------------ where it runs
    @property
    def domain_id(self) -> int:
        """The ROS domain the rig runs on (locked against other seal_rig runs)."""
        return self._run.rig.domain_id

    @property
    def env(self) -> dict[str, str]:
        """The environment for your own processes: the rig's domain, localhost discovery."""
        return dict(self._run.rig.env)

    @property
    def bag_dir(self) -> Path:
        """The recorded bag (complete once the fixture is torn down)."""
        return self._run.rig.bag_dir

    # ------------------------------------------------------------------ playing
    def start(self) -> ScenarioRig:
        """Start the scenario's stream (the rig was brought up with it paused)."""
        self._run.begin()
        return self

    def wait_until_done(
        self, timeout_s: float | None = None, progress: Callable[[float], None] | None = None
    ) -> ScenarioRig:
        """Start the stream if needed; return once the scenario's data time has run.

        TimeoutError after ``timeout_s`` (default: generous for the scenario's length).
        """
        self._run.play(timeout_s, progress)
        return self

    def data_time(self) -> float:
        """The scenario's data time so far (s)."""
        return self._run.scenario_time()

    # ------------------------------------------------------------------ what happened
    @property
    def alarms(self) -> list[tuple[float, str, str]]:
        """The monitor's level changes: (data time s, OK/WARN/ERROR/STALE, message).

        From the monitor's alarm history (``seal/alarm_changes``): every change, in order.
        """
        self._run.scenario_time()  # take what arrived
        return [(a.t, a.level_name, a.message) for a in self._run.alarms()]

    @property
    def alarms_missed(self) -> int:
        """Changes of the monitor's alarm history that never reached the rig (0 on a sound rig)."""
        return self._run.rig.alarms_missed()

    @property
    def indicator_changes(self) -> list[tuple[float, str, str, str]]:
        """Each indicator's level changes: (data time s, indicator, OK/WARN/ERROR, message).

        Data times on the monitor's clock (a restarted simulator starts it again at 0).
        """
        rig = self._run.rig
        if rig.listener is None:
            entries = list(rig.indicator_history.entries)
        else:
            with rig.listener.lock:
                entries = list(rig.indicator_history.entries)
        return [
            (e.t, e.values.get("indicator", e.name), LEVEL_NAMES[e.level], e.message)
            for e in entries
        ]

    @property
    def level(self) -> str | None:
        """The monitor's current level name (None before its first status)."""
        self._run.scenario_time()
        lvl = self._run.rig.level
        return None if lvl is None else ("OK", "WARN", "ERROR", "STALE")[lvl]

    @property
    def truth(self) -> Truth:
        """The ground truth so far."""
        from ..core.scenario import contact_spans

        self._run.scenario_time()
        records = list(self._run.truth)
        faults: dict[str, list[float]] = {}
        for r in records:
            for f in r.faults:
                span = faults.setdefault(f, [r.t0, r.t1])
                span[1] = r.t1
        return Truth(
            contact_spans=contact_spans(records),
            fault_windows=[(f, a, b) for f, (a, b) in faults.items()],
            records=records,
        )

    def result(self) -> ScenarioResult:
        """The scenario's own expectations scored on what the monitor did (as ``scenario run``)."""
        return self._run.result()

    def alarm_reset(self) -> tuple[bool, str]:
        """Call the monitor's alarm reset: (accepted, message)."""
        return self._run.rig.alarm_reset()

    def close(self) -> None:
        """Stop every node the rig started (also done by the fixture's teardown)."""
        self._run.stop()


@pytest.fixture
def seal_rig_scenario(tmp_path: Path) -> Iterator[Callable[..., ScenarioRig]]:
    """Factory: ``seal_rig_scenario(NAME_OR_FILE, pace=None, record=True)`` -> a ScenarioRig.

    The rig's nodes are up on a private ROS domain and the stream paused when it returns; the
    stream starts with ``rig.start()`` or ``rig.wait_until_done()``. Every rig is stopped at
    teardown.
    """
    from ..app.scenario import ScenarioRun
    from ..core.scenario import load_scenario

    rigs: list[ScenarioRig] = []

    def factory(
        name_or_path: str | Path,
        pace: float | None = None,
        record: bool = True,
        domain_id: int | None = None,
    ) -> ScenarioRig:
        scenario = load_scenario(name_or_path)
        out = tmp_path / f"seal_rig-{scenario.name}-{len(rigs) + 1}"
        run = ScenarioRun(scenario, out, pace=pace, record=record, domain_id=domain_id)
        rig = ScenarioRig(run)
        rigs.append(rig)  # torn down even if the start fails half way
        run.start()
        return rig

    try:
        yield factory
    finally:
        for rig in reversed(rigs):
            rig.close()


@pytest.fixture
def seal_rig_catalogue(tmp_path: Path) -> Callable[..., list[ScenarioResult]]:
    """Factory: ``seal_rig_catalogue(NAMES_OR_FILES, jobs=None, pace=None, report=False)``.

    Plays the scenarios to their ends, ``jobs`` side by side (default: the number of cores),
    each on its own ROS domain, and returns their results in the order given (the run's folders,
    bags and ``result.json`` under ``tmp_path/seal_rig-catalogue-K``). Every node is stopped
    when it returns; a scenario whose rig fails is a failed result, not an exception.
    """
    from ..app.scenario import run_catalogue

    runs = 0

    def factory(
        names: list[str | Path],
        jobs: int | None = None,
        pace: float | None = None,
        report: bool = False,
    ) -> list[ScenarioResult]:
        nonlocal runs
        runs += 1
        out = tmp_path / f"seal_rig-catalogue-{runs}"
        return run_catalogue(names, out, pace=pace, report=report, jobs=jobs)

    return factory
