"""numba's start-up without scipy.linalg (core/numba_startup.py): the kernels load without it,
and numba's own linear algebra still works in the same process."""

import subprocess
import sys

import pytest

from conftest import REPO

CODE = """
import math, sys
import numpy as np
from seal_sim_pkg.core.params import SealParameters
from seal_sim_pkg.core.simulation import Simulation

p = SealParameters.from_file("config/set1_light_contact.yaml", {"tau_end": 6 * math.pi})
series = Simulation(p).run()
assert len(series) > 0
assert "numba.np.arraymath" in sys.modules  # numba's CPU target is up
assert "scipy.linalg" not in sys.modules, "the kernels' load imported scipy.linalg"

import numba

@numba.njit
def product(a, b):
    return np.dot(a, b)

a = np.array([[2.0, 1.0], [1.0, 3.0]])
b = np.array([[1.0, 0.0], [2.0, 1.0]])
assert np.array_equal(product(a, b), a @ b)
assert "scipy.linalg" in sys.modules  # numba's own check, when np.dot is compiled
print("ok")
"""


@pytest.mark.unit
def test_the_kernels_load_without_scipy_linalg_and_numba_blas_still_works():
    r = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, cwd=REPO, timeout=600
    )
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr
