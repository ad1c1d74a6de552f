"""Alarm-test scenarios: a seal, a timeline, instrument faults and the expected alarm outcome.

A scenario names a seal, a timeline of operating changes and instrument faults, and the alarm
outcome expected of a monitor (docs/alarm_testing.md). No ROS: the runner in
``seal_sim_pkg.app.scenario`` plays a scenario on the rig; this module reads, validates and
scores one.

A scenario file (``config/scenarios/NAME.yaml``)::

    name: probe_stuck
    description: a proximity probe sticks on a noncontacting seal; no contact alarm
    preset: set1_no_contact            # a preset name or a params file
    set: {probe_noise_std: 5.0e-8}     # simulator parameters over the preset
    monitor: {film_source: probes}     # monitor parameters over config/monitor.yaml
    duration: 6.0                      # rig time (s)
    pace: 4                            # real-time factor (default 4; 0: as fast as possible)
    timeline:
      - {at: 2.0, name: ramp up, set: {shaft_speed: 1500.0}}
      - {at: 3.0, call: alarm_reset}            # a service the runner calls
      - {at: 4.0, call: restart_simulator}      # the runner restarts the simulator process
    faults:
      - {type: stuck, channel: probe_0, at: 1.0, duration: 3.0}
    expect:
      - {never: WARN}                                   # never WARN or worse (while no contact)
      - {alarm: WARN, after: contact_onset, within_revs: 30}
      - {stale: true, after: fault_start, within_s: 2.0, recover_within_s: 3.0}
      - {max_changes_per_min: 6}
      - {final: OK}
      - {never_ok_in_contact: true, grace_revs: 20}   # a fault must not hide a contact
                                    # (grace_s too: whichever ends first; at standstill, grace_s)
      - {reset: refused, at_call: 1}  /  {reset: accepted, at_call: 2}

Everything is validated before anything runs: an unknown key, a parameter the simulator does
not change at run time, a bad fault or expectation is refused with a message naming the file,
the entry and what is allowed. So is what could never happen: a step or a fault starting at or
after the scenario's end, a call after it, a reset expectation of an ``alarm_reset`` call the
timeline does not make, an anchor (``call``, ``fault_start``, ``fault_end``) the timeline and the
faults never give; and a ``name`` that is not a safe folder name (the run's results go to
``DIR/NAME``). A key given twice in a mapping is refused too (``interface.files.load_yaml``).
"""

from __future__ import annotations

import math
import unicodedata
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..interface.contract import LEVEL_CODES, LEVEL_NAMES, OK, STALE, WARN
from ..interface.files import config_dir, load_yaml, preset_path
from ..interface.paramspec import ParameterError
from .instruments import Fault, parse_faults
from .params import (
    CONTROL_PARAMETERS,
    PARAMETER_SPECS,
    SIMULATOR_NODE_SPECS,
    SealParameters,
    load_parameter_file,
)
from .simulation import RUNTIME_SHAFT_SPEED_SPEC

__all__ = [
    "CALLS",
    "SAME_TIME_S",
    "Check",
    "Expectation",
    "Scenario",
    "ScheduleStep",
    "TruthRecord",
    "catalogue",
    "check_scenario_name",
    "contact_spans",
    "false_alarms",
    "load_scenario",
    "parse_schedule",
    "revolutions",
    "scenario_path",
    "score",
    "simulator_timeline",
]

#: a scenario's default real-time factor. The monitor analyses about 3x real time; at 4x it
#: falls behind by at most a few seconds over a scenario, which its 1000-block queues (10 s)
#: hold and the runner waits for. Flat out (0) a stopped shaft is computed so fast that the
#: queues overflow and frames lose blocks.
DEFAULT_PACE = 4.0

#: calls this close (s of data time) are at one time: one hold of the stream, done in the
#: timeline's order
SAME_TIME_S = 1e-9
#: services and actions a scenario's timeline may call (done by the runner, the stream held at
#: the call's data time meanwhile)
CALLS = ("alarm_reset", "restart_simulator", "reset")
#: simulator parameters a timeline may change while the stream runs
RUNTIME_PARAMETERS = (
    *CONTROL_PARAMETERS,
    *(n for n, (_, _, rt) in SIMULATOR_NODE_SPECS.items() if rt),
)


@dataclass(frozen=True)
class ScheduleStep:
    """An operating change the simulator applies at data time ``at`` (s).

    ``hold``: the stream then pauses until resumed (``seal/pause`` false): the scenario runner's
    calls happen at their data times this way, whatever the pace.
    """

    at: float
    name: str
    set: dict[str, Any]
    hold: bool = False


def _check_runtime_value(where: str, name: str, value: Any) -> Any:
    if name not in RUNTIME_PARAMETERS:
        raise ParameterError(
            f"{where}: '{name}' cannot change while the stream runs; run-time parameters: "
            + ", ".join(RUNTIME_PARAMETERS)
        )
    if isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    if name == "shaft_speed":
        RUNTIME_SHAFT_SPEED_SPEC.check(name, value)
    elif name in PARAMETER_SPECS:
        PARAMETER_SPECS[name].check(name, value)
    else:
        SIMULATOR_NODE_SPECS[name][0].check(name, value)
    return value


def parse_schedule(specs: Sequence[Mapping[str, Any]] | None) -> list[ScheduleStep]:
    """Validate a schedule of operating changes ([{at, name, set: {param: value}}, ...])."""
    out: list[ScheduleStep] = []
    for i, raw in enumerate(specs or []):
        where = f"schedule step {i + 1}"
        if not isinstance(raw, Mapping) or not isinstance(raw.get("set", {}), Mapping):
            raise ParameterError(f"{where}: {raw!r} must be a mapping with 'at' and 'set: {{...}}'")
        if "set" not in raw and not raw.get("hold"):
            raise ParameterError(f"{where}: {raw!r} needs 'set: {{...}}' (or 'hold: true')")
        unknown = sorted(set(raw) - {"at", "name", "set", "hold"})
        if unknown:
            raise ParameterError(f"{where}: unknown key(s) {', '.join(unknown)}")
        at = raw.get("at")
        if isinstance(at, bool) or not isinstance(at, (int, float)) or not 0.0 <= float(at) < 1e7:
            raise ParameterError(f"{where}: 'at' = {at!r} must be a data time in [0, 1e7) s")
        hold = raw.get("hold", False)
        if not isinstance(hold, bool):
            raise ParameterError(f"{where}: 'hold' = {hold!r} must be true or false")
        values = {
            str(k): _check_runtime_value(where, str(k), v) for k, v in raw.get("set", {}).items()
        }
        out.append(ScheduleStep(float(at), str(raw.get("name", f"step {i + 1}")), values, hold))
    return sorted(out, key=lambda s: s.at)


# ---------------------------------------------------------------------- expectations
ANCHORS = ("start", "contact_onset", "contact_end", "fault_start", "fault_end", "call")


@dataclass(frozen=True)
class Expectation:
    """One checkable expectation of a scenario (see the module docstring)."""

    #: never, alarm, stale, max_changes_per_min, final, reset, no_alarm_without_contact,
    #: never_ok_in_contact
    kind: str
    level: int = OK
    after: str = "start"
    within_s: float | None = None
    within_revs: float | None = None
    recover_within_s: float | None = None
    count: float = 0.0
    call_index: int = 0
    accepted: bool = True
    text: str = ""

    def describe(self) -> str:
        """The expectation as its file states it."""
        return self.text


def _parse_expectation(where: str, raw: Any) -> Expectation:
    if not isinstance(raw, Mapping) or not raw:
        raise ParameterError(f"{where}: {raw!r} is not an expectation mapping")
    text = yaml.safe_dump(dict(raw), default_flow_style=True, width=200).strip()

    def level(value: Any) -> int:
        if value not in LEVEL_CODES:
            raise ParameterError(
                f"{where}: level {value!r} must be one of {', '.join(LEVEL_CODES)}"
            )
        return LEVEL_CODES[value]

    def number(key: str, low: float = 0.0) -> float | None:
        v = raw.get(key)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not low <= float(v) < 1e7:
            raise ParameterError(f"{where}: '{key}' = {v!r} must be a number >= {low:g}")
        return float(v)

    after = raw.get("after", "start")
    if after not in ANCHORS:
        raise ParameterError(f"{where}: 'after' = {after!r} must be one of {', '.join(ANCHORS)}")
    keys = set(raw)
    if "never" in raw:
        allowed = {"never", "after", "within_s"}
        exp = Expectation("never", level(raw["never"]), after, number("within_s"), text=text)
    elif "no_alarm_without_contact" in raw:
        allowed = {"no_alarm_without_contact"}
        exp = Expectation("no_alarm_without_contact", WARN, text=text)
    elif "alarm" in raw:
        allowed = {"alarm", "after", "within_s", "within_revs"}
        exp = Expectation(
            "alarm",
            level(raw["alarm"]),
            after,
            number("within_s"),
            number("within_revs"),
            text=text,
        )
        if exp.within_s is None and exp.within_revs is None:
            raise ParameterError(f"{where}: an alarm expectation needs within_s or within_revs")
    elif "stale" in raw:
        allowed = {"stale", "after", "within_s", "recover_within_s"}
        exp = Expectation(
            "stale",
            STALE,
            after,
            number("within_s"),
            recover_within_s=number("recover_within_s"),
            text=text,
        )
        if exp.within_s is None:
            raise ParameterError(f"{where}: a stale expectation needs within_s")
    elif "never_ok_in_contact" in raw:
        allowed = {"never_ok_in_contact", "grace_revs", "grace_s"}
        exp = Expectation(
            "never_ok_in_contact",
            WARN,
            within_s=number("grace_s") or 0.0,
            within_revs=number("grace_revs") or 0.0,
            text=text,
        )
    elif "max_changes_per_min" in raw:
        allowed = {"max_changes_per_min"}
        exp = Expectation(
            "max_changes_per_min", count=number("max_changes_per_min") or 0.0, text=text
        )
    elif "final" in raw:
        allowed = {"final"}
        exp = Expectation("final", level(raw["final"]), text=text)
    elif "reset" in raw:
        allowed = {"reset", "at_call"}
        if raw["reset"] not in ("accepted", "refused"):
            raise ParameterError(f"{where}: 'reset' must be accepted or refused")
        call = raw.get("at_call", 1)
        if isinstance(call, bool) or not isinstance(call, int) or call < 1:
            raise ParameterError(f"{where}: 'at_call' = {call!r} must be 1, 2, ...")
        exp = Expectation("reset", call_index=call, accepted=raw["reset"] == "accepted", text=text)
    else:
        raise ParameterError(
            f"{where}: {text} is not an expectation: never, alarm, stale, max_changes_per_min, "
            "final, reset, no_alarm_without_contact or never_ok_in_contact"
        )
    unknown = sorted(keys - allowed)
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(unknown)} in {text}")
    return exp


# ---------------------------------------------------------------------- the scenario
@dataclass(frozen=True)
class Call:
    """A service call or action of the runner at data time ``at``."""

    at: float
    call: str


@dataclass
class Scenario:
    """A validated scenario."""

    name: str
    description: str
    preset: str
    path: Path
    duration_s: float
    pace: float = DEFAULT_PACE
    set: dict[str, Any] = field(default_factory=dict)
    monitor: dict[str, Any] = field(default_factory=dict)
    schedule: list[ScheduleStep] = field(default_factory=list)
    calls: list[Call] = field(default_factory=list)
    faults: list[Fault] = field(default_factory=list)
    fault_specs: list[dict[str, Any]] = field(default_factory=list)
    expect: list[Expectation] = field(default_factory=list)


_SCENARIO_KEYS = {
    "name",
    "description",
    "preset",
    "set",
    "monitor",
    "duration",
    "pace",
    "timeline",
    "faults",
    "expect",
}


def catalogue_dir() -> Path:
    """Folder of the shipped scenarios."""
    return config_dir() / "scenarios"


def catalogue() -> list[Path]:
    """The shipped scenario files, by name."""
    return sorted(catalogue_dir().glob("*.yaml"))


