"""The monitor's per-frame numerics equal the scipy and numpy calls they stand for.

seal_monitor_pkg.core.numerics and the written-out pieces of the analyser do the same floating-point
operations as the calls they replace; here each is compared with that call itself, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import fft as sp_fft
from scipy import interpolate, ndimage

from seal_monitor_pkg.core import analyser, checks
from seal_monitor_pkg.core.numerics import min_of_median5, not_a_knot_spline

pytestmark = pytest.mark.unit


def test_the_spline_is_scipys_cubic_spline_to_the_last_bit():
    rng = np.random.default_rng(1)
    for trial in range(300):
        n = int(rng.integers(4, 400))
        x = np.cumsum(rng.uniform(1e-3, 1.0, n)) + 1e3 * rng.normal()
        y = rng.normal(size=(3, n)) * 10.0 ** rng.integers(-6, 3)
        # inside, at the knots, and a little past both ends (extrapolated)
        xi = np.concatenate(
            (np.linspace(x[0] - 0.05, x[-1] + 0.05, int(rng.integers(1, 300))), x[[0, -1]])
        )
        got = not_a_knot_spline(x, y, xi)
        want = interpolate.CubicSpline(x, y.T)(xi).T
        np.testing.assert_array_equal(got, want, err_msg=f"trial {trial}")
    for n in (2, 3):  # scipy's special cases: scipy itself
        x = np.arange(float(n))
        y = rng.normal(size=(2, n))
        np.testing.assert_array_equal(
            not_a_knot_spline(x, y, x + 0.3), interpolate.CubicSpline(x, y.T)(x + 0.3).T
        )


def test_one_curve_at_one_point_is_the_spline_to_the_last_bit():
    """What the shaft angle stage forms for the time of a revolution: one curve, one point."""
    from seal_monitor_pkg.core.numerics import not_a_knot_value

    rng = np.random.default_rng(11)
    for trial in range(2000):
        n = int(rng.integers(4, 300))
        x = np.cumsum(rng.uniform(1e-3, 0.2, n)) + rng.uniform(-50.0, 50.0)
        y = np.cumsum(rng.uniform(1e-6, 1e-4, n)) + rng.uniform(0.0, 100.0)
        xi = float(rng.uniform(x[0] - 0.01, x[-1] + 0.01))
        want = not_a_knot_spline(x, y[None, :], np.array([xi]))[0, 0]
        assert not_a_knot_value(x, y, xi) == want, trial
        assert want == interpolate.CubicSpline(x, y)(xi)


def test_one_solve_for_several_curves_gives_each_the_bits_of_its_own():
    """The shaft angle stage solves the spline once for the tilts and the sample times: each
    curve's slopes, resampled values and value at one point are those of its own solve."""
    from seal_monitor_pkg.core.numerics import (
        not_a_knot_value,
        spline_at,
        spline_slopes,
        spline_value_at,
    )

    rng = np.random.default_rng(12)
    for trial in range(500):
        n = int(rng.integers(4, 300))
        x = np.cumsum(rng.uniform(1e-3, 0.2, n)) + rng.uniform(-50.0, 50.0)
        y = rng.normal(size=(3, n)) * 10.0 ** rng.integers(-6, 3, size=(3, 1))
        xi = np.linspace(x[0] - 0.01, x[-1] + 0.01, int(rng.integers(1, 200)))
        solved = spline_slopes(x, y)
        assert solved is not None
        sol, slope, dx = solved
        got = spline_at(x, y[:2], (sol[:2], slope[:2], dx), xi)
        np.testing.assert_array_equal(got, not_a_knot_spline(x, y[:2].copy(), xi), f"{trial}")
        one = float(rng.uniform(x[0] - 0.01, x[-1] + 0.01))
        value = spline_value_at(x, y[2], (sol[2], slope[2], dx), one)
        assert value == not_a_knot_value(x, y[2].copy(), one), trial
    assert spline_slopes(np.arange(3.0), np.ones((1, 3))) is None  # scipy's special cases


def test_the_minimum_of_the_running_median_is_ndimages():
    rng = np.random.default_rng(2)
    for trial in range(2000):
        n = int(rng.integers(5, 300))
        x = rng.normal(size=n) if trial % 3 else rng.integers(0, 4, n).astype(float)
        want = float(ndimage.median_filter(x, size=5, mode="mirror").min())
        assert min_of_median5(x) == want


def test_numpys_fft_is_scipys_for_the_welch_segments():
    rng = np.random.default_rng(3)
    for nper in (512, 48, 132, 1024):
        for _ in range(50):
            a = rng.normal(size=(2, int(rng.integers(1, 8)), nper)) * 10.0 ** rng.integers(-9, 2)
            z = a[0] + 1j * a[1]
            np.testing.assert_array_equal(np.fft.rfft(a, axis=-1), sp_fft.rfft(a, axis=-1))
            np.testing.assert_array_equal(np.fft.fft(z, axis=-1), sp_fft.fft(z, axis=-1))


