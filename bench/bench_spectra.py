"""The monitor's order spectra (analyser.order_spectra) against scipy.signal.welch, per call.

    .venv/bin/python bench/bench_spectra.py [--calls 500]

Both on the order-domain buffer the analyser holds with the default settings (64 samples per
revolution, 8-revolution segments, 4 averages: 1280 samples of gamma_xi and gamma_eta), in one
process, interleaved; prints the median time per call of each and their ratio.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np
from scipy import signal

from seal_monitor_pkg.core.analyser import order_spectra


def scipy_spectra(x: np.ndarray, y: np.ndarray, spr: int, revs: int) -> None:
    nper = spr * revs
    kw = {
        "fs": spr,
        "window": "hann",
        "nperseg": nper,
        "noverlap": nper // 2,
        "detrend": "constant",
        "scaling": "spectrum",
    }
    signal.welch(np.vstack((x, y)), return_onesided=True, **kw)
    signal.welch(x + 1j * y, return_onesided=False, **kw)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=500)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(2, 1280))
    times: dict[str, list[float]] = {"scipy.signal.welch": [], "order_spectra": []}
    for _ in range(args.calls):
        t0 = time.perf_counter()
        scipy_spectra(x, y, 64, 8)
        t1 = time.perf_counter()
        order_spectra(x, y, 64, 8)
        t2 = time.perf_counter()
        times["scipy.signal.welch"].append(t1 - t0)
        times["order_spectra"].append(t2 - t1)
    med = {k: statistics.median(v) * 1e3 for k, v in times.items()}
    print(f"# load {os.getloadavg()[0]:.2f}; median of {args.calls} calls each, interleaved")
    for k, v in med.items():
        print(f"{k:20s} {v:.3f} ms per frame's spectra")
    print(f"ratio x{med['scipy.signal.welch'] / med['order_spectra']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