def scenario_path(name_or_path: str | Path) -> Path:
    """A scenario file: an existing path, or the name of one in the catalogue.

    Something that looks like a path (a folder in it, or ending in ``.yaml``) must be an
    existing file: a missing ``/some/dir/heavy_contact.yaml`` is refused, never taken for the
    catalogue's ``heavy_contact``.
    """
    text = str(name_or_path)
    p = Path(name_or_path)
    if p.is_file():
        return p
    looks_like_path = (
        isinstance(name_or_path, Path) or "/" in text or "\\" in text or text.endswith(".yaml")
    )
    if looks_like_path:
        if p.exists():
            raise ParameterError(f"scenario file '{text}' is not a file")
        stem = p.name.removesuffix(".yaml")
        hint = (
            f"; the catalogue's scenario is named without a folder or .yaml: {stem}"
            if (catalogue_dir() / f"{stem}.yaml").is_file()
            else ""
        )
        raise ParameterError(f"scenario file '{text}' does not exist{hint}")
    cand = catalogue_dir() / f"{text}.yaml"
    if cand.is_file():
        return cand
    names = ", ".join(f.stem for f in catalogue())
    raise ParameterError(f"scenario '{text}' is neither a file nor in the catalogue: {names}")


#: the longest scenario name (bytes of UTF-8): a folder name of most file systems
NAME_MAX_BYTES = 255


def check_scenario_name(where: str, name: object) -> str:
    r"""``name`` if it is safe as the folder ``DIR/NAME`` of a run, else :class:`ParameterError`.

    Safe: a non-empty text of at most 255 bytes, not ``.`` or ``..``, without a path separator
    (``/``, ``\``), control characters or spaces at either end.
    """
    allowed = (
        "a scenario name is a folder name: not empty, not '.' or '..', no '/' or '\\', no "
        f"control characters, no spaces at either end, at most {NAME_MAX_BYTES} bytes"
    )
    if isinstance(name, bool) or not isinstance(name, (str, int)):
        raise ParameterError(f"{where}: 'name' = {name!r} must be a text; {allowed}")
    text = str(name)
    bad = (
        not text.strip()
        or text in (".", "..")
        or "/" in text
        or "\\" in text
        or text != text.strip()
        or any(unicodedata.category(ch) == "Cc" for ch in text)
        or len(text.encode("utf-8", "surrogateescape")) > NAME_MAX_BYTES
    )
    if bad:
        raise ParameterError(f"{where}: 'name' = {text!r} is not allowed; {allowed}")
    return text


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Read and validate a scenario (see the module docstring)."""
    path = scenario_path(name_or_path)
    where = f"scenario '{path.name}'"
    doc = load_yaml(path, "scenario")
    if not isinstance(doc, Mapping):
        raise ParameterError(f"{where} must be a mapping of {', '.join(sorted(_SCENARIO_KEYS))}")
    unknown = sorted(set(doc) - _SCENARIO_KEYS)
    if unknown:
        raise ParameterError(f"{where}: unknown key(s) {', '.join(unknown)}")
    for key in ("preset", "duration", "expect"):
        if key not in doc:
            raise ParameterError(f"{where}: '{key}' is required")
    name = check_scenario_name(where, doc.get("name", path.stem))
    duration = doc["duration"]
    if (
        isinstance(duration, bool)
        or not isinstance(duration, (int, float))
        or not 0 < duration <= 3600
    ):
        raise ParameterError(
            f"{where}: 'duration' = {duration!r} must be in (0, 3600] s of rig time"
        )
    pace = doc.get("pace", DEFAULT_PACE)
    if isinstance(pace, bool) or not isinstance(pace, (int, float)) or not 0 <= pace <= 100:
        raise ParameterError(f"{where}: 'pace' = {pace!r} must be a real-time factor in [0, 100]")
    overrides = dict(doc.get("set") or {})
    node_names = set(SIMULATOR_NODE_SPECS)
    values = load_parameter_file(preset_path(str(doc["preset"])))
    values.update({k: v for k, v in overrides.items() if k in PARAMETER_SPECS})
    bad = sorted(k for k in overrides if k not in PARAMETER_SPECS and k not in node_names)
    if bad:
        raise ParameterError(f"{where}: unknown simulator parameter(s) {', '.join(bad)} in 'set'")
    try:
        SealParameters.from_mapping(values)
        for k, v in overrides.items():
            if k in node_names:
                SIMULATOR_NODE_SPECS[k][0].check(k, float(v) if isinstance(v, int) else v)
    except ParameterError as exc:
        raise ParameterError(f"{where}: {exc}") from None
    schedule_specs, calls = [], []
    for i, entry in enumerate(doc.get("timeline") or []):
        if isinstance(entry, Mapping) and "call" in entry:
            if entry["call"] not in CALLS or set(entry) - {"at", "call"}:
                raise ParameterError(
                    f"{where}: timeline entry {i + 1} {entry!r}: call must be one of "
                    + ", ".join(CALLS)
                )
            at = entry.get("at")
            if isinstance(at, bool) or not isinstance(at, (int, float)) or not 0 <= at < 1e7:
                raise ParameterError(
                    f"{where}: timeline entry {i + 1}: 'at' = {at!r} is not a time"
                )
            calls.append(Call(float(at), str(entry["call"])))
        else:
            schedule_specs.append(entry)
    try:
        schedule = parse_schedule(schedule_specs)
        fault_specs = [dict(f) for f in (doc.get("faults") or [])]
        faults = parse_faults(fault_specs)
    except (ParameterError, TypeError, ValueError) as exc:
        raise ParameterError(f"{where}: {exc}") from None
    expect_raw = doc["expect"]
    if not isinstance(expect_raw, list) or not expect_raw:
        raise ParameterError(f"{where}: 'expect' must list at least one expectation")
    expect = [
        _parse_expectation(f"{where}: expectation {i + 1}", e) for i, e in enumerate(expect_raw)
    ]
    _check_reachable(where, float(duration), doc.get("timeline") or [], faults)
    _check_expectations_reachable(where, expect, calls, faults, float(duration))
    monitor = dict(doc.get("monitor") or {})
    return Scenario(
        name=name,
        description=str(doc.get("description", "")).strip(),
        preset=str(doc["preset"]),
        path=path,
        duration_s=float(duration),
        pace=float(pace),
        set=overrides,
        monitor=monitor,
        schedule=schedule,
        calls=sorted(calls, key=lambda c: c.at),
        faults=faults,
        fault_specs=fault_specs,
        expect=expect,
    )


def _check_reachable(
    where: str, duration: float, timeline: Sequence[Any], faults: Sequence[Fault]
) -> None:
    """Refuse steps and faults starting at or after the scenario's end, calls after it."""
    end = f"the scenario's end (duration {duration:g} s)"
    for i, entry in enumerate(timeline):
        at = entry.get("at") if isinstance(entry, Mapping) else None
        if not isinstance(at, (int, float)) or isinstance(at, bool):
            continue
        is_call = isinstance(entry, Mapping) and "call" in entry
        if (at > duration) if is_call else (at >= duration):
            what = f"call {entry['call']}" if is_call else "the step"
            allowed = f"[0, {duration:g}]" if is_call else f"[0, {duration:g})"
            raise ParameterError(
                f"{where}: timeline entry {i + 1}: 'at' = {at!r} s is after {end}: {what} "
                f"would never happen; allowed: {allowed} s"
            )
    for i, f in enumerate(faults):
        if f.at >= duration:
            raise ParameterError(
                f"{where}: fault {i + 1} ({f.name}): 'at' = {f.at:g} s is at or after {end}: "
                f"it would never be applied; allowed: [0, {duration:g}) s"
            )


