"""Design sweeps on Dask distributed: spec, cases, runs on a cluster, records in Parquet.

``seal-rig sweep SPEC.yaml --out DIR [--workers N | --scheduler ADDRESS]`` (docs/sweeps.md):

* the spec (YAML) names a base (preset or parameter file), fixed overrides, and either axes
  (a grid over their product) or a quasi-random sample (Sobol or Latin hypercube,
  ``scipy.stats.qmc``); :func:`load_spec` reads it and :meth:`SweepSpec.cases` validates every
  case (its parameters through the ``ParamSpec`` checks and the balance radius) before anything
  runs, naming the case, the parameter, the value and the range;
* a case is the base with its overrides -> :class:`SealParameters` -> :func:`summary_of_run`
  (what ``seal-rig simulate`` writes to summary.json) -> one flat record: every parameter as a
  column of its own name, every summary figure with nested keys joined by dots
  (``h_min_over_C0.min``, ``spectrum_peaks.0.order``), the regime, status, wall time, worker;
* cases run on Dask distributed: an embedded ``LocalCluster`` (one single-threaded worker
  process per core by default) or an existing scheduler; numba's kernels are compiled once in
  this process and every worker warms its cache (one worker at a time per host, a file lock)
  before cases start (:func:`warm_up`);
* records are written as cases finish, in small Parquet parts renamed into place under
  ``DIR/parts/`` (a killed sweep loses at most the cases of the last few seconds); a re-run with
  the same command reads the parts and skips every recorded case; a failing case is recorded
  with its status and the others go on; a damaged part (truncated, not Parquet, without the
  record columns) is named and skipped by the readers, and moved to ``DIR/parts/damaged/`` by a
  re-run, which runs its cases again;
* a sweep has at most ``max_cases`` cases (:data:`DEFAULT_MAX_CASES`, ``--max-cases``), checked
  from the axes' lengths or the sample's ``n`` before any value is made: a spec of 10^8 cases is
  refused at once, not after it has filled the memory. :func:`estimate_cost` says what a sweep
  will cost before it starts.

Dask, distributed and pyarrow are imported only where they are used, so the rest of
``seal-rig`` runs without them (``pip install seal_rig[sweep]``).
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import socket
import sys
import tempfile
import time
import warnings
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, TextIO

import numpy as np
import yaml

from ..core.analysis import REGIMES
from ..core.params import PARAMETER_SPECS, SealParameters, derive, load_parameter_file
from ..interface.files import load_yaml, preset_path
from ..interface.paramspec import ParameterError
from .runs import summary_of_run

if TYPE_CHECKING:
    import pyarrow as pa

__all__ = [
    "DEFAULT_MAX_CASES",
    "Case",
    "CostEstimate",
    "SpecError",
    "SweepPartWarning",
    "SweepReport",
    "SweepSpec",
    "estimate_cost",
    "flatten_summary",
    "load_spec",
    "parse_spec",
    "read_records",
    "run_case",
    "run_sweep",
    "warm_up",
]

SPEC_KEYS = ("base", "tau_end", "fidelity", "set", "axes", "sample")
SAMPLE_KEYS = ("method", "n", "bounds", "seed")
SAMPLE_METHODS = ("sobol", "lhs")
#: engine errors (not the solver's): a re-run tries these cases again
ERROR_PREFIX = "error:"
#: seconds between two Parquet parts while cases finish
FLUSH_SECONDS = 2.0
PARTS_DIR = "parts"
#: where a re-run moves the damaged parts it found (inside PARTS_DIR, not read as records)
DAMAGED_DIR = "damaged"
#: the columns every record part holds (a part without them is not one of a sweep's)
RECORD_COLUMNS = ("case_key", "case_index", "status")
#: the most cases a sweep may have unless raised (``--max-cases``): 100,000 cases of set 1 at
#: tau_end 3000 are about 30 core-hours and 1 GB of records (docs/performance.md)
DEFAULT_MAX_CASES = 100_000
#: Dask settings of the cluster ``seal-rig sweep`` starts (docs/performance.md, "Design
#: sweeps"): a case is one long single-threaded computation, so the worker's statistical profiler
#: (a thread taking the GIL every 10 ms to walk the case's stack), the event-loop health tick
#: every 20 ms (in the worker and in this process, which holds the nanny and the scheduler), the
#: memory monitor every 100 ms and the system monitor every 500 ms only take CPU and the GIL from
#: the cases: idle, they cost 7 % of a core for one worker, 0.9 % with these settings. The
#: nanny's ``MALLOC_TRIM_THRESHOLD_`` is left out: it fixes glibc's mmap threshold at 128 KiB,
#: a plain process adapts it. ``OMP_NUM_THREADS`` and the like stay 1 (Dask's default): a
#: worker is one core; the kernels use no thread pool of their own (numba without ``parallel``).
#: A cluster given by address runs with its own settings (docs/sweeps.md says how to set these).
WORKER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "10s",
    "distributed.admin.system-monitor.disk": False,
    # workers forked from this process once numba's kernels are loaded here (warm_up) start in
    # 0.1 s of CPU each; spawned, each imports distributed, numpy, numba and loads the kernels
    # again (2 s of CPU each). Linux only: elsewhere fork is unsafe (macOS) or missing.
    "distributed.worker.multiprocessing-method": "fork" if sys.platform == "linux" else "spawn",
    "distributed.nanny.pre-spawn-environ": {
        "OMP_NUM_THREADS": 1,
        "MKL_NUM_THREADS": 1,
        "OPENBLAS_NUM_THREADS": 1,
    },
}


class SpecError(ParameterError):
    """A sweep spec or one of its cases is invalid (the message names what and where)."""


class SweepPartWarning(UserWarning):
    """A record part that cannot be read was skipped (its name and why)."""


@dataclass(frozen=True)
class Case:
    """One case of a sweep: its position, its key (a hash of every parameter) and values."""

    index: int
    key: str
    overrides: dict[str, Any]  #: the values the axes or the sample set
    values: dict[str, Any]  #: every parameter of the case


@dataclass(frozen=True)
class SweepSpec:
    """A parsed sweep spec (docs/sweeps.md)."""

    base: str
    base_values: dict[str, Any]
    fixed: dict[str, Any]
    axes: dict[str, list[Any]] = field(default_factory=dict)
    sample: dict[str, Any] | None = None
    source: dict[str, Any] = field(default_factory=dict)

    @property
    def varied(self) -> list[str]:
        """Names of the parameters the cases vary."""
        if self.sample is not None:
            return list(self.sample["bounds"])
        return list(self.axes)

    def points(self) -> list[dict[str, Any]]:
        """The overrides of every case, in order (grid: last axis fastest)."""
        if self.sample is not None:
            return _sample_points(self.sample)
        names = list(self.axes)
        return [
            dict(zip(names, combo, strict=True)) for combo in itertools.product(*self.axes.values())
        ]

    def base_parameters(self) -> SealParameters:
        """The base with the fixed overrides (validated)."""
        return SealParameters.from_mapping({**self.base_values, **self.fixed})

    def count(self) -> int:
        """The number of points (grid: the product of the axes' lengths; sample: n)."""
        if self.sample is not None:
            return int(self.sample["n"])
        return math.prod(len(v) for v in self.axes.values())

    def cases(self) -> list[Case]:
        """Every case, validated; :class:`SpecError` naming the first bad case, nothing run.

        A sample point equal to an earlier one (integer parameters are rounded) is left out:
        the same case is not run twice. A grid has no such points (repeated axis values are
        refused by :func:`parse_spec`).
        """
        out = []
        seen: set[str] = set()
        for i, over in enumerate(self.points()):
            values = {**self.base_values, **self.fixed, **over}
            try:
                p = SealParameters.from_mapping(values)
                derive(p)  # the balance radius must lie on the dam
            except ParameterError as exc:
                raise SpecError(f"case {i} ({_describe(over)}): {exc}") from None
            full = p.as_dict()
            key = hashlib.sha256(json.dumps(full, sort_keys=True).encode()).hexdigest()[:16]
            if key in seen:
                continue
            seen.add(key)
            out.append(Case(i, key, over, full))
        return out


def _describe(over: Mapping[str, Any]) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in over.items()) or "the base"


