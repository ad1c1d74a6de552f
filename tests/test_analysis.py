"""The offline summary's numerics against the scipy routines they stand in for."""

import numpy as np
import pytest
from scipy import signal

from seal_sim_pkg.core.analysis import hann_window, local_maxima

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("n", [0, 1, 2, 3, 8, 1001, 65536])
def test_hann_window_is_scipys_periodic_hann(n):
    np.testing.assert_array_equal(hann_window(n), signal.windows.hann(n, sym=False))


def test_local_maxima_are_scipys_peaks():
    rng = np.random.default_rng(1)
    cases = [rng.normal(size=n) for n in (0, 1, 2, 3, 10, 5000)]
    # flat tops of every length, at the ends too, and NaN
    cases += [rng.integers(0, 4, size=n).astype(float) for n in (3, 7, 50, 2000)]
    cases += [
        np.array([0.0, 1.0, 1.0, 0.0]),
        np.array([0.0, 1.0, 1.0, 1.0, 0.0]),
        np.array([0.0, 1.0, 1.0]),
        np.array([1.0, 1.0, 0.0]),
        np.array([0.0, 2.0, np.nan, 1.0, 3.0, 0.0]),
    ]
    for x in cases:
        np.testing.assert_array_equal(local_maxima(x), signal.find_peaks(x)[0], err_msg=str(x[:20]))