def _check_expectations_reachable(
    where: str,
    expect: Sequence[Expectation],
    calls: Sequence[Call],
    faults: Sequence[Fault],
    duration: float,
) -> None:
    """Refuse expectations of a call, a fault or a fault's end the scenario never gives."""
    resets = sum(c.call == "alarm_reset" for c in calls)
    ends = [f.end for f in faults]
    for i, e in enumerate(expect):
        here = f"{where}: expectation {i + 1} {e.text}"
        if e.kind == "reset" and e.call_index > resets:
            allowed = f"1 to {resets}" if resets else "none (add {at: T, call: alarm_reset})"
            raise ParameterError(
                f"{here}: 'at_call' = {e.call_index} but the timeline calls alarm_reset "
                f"{resets} time(s); allowed: {allowed}"
            )
        if e.kind not in ("never", "alarm", "stale"):
            continue
        if e.after == "call" and not calls:
            raise ParameterError(
                f"{here}: 'after' = call but the timeline makes no call; add one or choose "
                f"another anchor: {', '.join(a for a in ANCHORS if a != 'call')}"
            )
        if e.after == "fault_start" and not faults:
            raise ParameterError(f"{here}: 'after' = fault_start but the scenario has no faults")
        if e.after == "fault_end" and not any(t < duration for t in ends):
            raise ParameterError(
                f"{here}: 'after' = fault_end but no fault ends before the scenario's end "
                f"(duration {duration:g} s)"
            )