def _fail(msg: str) -> SpecError:
    return SpecError(f"sweep spec: {msg}")


def _check_name(name: object, where: str) -> str:
    if not isinstance(name, str) or name not in PARAMETER_SPECS:
        raise _fail(f"unknown parameter {name!r} in {where}; see docs/parameters.md")
    return name


def _number(value: object, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _fail(f"{where} = {value!r} is not a finite number")
    return float(value)


def _too_many(what: str, n: int, max_cases: int) -> SpecError:
    return _fail(
        f"{what} = {n:,} cases is more than the limit of {max_cases:,}; allowed: at most "
        f"{max_cases:,} (use fewer values, or raise the limit with --max-cases N)"
    )


def _no_repeats(where: str, values: list[Any]) -> list[Any]:
    """``values`` if no value comes twice (the same case would run again), else SpecError."""
    seen: dict[Any, int] = {}
    for i, v in enumerate(values):
        key = repr(v) if isinstance(v, (list, dict)) else v
        if key in seen:
            raise _fail(
                f"{where}: value {v!r} (number {i + 1}) repeats value number {seen[key] + 1}: "
                "the same cases would run twice; give each value once"
            )
        seen[key] = i
    return values


def _axis_values(name: str, raw: object, max_cases: int = DEFAULT_MAX_CASES) -> list[Any]:
    where = f"axes.{name}"
    if isinstance(raw, list):
        if not raw:
            raise _fail(f"{where} is an empty list")
        if len(raw) > max_cases:
            raise _too_many(f"{where} of {len(raw):,} values", len(raw), max_cases)
        return _no_repeats(where, list(raw))
    if isinstance(raw, dict):
        unknown = set(raw) - {"start", "stop", "num", "scale"}
        if unknown or not {"start", "stop", "num"} <= set(raw):
            raise _fail(f"{where} needs start, stop, num (and optionally scale: linear | log)")
        start = _number(raw["start"], f"{where}.start")
        stop = _number(raw["stop"], f"{where}.stop")
        num = raw["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise _fail(f"{where}.num = {num!r} must be a whole number >= 1")
        if num > max_cases:  # before np.linspace makes them
            raise _too_many(f"{where}.num", num, max_cases)
        if num > 1 and start == stop:
            raise _fail(
                f"{where}: start = stop = {start:g} with num = {num} gives {num} equal values: "
                "the same case would run again; give start != stop, or num: 1"
            )
        scale = raw.get("scale", "linear")
        if scale == "log":
            if start <= 0 or stop <= 0:
                raise _fail(f"{where}: scale log needs start, stop > 0")
            return _no_repeats(where, [float(v) for v in np.geomspace(start, stop, num)])
        if scale != "linear":
            raise _fail(f"{where}.scale = {scale!r} must be linear or log")
        return _no_repeats(where, [float(v) for v in np.linspace(start, stop, num)])
    return [raw]


def _parse_sample(raw: object, max_cases: int = DEFAULT_MAX_CASES) -> dict[str, Any]:
    if not isinstance(raw, dict):
        raise _fail("sample must be a mapping: {method: sobol, n: 256, bounds: {...}}")
    unknown = set(raw) - set(SAMPLE_KEYS)
    if unknown:
        raise _fail(f"unknown key(s) {sorted(unknown)} in sample; known: {', '.join(SAMPLE_KEYS)}")
    method = raw.get("method", "sobol")
    if method not in SAMPLE_METHODS:
        raise _fail(f"sample.method = {method!r} must be one of {', '.join(SAMPLE_METHODS)}")
    n = raw.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise _fail(f"sample.n = {n!r} must be a whole number >= 1")
    if n > max_cases:  # before the engine draws them
        raise _too_many("sample.n", n, max_cases)
    seed = raw.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise _fail(f"sample.seed = {seed!r} must be a whole number")
    bounds = raw.get("bounds")
    if not isinstance(bounds, dict) or not bounds:
        raise _fail("sample.bounds must map parameter names to [low, high]")
    out: dict[str, tuple[float, float]] = {}
    for name, b in bounds.items():
        _check_name(name, "sample.bounds")
        if PARAMETER_SPECS[name].choices is not None or PARAMETER_SPECS[name].boolean:
            raise _fail(f"sample.bounds.{name}: a choice parameter cannot be sampled")
        if not isinstance(b, list) or len(b) != 2:
            raise _fail(f"sample.bounds.{name} = {b!r} must be [low, high]")
        lo = _number(b[0], f"sample.bounds.{name}[0]")
        hi = _number(b[1], f"sample.bounds.{name}[1]")
        if not lo < hi:
            raise _fail(f"sample.bounds.{name} = {b!r}: low must be below high")
        out[name] = (lo, hi)
    return {"method": method, "n": n, "seed": seed, "bounds": out}


def _sample_points(sample: dict[str, Any]) -> list[dict[str, Any]]:
    from scipy.stats import qmc

    bounds: dict[str, tuple[float, float]] = sample["bounds"]
    d = len(bounds)
    engine: qmc.QMCEngine
    if sample["method"] == "sobol":
        engine = qmc.Sobol(d, scramble=True, seed=sample["seed"])
    else:
        engine = qmc.LatinHypercube(d, seed=sample["seed"])
    with warnings.catch_warnings():  # Sobol's balance wants n = 2^k; any n is a valid sample
        warnings.simplefilter("ignore", UserWarning)
        unit = engine.random(sample["n"])
    lo = [b[0] for b in bounds.values()]
    hi = [b[1] for b in bounds.values()]
    pts = qmc.scale(unit, lo, hi)
    names = list(bounds)
    out = []
    for row in pts:
        over: dict[str, Any] = {}
        for name, v in zip(names, row, strict=True):
            over[name] = round(float(v)) if PARAMETER_SPECS[name].integer else float(v)
        out.append(over)
    return out


def parse_spec(
    raw: object, where: Path | None = None, max_cases: int = DEFAULT_MAX_CASES
) -> SweepSpec:
    """Check a spec mapping (docs/sweeps.md) and resolve its base; :class:`SpecError` if bad.

    More than ``max_cases`` cases are refused from the axes' lengths or the sample's ``n``,
    before their values are made. A parameter given in two places (``set`` and ``axes`` or the
    sample's bounds; ``tau_end:`` and ``set: {tau_end}``) is refused: one would win silently.
    """
    if not isinstance(raw, dict):
        raise _fail("the spec must be a mapping with at least 'base'")
    unknown = set(raw) - set(SPEC_KEYS)
    if unknown:
        raise _fail(f"unknown key(s) {sorted(unknown)}; known: {', '.join(SPEC_KEYS)}")
    base = raw.get("base")
    if not isinstance(base, str) or not base:
        raise _fail("'base' must name a preset (e.g. set1_light_contact) or a parameter file")
    path = Path(base)
    if where is not None and not path.is_absolute() and (where.parent / path).is_file():
        path = where.parent / path
    try:
        base_values = load_parameter_file(preset_path(str(path)))
    except (OSError, ValueError, ParameterError) as exc:
        raise _fail(f"base {base!r}: {exc}") from None
    fixed_raw = raw.get("set") or {}
    if not isinstance(fixed_raw, dict):
        raise _fail("'set' must map parameter names to values")
    fixed = {_check_name(k, "set"): v for k, v in fixed_raw.items()}
    for key in ("tau_end", "fidelity"):
        if key in raw:
            if key in fixed:
                raise _fail(
                    f"'{key}' is given twice: '{key}: {raw[key]!r}' and in 'set' "
                    f"({fixed[key]!r}); give it once"
                )
            fixed[key] = raw[key]
    axes_raw = raw.get("axes")
    sample = raw.get("sample")
    if axes_raw is not None and sample is not None:
        raise _fail("give 'axes' (a grid) or 'sample' (Sobol / Latin hypercube), not both")
    axes: dict[str, list[Any]] = {}
    if axes_raw is not None:
        if not isinstance(axes_raw, dict) or not axes_raw:
            raise _fail("'axes' must map parameter names to value lists or {start, stop, num}")
        for name, v in axes_raw.items():
            _check_name(name, "axes")
            if name in fixed:
                raise _fail(
                    f"'{name}' is in both 'set' ({fixed[name]!r}) and 'axes': the axis would "
                    "override the fixed value; give it in one of them"
                )
            axes[name] = _axis_values(name, v, max_cases)
        total = math.prod(len(v) for v in axes.values())
        if total > max_cases:  # before their product is made
            sizes = " x ".join(f"{k} {len(v):,}" for k, v in axes.items())
            raise _too_many(f"'axes' ({sizes})", total, max_cases)
    parsed_sample = _parse_sample(sample, max_cases) if sample is not None else None
    if parsed_sample is not None:
        both = [k for k in parsed_sample["bounds"] if k in fixed]
        if both:
            raise _fail(
                f"'{both[0]}' is in both 'set' ({fixed[both[0]]!r}) and 'sample.bounds': the "
                "sample would override the fixed value; give it in one of them"
            )
    try:
        SealParameters.from_mapping({**base_values, **fixed})
    except ParameterError as exc:
        raise _fail(f"base {base!r} with 'set': {exc}") from None
    return SweepSpec(
        base=base,
        base_values=base_values,
        fixed=fixed,
        axes=axes,
        sample=parsed_sample,
        source=dict(raw),
    )


def load_spec(path: str | Path, max_cases: int = DEFAULT_MAX_CASES) -> SweepSpec:
    """Read and check a sweep spec file (YAML as ROS reads it, each key once).

    The messages name the file: ``sweep spec 'FILE': axes.shaft_speed.num = ...``.
    """
    path = Path(path)
    try:
        raw = load_yaml(path, "sweep spec")
    except ParameterError as exc:
        raise SpecError(str(exc)) from None
    try:
        return parse_spec(raw, path, max_cases)
    except SpecError as exc:
        raise SpecError(f"sweep spec '{path}': {str(exc).removeprefix('sweep spec: ')}") from None


# ---------------------------------------------------------------------------- cost
#: core-seconds per shaft revolution of the integration, per fidelity: set 1 runs 20x real time
#: at `live` and 6.3x at `reference` on one core at 1000 rad/s (0.3 and 1.0 ms per revolution,
#: docs/performance.md); contact and set 2 cost up to twice that: the figures are in between
#: (a `custom` fidelity is counted as `reference`)
CORE_S_PER_REVOLUTION = {"live": 0.6e-3, "reference": 1.8e-3}
#: core-seconds per recorded sample beyond the integration (set-up, the summary): 0.6-0.7 s for
#: 1.2 million samples
CORE_S_PER_SAMPLE = 0.55e-6
#: core-seconds per case in the engine (scheduling, the record): 36-153 ms measured
CORE_S_PER_CASE = 0.1


@dataclass(frozen=True)
class CostEstimate:
    """What a sweep will cost, estimated before it runs (rough: within a factor of 2-3)."""

    cases: int
    revolutions: float  #: shaft revolutions of all cases together
    rig_time_s: float  #: data time of all cases together
    core_s: float  #: core-seconds of all cases together

    def per_case_core_s(self) -> float:
        """The mean core-seconds per case."""
        return self.core_s / max(self.cases, 1)

    def describe(self, workers: int | None = None) -> str:
        """One line: cases, rig time, core time (and the wall time on ``workers``)."""
        core = self.core_s
        total = (
            f"{core / 3600:.3g} core-hours"
            if core >= 3600
            else (f"{core / 60:.2g} core-minutes" if core >= 60 else f"{core:.2g} core-seconds")
        )
        line = (
            f"{self.cases:,} cases of {self.rig_time_s / max(self.cases, 1):.3g} s rig time "
            f"(mean); estimated cost {total} ({self.per_case_core_s():.2g} s per case; rough, "
            "heavy contact costs more)"
        )
        if workers:
            line += f", about {_duration(core / workers)} on {workers} workers"
        return line


def estimate_cost(spec: SweepSpec) -> CostEstimate:
    """Estimate a sweep's cost from its points, before any case is validated or run.

    The revolutions and samples of every case at the measured cost per revolution of its
    fidelity (docs/sweeps.md).
    """
    base = spec.base_parameters()

    def value(over: Mapping[str, Any], name: str) -> Any:
        v = over.get(name, getattr(base, name))
        try:
            return v if name == "fidelity" else float(v)
        except (TypeError, ValueError):
            return getattr(base, name)

    revs = rig = core = 0.0
    points = spec.points()
    for over in points:
        tau, speed = value(over, "tau_end"), value(over, "shaft_speed")
        rate, fidelity = value(over, "sample_rate"), value(over, "fidelity")
        n_rev = tau / (2.0 * math.pi)
        t = tau / speed if speed > 0 else 0.0
        per_rev = CORE_S_PER_REVOLUTION.get(str(fidelity), CORE_S_PER_REVOLUTION["reference"])
        revs += n_rev
        rig += t
        core += n_rev * per_rev + t * rate * CORE_S_PER_SAMPLE + CORE_S_PER_CASE
    return CostEstimate(len(points), revs, rig, core)


# ---------------------------------------------------------------------------- records
def flatten_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """summary.json as one flat record: nested keys joined by dots, list items by index.

    ``parameters`` is left out (a record has every parameter as a column of its own name);
    lists of lists (the Poincare points) stay one list-valued column.
    """
    out: dict[str, Any] = {}

    def put(prefix: str, v: Any) -> None:
        if isinstance(v, Mapping):
            for k, sub in v.items():
                put(f"{prefix}.{k}" if prefix else str(k), sub)
        elif isinstance(v, list) and v and isinstance(v[0], list):
            out[prefix] = v
        elif isinstance(v, list):
            for i, sub in enumerate(v):
                put(f"{prefix}.{i}", sub)
        else:
            out[prefix] = v

    put("", {k: v for k, v in summary.items() if k != "parameters"})
    return out


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()}:{os.getpid()}"


def run_case(
    values: Mapping[str, Any],
    index: int,
    key: str,
    title: str = "",
    check_convergence: bool = False,
) -> dict[str, Any]:
    """Run one case and return its record (never raises: an error is the record's status).

    ``check_convergence``: also the case against the next finer fidelity level
    (:func:`seal_sim_pkg.app.convergence.check_convergence`), as ``convergence_check.*``
    columns (its problems joined into one text column).
    """
    t0 = time.perf_counter()
    record: dict[str, Any]
    try:
        params = SealParameters.from_mapping(values)
        summary, _, _ = summary_of_run(params, title)
        if check_convergence:
            from .convergence import check_convergence as check

            report = check(params, summary)
            report["problems"] = "; ".join(report["problems"])
            report["finer_classes"] = ", ".join(report["finer_classes"])
            summary["convergence_check"] = report
        record = flatten_summary(summary)
    except Exception as exc:  # a failing case is recorded, the others go on
        record = {"status": f"{ERROR_PREFIX} {type(exc).__name__}: {exc}", "regime": "failed"}
    record.update(values)
    record["case_index"] = index
    record["case_key"] = key
    record["worker"] = _worker_name()
    record["case_wall_time_s"] = time.perf_counter() - t0
    return record


def _error_record(case: Case, exc: BaseException) -> dict[str, Any]:
    rec: dict[str, Any] = {"status": f"{ERROR_PREFIX} {type(exc).__name__}: {exc}"}
    rec["regime"] = "failed"
    rec.update(case.values)
    rec.update(case_index=case.index, case_key=case.key, worker="", case_wall_time_s=None)
    return rec


class _PartWriter:
    """Buffers records and writes them as Parquet parts, each renamed into place when complete."""

    def __init__(self, out_dir: Path, flush_seconds: float = FLUSH_SECONDS) -> None:
        self.dir = out_dir / PARTS_DIR
        self.dir.mkdir(parents=True, exist_ok=True)
        self.buffer: list[dict[str, Any]] = []
        self.flush_seconds = flush_seconds
        self.last = time.monotonic()
        self.parts = 0

    def add(self, record: dict[str, Any]) -> None:
        self.buffer.append(record)
        if time.monotonic() - self.last >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        self.last = time.monotonic()
        if not self.buffer:
            return
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist(self.buffer)
        name = f"part-{time.time_ns():020d}-{os.getpid()}-{self.parts:05d}.parquet"
        tmp = self.dir / f".{name}.tmp"
        pq.write_table(table, tmp)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.dir / name)
        self.parts += 1
        self.buffer = []


