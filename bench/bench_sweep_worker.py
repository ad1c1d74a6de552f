"""Speed of one sweep case inside a Dask worker against a plain process (docs/performance.md).

The same case (set 1, n = 1000 rad/s, `live`, ``--tau-end`` rad) runs ``--repeats`` times in each
of several places, interleaved (plain, worker A, worker B, plain, ...) so that a change of the
machine's load touches every place alike:

* ``plain``: a plain Python process (``concurrent.futures.ProcessPoolExecutor``, spawned, no
  Dask), :func:`seal_sim_pkg.app.sweep.run_case` called directly;
* ``dask-<variant>``: a ``LocalCluster`` of one worker process (started once, before the
  repeats) with one Dask setting changed from its defaults, one case at a time.

Variants: ``defaults`` (Dask's own defaults: the nanny's ``MALLOC_TRIM_THRESHOLD_=65536`` and
thread-count variables, the statistical profiler every 10 ms, the memory monitor every 100 ms,
the event-loop tick every 20 ms, workers spawned), ``fork`` (workers forked from this
process), ``notrim`` (the nanny sets no ``MALLOC_TRIM_THRESHOLD_``),
``noprofile`` (profiler off), ``nomonitor`` (memory monitor and limit off), ``notick`` (the
tick at 1 s), ``sweep`` (what ``seal-rig sweep`` uses: ``seal_sim_pkg.app.sweep.WORKER_CONFIG``).

For each place the medians over the repeats of: the case's wall time inside its process, the
integration's (``wall_time_s``), the CPU time of the thread that ran the case, and the minor page
faults the process took during the case; the ratios to ``plain``. One worker at a time: this
needs one free core, not two.

    .venv/bin/python bench/bench_sweep_worker.py [--tau-end 20000] [--repeats 5]
        [--variants defaults,notrim,noprofile,nomonitor,notick,sweep]
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import multiprocessing
import os
import resource
import statistics
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dask

from seal_sim_pkg.app.sweep import WORKER_CONFIG, parse_spec, run_case, warm_up

VARIANTS: dict[str, dict[str, Any]] = {
    "defaults": {},
    "notrim": {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None},
    "noprofile": {"distributed.worker.profile.enabled": False},
    "nomonitor": {
        "distributed.worker.memory.monitor-interval": "1h",
        "distributed.worker.memory.terminate": False,
        "distributed.worker.memory.pause": False,
        "distributed.worker.memory.spill": False,
        "distributed.worker.memory.target": False,
    },
    "notick": {"distributed.admin.tick.interval": "1s"},
    "fork": {"distributed.worker.multiprocessing-method": "fork"},
    "sweep": WORKER_CONFIG,
}


def load() -> str:
    return " ".join(f"{v:.2f}" for v in os.getloadavg())


def _switches() -> tuple[int, int]:
    """Voluntary and involuntary context switches of the calling thread (Linux /proc)."""
    path = f"/proc/self/task/{threading.get_native_id()}/status"
    vol = invol = 0
    for line in Path(path).read_text().splitlines():
        if line.startswith("voluntary_ctxt_switches"):
            vol = int(line.split()[1])
        elif line.startswith("nonvoluntary_ctxt_switches"):
            invol = int(line.split()[1])
    return vol, invol


def timed_case(values: dict[str, Any]) -> dict[str, float]:
    """Run one case: wall times, CPU of its thread and of its process, faults, switches."""
    r0 = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    p0 = time.process_time()
    c0 = time.thread_time()
    s0 = _switches()
    rec = run_case(values, 0, "bench")
    s1 = _switches()
    cpu = time.thread_time() - c0
    proc = time.process_time() - p0
    faults = resource.getrusage(resource.RUSAGE_SELF).ru_minflt - r0
    assert not str(rec["status"]).startswith("error"), rec["status"]
    return {
        "case": rec["case_wall_time_s"],
        "integration": rec["wall_time_s"],
        "cpu": cpu,
        "others": proc - cpu,
        "faults": float(faults),
        "vol": float(s1[0] - s0[0]),
        "invol": float(s1[1] - s0[1]),
        "trim": float(os.environ.get("MALLOC_TRIM_THRESHOLD_", "-1")),
        "threads": float(threading.active_count()),
        "os_threads": float(len(os.listdir("/proc/self/task"))),
    }


def in_worker(client: Any, values: dict[str, Any]) -> dict[str, float]:
    """:func:`timed_case` on the client's one worker, with the CPU of this process (where the
    nanny, the scheduler and the client live) during the case."""
    m0 = time.process_time()
    row = client.submit(timed_case, values, pure=False).result()
    row["client"] = time.process_time() - m0
    return row


def _settings(changes: dict[str, Any]) -> dict[str, Any]:
    """``changes`` as dask.config.set arguments; None removes a key of a mapping."""
    out: dict[str, Any] = {}
    for key, value in changes.items():
        if value is None:
            parent, leaf = key.rsplit(".", 1)
            mapping = dict(dask.config.get(parent))
            mapping.pop(leaf, None)
            out[parent] = mapping
        else:
            out[key] = value
    return out


def main() -> None:
    from distributed import Client, LocalCluster

    ap = argparse.ArgumentParser()
    ap.add_argument("--tau-end", type=float, default=20000.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variants", default="defaults,notrim,noprofile,nomonitor,notick,sweep")
    args = ap.parse_args()
    spec = parse_spec(
        {
            "base": "set1_light_contact",
            "tau_end": args.tau_end,
            "fidelity": "live",
            "set": {"rotor_runout": 1.5e-3},
        }
    )
    values = spec.cases()[0].values
    print(f"one case, set 1 live, tau_end {args.tau_end:g} rad; load average {load()}")
    warm_up(values)
    names = [v for v in args.variants.split(",") if v]
    clients: dict[str, Client] = {}
    with contextlib.ExitStack() as stack:
        environ = dict(os.environ)
        for name in names:
            os.environ.clear()  # a nanny leaves its pre-spawn variables in this process
            os.environ.update(environ)
            with dask.config.set(_settings(VARIANTS[name])):
                t0 = time.perf_counter()
                cluster = stack.enter_context(
                    LocalCluster(
                        n_workers=1,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                )
                client = stack.enter_context(Client(cluster))
                client.run(warm_up, values)
                print(f"  dask-{name}: cluster and warm-up {time.perf_counter() - t0:.2f} s")
            clients[name] = client
        plain = stack.enter_context(
            ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        )
        plain.submit(warm_up, values).result()
        plain.submit(timed_case, values).result()
        for c in clients.values():
            in_worker(c, values)
        rows: dict[str, list[dict[str, float]]] = {"plain": []}
        rows.update({f"dask-{n}": [] for n in names})
        for i in range(args.repeats):
            m0 = time.process_time()
            row = plain.submit(timed_case, values).result()
            row["client"] = time.process_time() - m0
            rows["plain"].append(row)
            for n, c in clients.items():
                rows[f"dask-{n}"].append(in_worker(c, values))
            print(f"  repeat {i + 1}/{args.repeats} done; load average {load()}")
    med = {
        place: {k: statistics.median(r[k] for r in rs) for k in rs[0]} for place, rs in rows.items()
    }
    base = med["plain"]
    print(f"medians of {args.repeats}; load average {load()}")
    print(
        "place: case wall s, integration wall s, case thread CPU s, other threads of its "
        "process CPU s, this process's CPU s (nanny, scheduler, client), minor faults, "
        "voluntary / involuntary switches of the case's thread, threads of the process (Python "
        "/ OS); the case's wall and its thread's CPU against plain"
    )
    for place, m in med.items():
        print(
            f"{place:>16}: {m['case']:6.3f} {m['integration']:6.3f} {m['cpu']:6.3f} "
            f"{m['others']:6.3f} {m['client']:6.3f} {m['faults']:7.0f} "
            f"{m['vol']:6.0f} / {m['invol']:<6.0f} {m['threads']:2.0f} / {m['os_threads']:<2.0f} "
            f"x{m['case'] / base['case']:.3f} "
            f"x{m['cpu'] / base['cpu']:.3f}"
            + (f"  (MALLOC_TRIM_THRESHOLD_={m['trim']:.0f})" if m["trim"] >= 0 else "")
        )


if __name__ == "__main__":
    main()