def simulator_timeline(
    scenario: Scenario, offset: float = 0.0
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The simulator's ``schedule`` and ``instrument_faults`` for the scenario from ``offset`` on.

    Steps are the timeline's operating changes plus a ``hold`` at every call time (the runner
    does the calls of that time in the timeline's order, then resumes the stream). A restarted
    simulator's data time starts at 0: what is left of the timeline and of the faults (from
    scenario time ``offset``) is shifted onto its clock.
    """
    steps: list[dict[str, Any]] = [
        {"at": st.at - offset, "name": st.name, "set": st.set}
        for st in scenario.schedule
        if st.at >= offset - 1e-9
    ]
    # one hold for the calls at one data time: the runner does them in order, then resumes once
    # (calls within SAME_TIME_S of the first of a group are at its time, as the runner takes them)
    holds: list[tuple[float, list[str]]] = []
    for c in sorted(scenario.calls, key=lambda c: c.at):
        if c.at <= offset + SAME_TIME_S:
            continue
        if holds and c.at <= holds[-1][0] + SAME_TIME_S:
            holds[-1][1].append(c.call)
        else:
            holds.append((c.at, [c.call]))
    steps += [
        {"at": at - offset, "name": f"call {', '.join(names)}", "hold": True} for at, names in holds
    ]
    steps.sort(key=lambda st: float(st["at"]))
    faults = []
    for spec in scenario.fault_specs:
        f = dict(spec)
        at, dur = float(f.get("at", 0.0)), f.get("duration")
        end = math.inf if dur is None else at + float(dur)
        if end <= offset:
            continue
        f["at"] = max(at - offset, 0.0)
        if dur is not None:
            f["duration"] = end - offset - f["at"]
        faults.append(f)
    return steps, faults


# ---------------------------------------------------------------------- scoring
@dataclass(frozen=True)
class TruthRecord:
    """One block of ground truth: what the model says (data time span, contact, faults)."""

    t0: float
    t1: float
    contact: bool
    h_min_over_sigma: float
    f_z_max_N: float
    faults: tuple[str, ...]
    step: str
    shaft_speed: float


@dataclass
class Check:
    """An expectation with its measured outcome."""

    expectation: str
    passed: bool
    measured: dict[str, Any]
    why: str = ""


def _spans(
    truth: Sequence[TruthRecord], on: Callable[[TruthRecord], bool]
) -> list[tuple[float, float]]:
    """Data-time spans (start, end) of consecutive truth records for which ``on`` holds."""
    spans: list[tuple[float, float]] = []
    start = None
    for rec in truth:
        if on(rec) and start is None:
            start = rec.t0
        elif not on(rec) and start is not None:
            spans.append((start, rec.t0))
            start = None
    if start is not None:
        spans.append((start, truth[-1].t1))
    return spans


def contact_spans(truth: Sequence[TruthRecord]) -> list[tuple[float, float]]:
    """Data-time spans (start, end) in which the truth says the faces touch."""
    return _spans(truth, lambda rec: bool(rec.contact))


def _fault_windows(truth: Sequence[TruthRecord]) -> list[tuple[float, float]]:
    return _spans(truth, lambda rec: bool(rec.faults))


def revolutions(truth: Sequence[TruthRecord], t0: float, t1: float) -> float:
    """Shaft revolutions between data times t0 and t1 (from the truth's speed)."""
    total = 0.0
    for rec in truth:
        a, b = max(rec.t0, t0), min(rec.t1, t1)
        if b > a:
            total += (b - a) * rec.shaft_speed / (2.0 * math.pi)
    return total


#: a STALE raised on silence is stamped with the last data before it: up to this much (s) before
#: the fault that silenced the stream
STALE_STAMP_TOLERANCE_S = 0.05

#: an alarm this long (s) after a contact ended is the monitor's off-delay, not a false alarm
FALSE_ALARM_GRACE_S = 3.0


def false_alarms(
    alarms: Sequence[tuple[float, int, str]], contacts: Sequence[tuple[float, float]]
) -> list[tuple[float, int, str]]:
    """WARN/ERROR changes with no contact in the truth around them (the off-delay excepted)."""
    return [
        (t, lvl, m)
        for t, lvl, m in alarms
        if lvl in (1, 2) and not any(a - 0.05 <= t <= b + FALSE_ALARM_GRACE_S for a, b in contacts)
    ]


def _after_revs(truth: Sequence[TruthRecord], t0: float, revs: float) -> float:
    """The data time ``revs`` shaft revolutions after ``t0`` (the end of the truth at most)."""
    done = 0.0
    for rec in truth:
        a = max(rec.t0, t0)
        if rec.t1 <= a:
            continue
        per_s = rec.shaft_speed / (2.0 * math.pi)
        span = (rec.t1 - a) * per_s
        if per_s > 0 and done + span >= revs:
            return a + (revs - done) / per_s
        done += span
    return truth[-1].t1 if truth else t0


def level_at(alarms: Sequence[tuple[float, int, str]], t: float) -> int:
    """The monitor's level at data time ``t`` (STALE before its first report)."""
    level = STALE
    for ta, lvl, _ in alarms:
        if ta > t:
            break
        level = lvl
    return level


def _check(
    e: Expectation,
    anchor: float,
    alarms: Sequence[tuple[float, int, str]],
    truth: Sequence[TruthRecord],
    contacts: list[tuple[float, float]],
    anchors: dict[str, float | None],
    reset_answers: Sequence[bool],
    t_end: float,
) -> Check:
    measured: dict[str, Any] = {}
    passed, why = True, ""
    if e.kind == "never":
        t_to = t_end if e.within_s is None else anchor + e.within_s
        bad = [
            (t, lvl, m)
            for t, lvl, m in alarms
            if anchor <= t <= t_to and lvl >= e.level and lvl != STALE
        ]
        measured = {"violations": len(bad), "first_s": bad[0][0] if bad else None}
        passed = not bad
        if bad:
            why = f"{LEVEL_NAMES[bad[0][1]]} at t = {bad[0][0]:.3f} s: {bad[0][2]}"
    elif e.kind == "no_alarm_without_contact":
        # an alarm is false when the truth shows no contact around it (3 s: the off-delay)
        bad = false_alarms(alarms, contacts)
        measured = {"false_alarms": len(bad)}
        passed = not bad
        if bad:
            why = f"{LEVEL_NAMES[bad[0][1]]} at t = {bad[0][0]:.3f} s without contact: {bad[0][2]}"
    elif e.kind == "never_ok_in_contact":
        # in contact (past the grace after its onset: revolutions, or seconds when the shaft
        # stands still) the level must be WARN, ERROR or STALE
        ok_times: list[float] = []
        for a, b in contacts:
            t_from = min(_after_revs(truth, a, e.within_revs or 0.0), a + (e.within_s or math.inf))
            if not e.within_revs:
                t_from = a + (e.within_s or 0.0)
            if t_from >= b:
                continue
            if level_at(alarms, t_from) == OK:
                ok_times.append(t_from)
            ok_times += [t for t, lvl, _ in alarms if t_from < t < b and lvl == OK]
        measured = {"ok_in_contact": len(ok_times)}
        passed = not ok_times
        if ok_times:
            why = f"OK at t = {ok_times[0]:.3f} s while the faces touch"
    elif e.kind == "alarm":
        hit = next(
            ((t, lvl) for t, lvl, _ in alarms if t >= anchor - 1e-9 and e.level <= lvl < STALE),
            None,
        )
        if hit is None:
            passed, why = False, f"no {LEVEL_NAMES[e.level]} or worse after {e.after}"
            measured = {"latency_s": None, "latency_revs": None}
        else:
            lat_s, lat_r = hit[0] - anchor, revolutions(truth, anchor, hit[0])
            measured = {"latency_s": lat_s, "latency_revs": lat_r, "level": LEVEL_NAMES[hit[1]]}
            if e.within_s is not None and lat_s > e.within_s:
                passed, why = False, f"{lat_s:.3f} s after {e.after} (limit {e.within_s:g} s)"
            if e.within_revs is not None and lat_r > e.within_revs:
                passed, why = False, f"{lat_r:.1f} rev after {e.after} (limit {e.within_revs:g})"
    elif e.kind == "stale":
        # a STALE on silence carries the data time of the last frame before it: a frame early
        hit_t = next(
            (t for t, lvl, _ in alarms if t >= anchor - STALE_STAMP_TOLERANCE_S and lvl == STALE),
            None,
        )
        measured = {"stale_after_s": None if hit_t is None else hit_t - anchor}
        if hit_t is None or e.within_s is None or hit_t - anchor > e.within_s:
            passed, why = False, f"no STALE within {e.within_s} s after {e.after}"
        elif e.recover_within_s is not None:
            end = anchors.get("fault_end") if e.after == "fault_start" else hit_t
            ok_t = (
                None
                if end is None
                else next(
                    (
                        t
                        for t, lvl, _ in alarms
                        if t >= max(end - STALE_STAMP_TOLERANCE_S, hit_t) and lvl == OK
                    ),
                    None,
                )
            )
            measured["recovered_after_s"] = (
                None if ok_t is None or end is None else max(ok_t - end, 0.0)
            )
            if ok_t is None or end is None or ok_t - end > e.recover_within_s:
                passed, why = False, f"not back to OK within {e.recover_within_s:g} s"
    elif e.kind == "max_changes_per_min":
        changes = max(len(alarms) - 1, 0)
        minutes = max((t_end - truth[0].t0) / 60.0, 1.0 / 60.0)
        rate = changes / minutes
        measured = {"changes": changes, "per_min": rate}
        passed = rate <= e.count
        if not passed:
            why = f"{rate:.1f} level changes per minute (limit {e.count:g})"
    elif e.kind == "final":
        final = level_at(alarms, t_end)
        measured = {"final": LEVEL_NAMES[final]}
        passed = final == e.level
        if not passed:
            why = f"ended {LEVEL_NAMES[final]}"
    elif e.kind == "reset":
        i = e.call_index - 1
        answer = reset_answers[i] if i < len(reset_answers) else None
        measured = {"answer": None if answer is None else ("accepted" if answer else "refused")}
        passed = answer is not None and answer == e.accepted
        if not passed:
            why = f"alarm_reset {e.call_index} was {measured['answer']}"
    return Check(e.describe(), passed, measured, why)


def score(
    scenario: Scenario,
    alarms: Sequence[tuple[float, int, str]],
    truth: Sequence[TruthRecord],
    reset_answers: Sequence[bool] = (),
    call_times: Sequence[float] = (),
) -> list[Check]:
    """Check every expectation of ``scenario``; returns one :class:`Check` per expectation.

    ``alarms``: the monitor's level changes as (data time, level code, message); ``truth``: the
    ground truth; ``reset_answers``: whether each alarm_reset call of the timeline was accepted.
    """
    out: list[Check] = []
    if not truth:
        return [
            Check(e.describe(), False, {}, "no ground truth was received") for e in scenario.expect
        ]
    t_end = truth[-1].t1
    contacts = contact_spans(truth)
    faults = _fault_windows(truth)
    anchors: dict[str, float | None] = {
        "start": truth[0].t0,
        "contact_onset": contacts[0][0] if contacts else None,
        "contact_end": contacts[-1][1] if contacts and contacts[-1][1] < t_end else None,
        "fault_start": faults[0][0] if faults else None,
        "fault_end": faults[0][1] if faults and faults[0][1] < t_end else None,
        "call": call_times[0] if call_times else None,
    }

    def in_contact(t: float) -> bool:
        return any(a <= t < b for a, b in contacts)

    for e in scenario.expect:
        anchor_or_none = anchors.get(e.after)
        if e.kind in ("never", "alarm", "stale") and anchor_or_none is None:
            out.append(Check(e.describe(), False, {}, f"the anchor '{e.after}' never happened"))
            continue
        anchor = float(anchor_or_none) if anchor_or_none is not None else truth[0].t0
        out.append(_check(e, anchor, alarms, truth, contacts, anchors, reset_answers, t_end))
    return out
