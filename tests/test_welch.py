"""The monitor's order spectra equal scipy.signal.welch, which they write out for speed."""

import numpy as np
import pytest
from scipy import signal

from seal_monitor_pkg.core.analyser import order_spectra

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("length", [512, 700, 1280, 1536, 2047])
@pytest.mark.parametrize("spr, revs", [(64, 8), (16, 3), (33, 4)])
def test_order_spectra_equal_scipy_welch(length, spr, revs):
    nper = spr * revs
    if length < nper:
        length = nper
    rng = np.random.default_rng(length + spr)
    x, y = rng.normal(size=(2, length)) + 0.3
    sp = order_spectra(x, y, spr, revs)

    def welch(z, onesided):
        return signal.welch(
            z,
            fs=spr,
            window="hann",
            nperseg=nper,
            noverlap=nper // 2,
            detrend="constant",
            return_onesided=onesided,
            scaling="spectrum",
        )

    f, p = welch(np.vstack((x, y)), True)
    amp_x, amp_y = np.sqrt(2.0 * p[0]), np.sqrt(2.0 * p[1])
    amp_x[0], amp_y[0] = np.sqrt(p[0, 0]), np.sqrt(p[1, 0])
    ff, pzz = welch(x + 1j * y, False)
    order = np.argsort(ff)
    np.testing.assert_array_equal(sp.orders, f)
    np.testing.assert_allclose(sp.gamma_xi, amp_x, rtol=0, atol=1e-14 * amp_x.max())
    np.testing.assert_allclose(sp.gamma_eta, amp_y, rtol=0, atol=1e-14 * amp_y.max())
    np.testing.assert_array_equal(sp.full_orders, ff[order])
    np.testing.assert_allclose(sp.full, np.sqrt(pzz[order]), rtol=0, atol=1e-14 * sp.full.max())