def _read_parts(out_dir: Path) -> tuple[list[pa.Table], list[tuple[Path, str]]]:
    """The readable record parts under ``out_dir`` and the damaged ones with why (one line).

    A part is damaged when pyarrow cannot read it (truncated, overwritten, not Parquet), when it
    lacks the record columns, or when its columns do not fit the other parts' (a foreign file).
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables: list[pa.Table] = []
    damaged: list[tuple[Path, str]] = []
    schema: pa.Schema | None = None
    for part in sorted((out_dir / PARTS_DIR).glob("part-*.parquet")):
        try:
            table = pq.read_table(part)
        except (pa.ArrowException, OSError) as exc:
            why = " ".join(str(exc).split())
            if f"'{part}': " in why:  # "Could not open Parquet input source '<part>': ..."
                why = why.split(f"'{part}': ", 1)[1]
            damaged.append((part, why))
            continue
        missing = [c for c in RECORD_COLUMNS if c not in table.column_names]
        if missing:
            damaged.append((part, f"not a record part: no column {', '.join(missing)}"))
            continue
        try:
            merged = (
                table.schema
                if schema is None
                else pa.unify_schemas([schema, table.schema], promote_options="permissive")
            )
        except pa.ArrowException as exc:
            damaged.append((part, f"its columns do not fit the other parts': {exc}"))
            continue
        schema = merged
        tables.append(table)
    return tables, damaged


def read_records(out_dir: str | Path, damaged: list[tuple[Path, str]] | None = None) -> pa.Table:
    """Every record under ``out_dir`` (one per case: the latest if a case was recorded twice).

    A damaged part is skipped: appended to ``damaged`` as (path, why) when a list is given,
    else reported as a :class:`SweepPartWarning`. Its cases are missing from the table until a
    re-run of the sweep records them again.
    """
    import pyarrow as pa
    import pyarrow.compute as pc

    tables, bad = _read_parts(Path(out_dir))
    if damaged is not None:
        damaged.extend(bad)
    else:
        for part, why in bad:
            warnings.warn(
                SweepPartWarning(f"damaged record part skipped: {part} ({why})"), stacklevel=2
            )
    if not tables:
        return pa.table({"case_key": pa.array([], pa.string())})
    table = pa.concat_tables(tables, promote_options="permissive")
    keys = table.column("case_key").to_pylist()
    last = {k: i for i, k in enumerate(keys)}
    table = table.take(sorted(last.values()))
    return table.take(pc.sort_indices(table, sort_keys=[("case_index", "ascending")]))


def _finished_keys(out_dir: Path, stream: TextIO | IO[str] | None = None) -> set[str]:
    """Keys of the cases recorded (not with an engine error) under ``out_dir``.

    Damaged parts are moved to ``parts/damaged/`` and named on ``stream``: their cases run
    again, like the damaged splits of a bag that are read around.
    """
    if not (out_dir / PARTS_DIR).is_dir():
        return set()
    damaged: list[tuple[Path, str]] = []
    t = read_records(out_dir, damaged)
    if damaged:
        aside = out_dir / PARTS_DIR / DAMAGED_DIR
        aside.mkdir(exist_ok=True)
        for part, why in damaged:
            os.replace(part, aside / part.name)
            if stream is not None:
                stream.write(
                    f"sweep: damaged record part {part.name} ({why}) moved to "
                    f"{aside}: its cases run again\n"
                )
    if t.num_rows == 0:
        return set()
    status = t.column("status").to_pylist()
    keys = t.column("case_key").to_pylist()
    return {k for k, s in zip(keys, status, strict=True) if not str(s).startswith(ERROR_PREFIX)}


# ---------------------------------------------------------------------------- warm-up
def warm_up(values: Mapping[str, Any] | None = None) -> float:
    """Compile or load numba's kernels with a tiny run of ``values``; returns the seconds taken.

    Holds an exclusive lock file (in the temporary folder) meanwhile, so the worker processes of
    one host warm up one after another: the first compiles and writes numba's cache, the others
    read it (parallel first writes of one cache are a known numba race). The contact table of the
    case's surface, which the process keeps for its cases, is built before the lock is taken.
    """
    import fcntl

    from ..core.contact import contact_table
    from ..core.simulation import Simulation

    t0 = time.perf_counter()
    p = SealParameters.from_mapping(dict(values or {}))
    p = p.replace(tau_end=min(p.tau_end, 2.0))
    contact_table(p)  # no numba: outside the lock
    lock = Path(tempfile.gettempdir()) / "seal_rig_numba_warm_up.lock"
    with open(lock, "a") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            Simulation(p).run()
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
    return time.perf_counter() - t0


def _warm_up_plugin(values: Mapping[str, Any]) -> Any:
    from distributed import WorkerPlugin

    class WarmUp(WorkerPlugin):
        """Warms every worker, also those that join later (adaptive clusters)."""

        def __init__(self, values: dict[str, Any]) -> None:
            self.values = values

        def setup(self, worker: Any) -> None:
            warm_up(self.values)

    return WarmUp(dict(values))


# ---------------------------------------------------------------------------- progress
class _Progress:
    """Count, rate and ETA of a sweep on one line (stderr)."""

    def __init__(self, total: int, skipped: int, stream: TextIO) -> None:
        self.total, self.skipped = total, skipped
        self.done = 0
        self.failed = 0
        self.regimes = dict.fromkeys(REGIMES, 0)
        self.start = time.perf_counter()
        self.stream = stream
        self.tty = stream.isatty()
        self.last = 0.0

    def update(self, record: Mapping[str, Any]) -> None:
        self.done += 1
        regime = str(record.get("regime", "failed"))
        self.regimes[regime] = self.regimes.get(regime, 0) + 1
        if regime == "failed":
            self.failed += 1
        self.show()

    def line(self) -> str:
        wall = time.perf_counter() - self.start
        rate = self.done / wall if wall > 0 else 0.0
        left = self.total - self.skipped - self.done
        eta = left / rate if rate > 0 else float("nan")
        counts = " ".join(f"{k} {v}" for k, v in self.regimes.items() if v)
        return (
            f"{self.skipped + self.done}/{self.total} cases"
            + (f" ({self.skipped} recorded before)" if self.skipped else "")
            + f", {rate:.2f} cases/s, ETA {_duration(eta)}, {self.failed} failed"
            + (f" [{counts}]" if counts else "")
        )

    def show(self, final: bool = False) -> None:
        now = time.perf_counter()
        if not final and now - self.last < (0.5 if self.tty else 5.0):
            return
        self.last = now
        self.stream.write(("\r" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
        if final and self.tty:
            self.stream.write("\n")
        self.stream.flush()


def _duration(s: float) -> str:
    if not math.isfinite(s):
        return "?"
    s = round(s)
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


# ---------------------------------------------------------------------------- engine
@dataclass
class SweepReport:
    """What a sweep did: cases in the spec, recorded before, run now, failed; timings (s)."""

    total: int
    skipped: int
    ran: int
    failed: int
    wall_time_s: float
    startup_s: float
    workers: int
    out_dir: Path


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    import logging

    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        with Client(scheduler, timeout="30s") as client:
            yield client
        return
    n = workers or os.cpu_count() or 1
    with (
        dask.config.set(WORKER_CONFIG),
        LocalCluster(
            n_workers=n,
            threads_per_worker=1,  # numba kernels hold the GIL: one process per core
            processes=True,
            dashboard_address=None,
            # the scheduler's HTTP server (health, metrics) on a free local port: not 8787,
            # which another cluster on this host may hold (a warning, then another port)
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client
        # the workers closed before the scheduler: closed with it, a worker's heartbeat in
        # flight logged a traceback at ERROR ("Failed to communicate with scheduler during
        # heartbeat", 1 run in 8 here; a known race of distributed's shutdown). Only on a
        # normal end: after an error or an interrupt the cluster is closed as it is
        client.retire_workers(close_workers=True)


def write_spec_copy(spec: SweepSpec, out_dir: Path) -> None:
    """``DIR/sweep.yaml``: the spec as given, with the base resolved (for plots and charts)."""
    doc = dict(spec.source)
    doc["base_values"] = spec.base_values
    (out_dir / "sweep.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))


def run_sweep(
    spec: SweepSpec,
    out_dir: str | Path,
    workers: int | None = None,
    scheduler: str | None = None,
    stream: TextIO | IO[str] = sys.stderr,
    flush_seconds: float = FLUSH_SECONDS,
    check_convergence: bool = False,
) -> SweepReport:
    """Run every case of ``spec`` not yet recorded under ``out_dir`` (validated first).

    ``check_convergence``: every case also against the next finer fidelity level
    (:func:`run_case`).
    """
    from distributed import as_completed

    t_start = time.perf_counter()
    cases = spec.cases()  # SpecError before anything starts
    if check_convergence:
        from .convergence import finer_level

        for c in cases:
            try:
                finer_level(str(c.values["fidelity"]))
            except ParameterError as exc:
                raise SpecError(f"case {c.index} ({_describe(c.overrides)}): {exc}") from None
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_spec_copy(spec, out)
    done = _finished_keys(out, stream)
    todo = [c for c in cases if c.key not in done]
    skipped = len(cases) - len(todo)
    progress = _Progress(len(cases), skipped, stream)  # type: ignore[arg-type]
    if not todo:
        progress.show(final=True)
        return SweepReport(len(cases), skipped, 0, 0, time.perf_counter() - t_start, 0.0, 0, out)
    # compile once here: forked local workers inherit the loaded kernels, other workers read
    # numba's cache (warm_up's lock orders those of one host)
    warm_up(todo[0].values)
    writer = _PartWriter(out, flush_seconds)
    with _client(workers, scheduler) as client:
        client.register_plugin(_warm_up_plugin(todo[0].values), name="seal-rig-warm-up")
        n_workers = len(client.scheduler_info()["workers"])
        startup = time.perf_counter() - t_start
        progress.start = time.perf_counter()
        futures = {
            client.submit(
                run_case,
                c.values,
                c.index,
                c.key,
                spec.base,
                check_convergence,
                key=f"seal-rig-case-{c.key}",
            ): c
            for c in todo
        }
        try:
            for fut in as_completed(futures):
                case = futures.pop(fut)
                try:
                    record = fut.result()
                except Exception as exc:  # the worker died, the task was lost, ...
                    record = _error_record(case, exc)
                fut.release()
                writer.add(record)
                progress.update(record)
        finally:
            writer.flush()
            for fut in futures:
                fut.cancel()
    progress.show(final=True)
    return SweepReport(
        len(cases),
        skipped,
        progress.done,
        progress.failed,
        time.perf_counter() - t_start,
        startup,
        n_workers,
        out,
    )
