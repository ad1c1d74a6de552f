"""The compiled kernels are cached on disk: a fresh cache compiles once, later processes load."""

import os
import subprocess
import sys

import pytest

from conftest import REPO

pytestmark = [pytest.mark.unit, pytest.mark.slow]

PROBE = (
    "from seal_sim_pkg.core import kernels\n"
    "from seal_sim_pkg.core.params import SealParameters\n"
    "from seal_sim_pkg.core.simulation import Simulation\n"
    "Simulation(SealParameters(tau_end=6.0)).run()\n"
    "print(len(kernels.advance.stats.cache_hits), len(kernels.advance.stats.cache_misses))\n"
)


def test_a_fresh_cache_compiles_once_and_later_processes_load(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(REPO))

    def run():
        r = subprocess.run(
            [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=600
        )
        assert r.returncode == 0, r.stderr
        return tuple(int(v) for v in r.stdout.split())

    assert run() == (0, 1)  # compiled, written
    assert any((tmp_path / "cache").rglob("*.nbi"))
    assert run() == (1, 0)  # loaded from the cache