def test_the_hann_window_and_the_orders_are_scipys_to_the_last_bit():
    from scipy import signal

    from seal_monitor_pkg.core.spectra import periodic_hann

    for n in (0, 1, 2, 3, 255, 256, 568, 1024):
        mine, scipys = periodic_hann(n), signal.windows.hann(n, sym=False)
        assert mine.shape == scipys.shape
        assert np.array_equal(mine, scipys), n
    for n, d in ((256, 1.0 / 71), (568, 1.0 / 71), (1024, 1.0 / 128)):
        assert np.array_equal(np.fft.rfftfreq(n, d), sp_fft.rfftfreq(n, d))
        assert np.array_equal(np.fft.fftfreq(n, d), sp_fft.fftfreq(n, d))


def test_the_monitor_core_starts_without_scipy_signal_and_interpolate():
    # their import took about 1 s of every monitor process's start; they are loaded where used
    import subprocess
    import sys

    code = (
        "import sys; import seal_monitor_pkg.core.analyser, seal_monitor_pkg.core.pipeline; "
        "print(sorted(m for m in ('scipy.signal', 'scipy.interpolate', 'scipy.stats') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_unwrapped_span_is_numpys():
    rng = np.random.default_rng(4)
    for trial in range(500):
        n = int(rng.integers(2, 400))
        step = rng.choice([0.05, -0.05, 0.0, math.pi, 3.0, 0.3])
        psi = np.mod(np.cumsum(np.full(n, step) + 0.01 * rng.normal(size=n)), 2 * math.pi)
        if trial % 5 == 0:
            psi[n // 2 :] = psi[n // 2]  # a standstill
        assert checks._unwrapped_span(psi) == float(np.ptp(np.unwrap(psi)))


def test_the_unwrapped_span_by_pieces_is_numpys_at_exact_wraps_and_bad_values():
    """The span read per piece between wraps: exact multiples of pi, jumps, NaN, infinities."""
    rng = np.random.default_rng(44)
    steps = [0.05, -0.05, 0.0, math.pi, -math.pi, 3.0, 0.3, 2 * math.pi, 4.0, -3.5]
    for trial in range(3000):
        n = int(rng.integers(2, 400))
        noise = 0.01 if trial % 3 else 0.0  # exact steps: increments of exactly pi, 2 pi
        psi = np.mod(
            np.cumsum(np.full(n, rng.choice(steps)) + noise * rng.normal(size=n)), 2 * math.pi
        )
        if trial % 7 == 0:
            psi = rng.uniform(-20.0, 20.0, n)  # no rotation at all
        if trial % 5 == 0:
            psi[n // 2 :] = psi[n // 2]  # a standstill
        if trial % 11 == 0:
            psi[int(rng.integers(0, n))] = rng.choice([np.nan, np.inf, -np.inf, 1e308])
        with np.errstate(invalid="ignore"):
            got, want = checks._unwrapped_span(psi), float(np.ptp(np.unwrap(psi)))
        assert got == want or (math.isnan(got) and math.isnan(want)), trial


def test_a_whole_revolution_from_the_increments_is_the_spans_decision():
    """Near a revolution, at exact multiples of pi, with jumps and bad values: as the span says."""
    from seal_monitor_pkg.core.frame import Block, Frame

    rng = np.random.default_rng(45)
    steps = [0.05, -0.05, 0.0, math.pi, -math.pi, 3.0, 0.3, 2 * math.pi, 4.0, -3.5]
    for trial in range(4000):
        n = int(rng.integers(2, 400))
        if trial % 4 == 0:  # a span of about one revolution: the decision at its edge
            step = 2 * math.pi / (n - 1) * (1.0 + rng.choice([0.0, 1e-16, -1e-16, 1e-9, -1e-9]))
            psi = np.mod(rng.uniform(0, 6) + step * np.arange(n), 2 * math.pi)
        else:
            noise = 0.01 if trial % 3 else 0.0
            psi = np.mod(
                np.cumsum(np.full(n, rng.choice(steps)) + noise * rng.normal(size=n)), 2 * math.pi
            )
        if trial % 11 == 0:
            psi[int(rng.integers(0, n))] = rng.choice([np.nan, np.inf, -np.inf, 1e308])
        rows = np.column_stack((np.arange(n) * 1e-4, psi))
        frame = Frame(Block(("t", "shaft_angle"), rows), Block(("t",), rows[:, :1]))
        with np.errstate(invalid="ignore"):
            want = checks._unwrapped_span(psi) >= 2 * math.pi
            lo, hi = frame.tilt.extremes()
            got = checks._whole_revolution(psi, frame.angle_increments(), lo[1], hi[1])
            assert got == want, trial


def _harmonic_count_loop(orders, amp, threshold, max_harmonic=20):
    def at(k):
        i = int(np.argmin(np.abs(orders - k)))
        return float(amp[max(i - 1, 0) : i + 2].max()) if abs(orders[i] - k) < 0.5 else 0.0

    a1 = at(1)
    if a1 <= 0.0:
        return 0
    return sum(1 for k in range(2, max_harmonic + 1) if k <= orders[-1] and at(k) > threshold * a1)


def _nonsync_loop(orders, amp, revs_per_segment, min_order=0.25):
    sel = orders > min_order
    e = amp[sel] ** 2
    total = float(e.sum())
    if total <= 0.0:
        return 0.0
    dist = np.abs(orders[sel] - np.rint(orders[sel]))
    near = dist <= 1.5 / revs_per_segment + 1e-9
    return float(e[~near].sum() / total)


def _scatter_loop(points, orbit_size, max_period=8):
    if len(points) < max_period + 2:
        return math.nan
    scale = max(float(orbit_size), 1e-9)
    best = math.inf
    for k in range(1, max_period + 1):
        d = points[k:] - points[:-k]
        best = min(best, float(np.sqrt(np.mean(np.sum(d * d, axis=1)))) / scale)
    return best


def test_the_indicators_from_bin_tables_are_the_loops():
    rng = np.random.default_rng(5)
    for spr, revs in ((64, 8), (16, 3), (33, 4), (6, 2)):
        orders = sp_fft.rfftfreq(spr * revs, 1.0 / spr)
        for trial in range(60):
            amp = rng.exponential(size=orders.size) * (rng.random(orders.size) < 0.7)
            if trial % 7 == 0:
                amp[:] = 0.0
            for thr in (0.05, 0.3):
                assert analyser.harmonic_count(orders, amp, thr) == _harmonic_count_loop(
                    orders, amp, thr
                )
            assert analyser.nonsync_fraction(orders, amp, revs) == _nonsync_loop(orders, amp, revs)


def test_the_poincare_scatter_is_the_loop():
    rng = np.random.default_rng(6)
    for n in (5, 9, 10, 16, 31, 32, 64):
        for _ in range(40):
            pts = rng.normal(size=(n, 2)) * 1e-4
            size = float(np.ptp(pts, axis=0).max())
            for period in (1, 4, 8):
                got = analyser.poincare_scatter(pts, size, period)
                want = _scatter_loop(pts, size, period)
                assert got == want or (math.isnan(got) and math.isnan(want))


def test_the_block_tests_are_the_references():
    import monitor_reference as ref

    rng = np.random.default_rng(7)
    layouts = [
        ("tilt", ("t", "shaft_angle", "gamma_xi", "gamma_eta", "u_z")),
        ("tilt", ("t", "shaft_angle", "gamma_xi")),
        ("film", ("t", "h_min", "h_min")),
        ("film", ("x", "h_min")),
        ("contact", ("t", "f_z")),
        ("meters", ("t", "shaft_speed", "friction_torque", "face_temperature")),
        ("other", ("t",)),
    ]
    for _ in range(4000):
        kind, channels = layouts[int(rng.integers(len(layouts)))]
        n = int(rng.integers(0, 7))
        t = np.sort(rng.normal(size=n)) if rng.random() < 0.6 else rng.normal(size=n)
        for _ in range(int(rng.integers(0, 3)) if n else 0):
            t[int(rng.integers(n))] = rng.choice([np.nan, np.inf, -np.inf, t[0]])
        rows = np.column_stack([t] + [np.zeros(n)] * (len(channels) - 1 + int(rng.integers(2))))
        got = analyser.block_problem(kind, channels, rows)
        assert got == ref.block_problem(kind, channels, rows)


def test_the_running_sums_are_the_last_of_cumsum_to_the_bit():
    from seal_monitor_pkg.core.spectra import _running_sums

    rng = np.random.default_rng(7)
    for shape in ((2, 4, 512), (2, 1, 64), (2, 9, 1024), (3, 7), (5,)):
        for _ in range(20):
            x = rng.normal(size=shape) * 10.0 ** rng.uniform(-9, 3)
            want = x.cumsum(axis=-1)[..., -1]
            assert np.array_equal(_running_sums(x).view(np.int64), want.view(np.int64))
    zeros = np.full((2, 3, 8), -0.0)  # a row of -0.0 alone: a zero (its sign aside)
    assert np.array_equal(_running_sums(zeros), zeros.cumsum(axis=-1)[..., -1])
    x = rng.normal(size=(2, 3, 16))
    x[0, 1, 5], x[1, 2, 0] = math.nan, math.inf
    assert np.array_equal(_running_sums(x), x.cumsum(axis=-1)[..., -1], equal_nan=True)
