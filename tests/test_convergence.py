"""`reference` and `live` against stored figures of a fine run, on the four presets.

Fine run: 128 uniform theta lines, 8 radial film nodes, 16 contact nodes, ROS34PW2 at
rtol = atol = 1e-7; tau_end 1200, statistics over the second half (docs/validation.md,
"Convergence", where a finer run, 256 graded lines x 16 x 16 at 1e-8, agrees with it to 0.005 C0
and 0.2 %). The bounds are those of docs/validation.md: reference h_min/C0 min and max within
0.01, contact force peak and mean within 5 %, contact-time fraction within 0.02; live h_min
within 0.01 C0 and contact statistics within 10 %.

Set 2 is aperiodic: two fine runs (uniform and graded grid) differ by 0.035 C0 in the upper
envelope over this window, so its h_min maximum is held to that spread (0.04) rather than
0.01; every other figure of it to the bounds.
"""

import pytest

from seal_sim_pkg.core.analysis import summarize
from seal_sim_pkg.core.simulation import Simulation

from conftest import preset

pytestmark = [pytest.mark.validation, pytest.mark.slow]

#: fine-run figures: h_min/C0 min, max; contact force max, mean (N); contact time fraction
FINE = {
    "set1_light_contact": (0.50377, 0.67877, 16.48, 4.445, 1.000),
    "set1_no_contact": (0.41638, 0.61167, 0.0, 0.0, 0.000),
    "set2_heavy_contact": (0.28976, 2.57875, 212.89, 28.752, 0.569),
    "set1_flat_face": (0.07324, 0.23577, 149.17, 89.995, 1.000),
}
BOUNDS = {"reference": (0.01, 0.05, 0.02), "live": (0.01, 0.10, 0.02)}
HMAX_BOUND = {"set2_heavy_contact": 0.04}


@pytest.mark.parametrize("fidelity", ["reference", "live"])
@pytest.mark.parametrize("name", sorted(FINE))
def test_fidelity_levels_are_converged_against_the_fine_run(name, fidelity):
    p = preset(name, fidelity=fidelity, tau_end=1200.0)
    sim = Simulation(p)
    s = summarize(sim.run(), p, sim.derived, sim.status, 1.0)
    assert s["status"] == "ok"
    h_lo, h_hi, f_max, f_mean, ctf = FINE[name]
    dh, df, dctf = BOUNDS[fidelity]
    got = s["h_min_over_C0"]
    assert got["min"] == pytest.approx(h_lo, abs=dh)
    assert got["max"] == pytest.approx(h_hi, abs=HMAX_BOUND.get(name, dh))
    assert s["contact_force_max_N"] == pytest.approx(f_max, rel=df, abs=1e-3)
    assert s["contact_force_mean_N"] == pytest.approx(f_mean, rel=df, abs=1e-3)
    assert s["contact_time_fraction"] == pytest.approx(ctf, abs=dctf)
