"""The embedded cluster of a sweep (app/sweep.py): its workers' settings, and records that do not
depend on how many workers ran them."""

import io
import math
import os

import pytest

from seal_sim_pkg.app.runs import TIMING_KEYS
from seal_sim_pkg.app.sweep import WORKER_CONFIG, _client, parse_spec, read_records, run_sweep

SPEC = {
    "base": "set1_light_contact",
    "tau_end": 300,
    "fidelity": "live",
    "axes": {"shaft_speed": [900, 1100, 1300], "rotor_runout": [1e-3, 2e-3]},
}
#: what differs between two runs of one case: the machine, not the seal
MACHINE_COLUMNS = {*TIMING_KEYS, "case_wall_time_s", "worker"}


def _worker_state() -> dict:
    import threading

    import dask

    from seal_sim_pkg.core import kernels

    return {
        "profile": dask.config.get("distributed.worker.profile.enabled"),
        "tick": dask.config.get("distributed.admin.tick.interval"),
        "trim": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
        "omp": os.environ.get("OMP_NUM_THREADS"),
        "threads": [t.name for t in threading.enumerate()],
        "kernels_loaded": bool(kernels.advance.overloads),
    }


@pytest.mark.unit
@pytest.mark.slow
def test_the_embedded_cluster_runs_its_workers_with_the_sweep_settings():
    from seal_sim_pkg.app.sweep import warm_up

    warm_up()  # as run_sweep does before it starts the cluster
    with _client(2, None) as client:
        states = client.run(_worker_state)
    assert len(states) == 2
    for state in states.values():
        assert state["profile"] is False and state["tick"] == "1s"
        assert state["trim"] is None and state["omp"] == "1"
        assert not any("Profile" in name for name in state["threads"]), state["threads"]
        # forked from this process once the kernels were loaded here: no second cache load
        assert state["kernels_loaded"] == (
            WORKER_CONFIG["distributed.worker.multiprocessing-method"] == "fork"
        )


def _comparable(table) -> list[dict]:
    rows = []
    for rec in table.to_pylist():
        row = {}
        for k, v in rec.items():
            if k in MACHINE_COLUMNS:
                continue
            row[k] = "nan" if isinstance(v, float) and math.isnan(v) else v
        rows.append(row)
    return rows


@pytest.mark.unit
@pytest.mark.slow
def test_sweep_records_with_one_and_two_workers_are_equal(tmp_path):
    spec = parse_spec(SPEC)
    one = run_sweep(spec, tmp_path / "one", workers=1, stream=io.StringIO())
    two = run_sweep(spec, tmp_path / "two", workers=2, stream=io.StringIO())
    assert (one.ran, one.failed, one.workers) == (6, 0, 1)
    assert (two.ran, two.failed, two.workers) == (6, 0, 2)
    t1, t2 = read_records(tmp_path / "one"), read_records(tmp_path / "two")
    assert len(set(t2.column("worker").to_pylist())) == 2  # both workers ran cases
    assert sorted(t1.column_names) == sorted(t2.column_names)
    r1, r2 = _comparable(t1), _comparable(t2)
    assert len(r1) == 6
    for a, b in zip(r1, r2, strict=True):
        assert a == b, {k: (a[k], b.get(k)) for k in a if a[k] != b.get(k)}
