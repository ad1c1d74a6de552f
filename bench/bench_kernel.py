"""Per-call cost of the seal dynamics kernels at settled states (CPU time, microseconds).

    .venv/bin/python bench/bench_kernel.py [--preset set1_light_contact] [--fidelity live]
        [--calls 200000] [--repeats 7]

Runs the preset at the given fidelity to tau = 1500 (settled), collects 16 states spread
over the next revolution and times, in a compiled loop over those states (no Python per
call): the right-hand side (``rhs_jac`` without the Jacobian), the right-hand side with the
Jacobian, the contact part alone (``loads`` with an empty film rule, with its derivatives)
and the meters' ``film_losses``. Then the whole integrator: ``kernels.advance`` over 0.5 s
of the same settled run at the preset's sample rate, per accepted step (two right-hand
sides, one with Jacobian, the LU, the error control and the two dense-output samples).
Medians of ``--repeats`` (CPU time: the kernels are single-threaded, so on a shared machine
their CPU time is what the wall time would be on a free core), with the load average.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(__file__), ".."))

import numpy as np
from numba import njit

from seal_sim_pkg.core import kernels
from seal_sim_pkg.core.params import SealParameters, preset_path
from seal_sim_pkg.core.simulation import Simulation


@njit(cache=False)
def _loop_rhs(ka, ys, want_jac, calls):
    n = ys.shape[0]
    dy = np.empty(8)
    jac = np.zeros((8, 8))
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    acc = 0.0
    for i in range(calls):
        kernels.rhs_jac(ka, ys[i % n], want_jac, dy, jac, tot, con, dload)
        acc += dy[5]
    return acc


# loads is inlined into its callers (kernels.rhs_jac, eval_contact_end) and compiled with their
# flags: this loop gets those of rhs_jac (no NRT, so its arrays come from outside)
@njit(
    cache=False,
    fastmath={"contract", "arcp", "reassoc", "nsz"},
    error_model="numpy",
    _nrt=False,
)
def _loop_contact(ka_contact, ys, calls, tot, con, dload):
    n = ys.shape[0]
    acc = 0.0
    for i in range(calls):
        kernels.loads(ka_contact, ys[i % n], True, tot, con, dload)
        acc += con[2]
    return acc


@njit(cache=False)
def _loop_losses(ka, ys, vx, vw, calls):
    n = ys.shape[0]
    out = np.empty(3)
    acc = 0.0
    for i in range(calls):
        kernels.film_losses(ka, ys[i % n], vx, vw, out)
        acc += out[1]
    return acc


def _cpu_us(fn, calls: int, repeats: int) -> tuple[float, float]:
    """Median and minimum CPU time per call (us) over ``repeats`` loops of ``calls`` calls."""
    fn(16)  # compile
    per = []
    for _ in range(repeats):
        c0 = time.process_time()
        fn(calls)
        per.append((time.process_time() - c0) / calls * 1e6)
    return float(np.median(per)), float(np.min(per))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="set1_light_contact")
    ap.add_argument("--fidelity", default="live")
    ap.add_argument("--calls", type=int, default=200_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--tau-settle", type=float, default=1500.0)
    args = ap.parse_args()
    p = SealParameters.from_file(preset_path(args.preset), {"fidelity": args.fidelity})
    sim = Simulation(p)
    sim.run(tau_end=args.tau_settle, chunk_s=0.05)
    rev = 2.0 * math.pi / p.shaft_speed
    ys = []
    for _ in range(16):
        sim.advance(sim.time + rev / 16)
        ys.append(sim.state)
    states = np.array(ys)
    s = sim.setup
    ka = sim.arrays
    load0 = os.getloadavg()[0]
    n = args.calls
    r = args.repeats
    t_rhs = _cpu_us(lambda k: _loop_rhs(ka, states, False, k), n, r)
    t_jac = _cpu_us(lambda k: _loop_rhs(ka, states, True, k), n, r)
    contact_only = ka._replace(fq=np.empty((6, 0)))
    t_con = _cpu_us(
        lambda k: _loop_contact(
            contact_only, states, k, np.empty(3), np.empty(3), np.empty((3, 10))
        ),
        n,
        r,
    )
    t_loss = _cpu_us(lambda k: _loop_losses(ka, states, sim._shear_x, sim._shear_w, k), n // 4, r)
    # the whole integrator per accepted step: advance over 0.5 s from the same settled state
    # (kernel only: no meters, probes or Python per chunk)
    snap = (
        sim.ws.copy(),
        sim.y0.copy(),
        sim.f0.copy(),
        sim.y1.copy(),
        sim.f1.copy(),
        sim.fn.copy(),
        sim.jac1.copy(),
        sim.contact_ends.copy(),
    )
    t_start = sim.ws[kernels.W_T1]
    span = 0.5
    fs = sim.sample_rate
    k0 = math.floor(t_start * fs) + 1
    times = np.arange(k0, math.floor((t_start + span) * fs) + 1, dtype=np.float64) / fs
    out = np.empty((times.size, kernels.N_SAMPLE_COLS))
    n_h = min(2.0 * math.pi / p.shaft_speed * kernels.MAX_STEP_FRACTION_OF_REV, kernels.MAX_STEP_S)
    per_step = []
    steps = 0
    for _ in range(max(3, r // 2)):
        ws, y0, f0, y1, f1, fn, jac1, cl = (a.copy() for a in snap)
        ws[kernels.W_HMAX] = n_h
        n0 = ws[kernels.W_NSTEP]
        st = (ws, sim.scale, y0, f0, y1, f1, fn, jac1, cl)  # IntegratorState's fields
        c0 = time.process_time()
        kernels.advance(tuple(ka), st, sim.rtol, sim.atol, times, float(t_start + span), out)
        dt = time.process_time() - c0
        steps = int(ws[kernels.W_NSTEP] - n0)
        per_step.append(dt / steps * 1e6)
    t_step = (float(np.median(per_step)), float(np.min(per_step)))
    grid = f"{s.theta_table.shape[1]} x {s.fluid_table.shape[1]} x {s.contact_nodes.shape[0]}"
    print(
        f"# {args.preset} {args.fidelity}, grid {grid}, 16 states after tau = "
        f"{args.tau_settle:g}; CPU time, median of {r}; load {load0:.2f} -> "
        f"{os.getloadavg()[0]:.2f}"
    )
    print("(us per call: median, min)")
    print(f"rhs             {t_rhs[0]:7.3f} {t_rhs[1]:7.3f}")
    print(f"rhs + Jacobian  {t_jac[0]:7.3f} {t_jac[1]:7.3f}")
    print(
        f"contact part    {t_con[0]:7.3f} {t_con[1]:7.3f}  (loads without film, with derivatives)"
    )
    print(f"film_losses     {t_loss[0]:7.3f} {t_loss[1]:7.3f}")
    print(
        f"advance         {t_step[0]:7.3f} {t_step[1]:7.3f}  per step ({steps} steps in "
        f"{span:g} s, "
        f"{times.size / steps:.2f} samples per step); beyond 2 rhs + 1 rhs_jac (min): "
        f"{t_step[1] - 2 * t_rhs[1] - t_jac[1]:.3f}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
