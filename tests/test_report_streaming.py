"""The report and seal-rig analyze stream over the bag: same figures, memory that does not grow.

Synthetic bags (BlockBagWriter, no ROS): an analytic seal signal at rig rates (20480 Hz, 10 ms
blocks), a half-frequency whirl and contact at the thinnest film.
"""

import json
import math
import tracemalloc

import numpy as np
import pytest

from seal_monitor_pkg.core import offline
from seal_monitor_pkg.core.bag import BlockBagWriter, read_bag
from seal_sim_pkg.interface.contract import CONTACT_FORCE_THRESHOLD_N

pytestmark = pytest.mark.unit

FS = 20480.0
N_RAD_S = 2000.0
SIGMA, C0 = 9e-7, 5e-6


def write_bag(path, seconds):
    """A bag of ``seconds`` of rig time; returns nothing (the analysis reads it back)."""
    per_block = int(FS * 0.01)
    with BlockBagWriter(path) as w:
        w.write_seal_report(0.0, SIGMA, C0)
        for k in range(round(seconds / 0.01)):
            t = (k * per_block + np.arange(1, per_block + 1)) / FS
            psi = N_RAD_S * t
            whirl = 1e-4 * np.cos(0.5 * psi)
            h = C0 * (0.9 + 0.5 * np.sin(0.5 * psi + 0.3 * np.sin(0.01 * psi)))
            f = np.maximum(0.0, 80.0 * (0.6 * C0 - h) / C0) ** 1.5
            w.write_series(
                t,
                {
                    "shaft_angle": np.mod(psi, 2 * math.pi),
                    "gamma_xi": 2e-3 * np.cos(psi) + whirl,
                    "gamma_eta": 2e-3 * np.sin(psi) + 0.5 * whirl,
                    "u_z": h - C0,
                    "h_min": h,
                    "probes": np.column_stack([h + 1e-6 * i for i in range(3)]),
                    "f_z": f,
                    "m_xi": 0.01 * f,
                    "m_eta": -0.01 * f,
                },
            )


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    write_bag(root / "short", 1.0)
    write_bag(root / "long", 3.0)
    return root


def test_streamed_summary_equals_the_summary_of_the_whole_series(bags, tmp_path):
    """Every figure of summary.json as computed from the concatenated streams in memory."""
    s = offline.analyze_to_dir(bags / "long", tmp_path / "out")
    run = read_bag(bags / "long")
    _, tilt = run.series("tilt")
    fc, film = run.series("film")
    cc, contact = run.series("contact")
    t0, t1 = tilt[0, 0], tilt[-1, 0]
    lo = 0.5 * (t0 + t1)
    h = film[film[:, 0] >= lo, fc.index("h_min")]
    f_all = contact[:, cc.index("f_z")]
    f = f_all[contact[:, 0] >= lo]
    assert s["samples"] == tilt.shape[0]
    assert s["data_time_span_s"] == [t0, t1]
    assert s["steady_window_s"] == [lo, t1]
    assert s["h_min_over_C0"] == {"min": h.min() / C0, "max": h.max() / C0}
    assert s["h_min_over_sigma_min"] == h.min() / SIGMA
    assert s["contact_force_max_N"] == f.max()
    assert s["contact_time_fraction"] == np.mean(f > CONTACT_FORCE_THRESHOLD_N)
    assert s["contact_onset_s"] == contact[np.argmax(f_all > CONTACT_FORCE_THRESHOLD_N), 0]
    # the monitor core's figures: the same as over the bag held in memory
    settings = offline.settings_for(run)
    whole = offline.run_summary(run, settings, offline.analyze_bag(run, settings))
    for key in ("spectrum_peaks", "poincare", "indicators_final", "alarm_events"):
        assert s[key] == json.loads(json.dumps(whole[key], default=float)), key
    for png in ("h_min", "spectrum", "waterfall", "orbit", "contact_force", "alarms"):
        assert (tmp_path / "out" / f"{png}.png").stat().st_size > 10_000


def _peak_mb(fn):
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


def _analyse(bag):
    run = offline.BagRun()
    settings = offline.settings_for(offline.scan_seal_reports(bag))
    result = offline.analyze_stream(bag, settings, run)
    return offline.run_summary(run, settings, result)


@pytest.mark.slow
def test_report_memory_does_not_grow_with_the_recording(bags):
    """Peak memory of the analysis behind the report on a 1 s and a 3 s bag: the 2 s more may
    cost at most 2 x 0.28 MB (1 GB per hour of rig time, scaled). Reading the whole bag into
    memory, as the report did, costs 2 s x ~2.3 MB/s more (checked too: the measure sees the
    difference). The figures are drawn from what the analysis keeps (bounded by construction:
    envelopes of at most 2 x 4000 bins, the last 2^18 samples, 2000 spectra)."""
    short = _peak_mb(lambda: _analyse(bags / "short"))
    long = _peak_mb(lambda: _analyse(bags / "long"))
    assert long - short < 2 * 1e3 / 3600, (short, long)
    in_memory = _peak_mb(lambda: read_bag(bags / "long")) - _peak_mb(
        lambda: read_bag(bags / "short")
    )
    assert in_memory > 2 * 2.0
