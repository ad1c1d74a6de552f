"""Compiled (numba) twin of :mod:`seal_sim_pkg.model` and the stiff integrator.

Why hand-written and compiled: the implicit solvers in scipy cost tens of
microseconds of Python per step, and the seal needs hundreds of steps per
revolution at 150-320 rev/s, so no Python may run per step. The whole
integration loop therefore lives here:

* :func:`loads` -- film + contact loads (Eqs. 1-3, 15, 18, 19, 26, 27; Eq. 15 in the
  reading ``hydrostatic_model`` picks, read from the constant vector) and their analytic
  Jacobian with respect to the kinematic variables, in one pass over the grid (same
  quadrature as model.py; tests check they agree);
* :func:`rhs_jac` -- the first-order equations of motion and their 8x8 Jacobian;
* :func:`advance` -- the integration loop with two Rosenbrock methods: ROS34PW2
  (Rang & Angermann 2005; 4 stages, order 3(2), L-stable, stiffly accurate
  W-method; `reference`) and Shampine's (1982) order-4(3) method with PI step-size
  control (`live`; 2 new right-hand sides per step). W-methods keep their order
  with an inexact Jacobian, which matters here: the theta grid follows the line
  of thinnest film, and the Jacobian omits the (tiny) derivative of the
  quadrature with respect to that grid shift. Dense output is cubic Hermite
  between accepted steps, for the state and for the contact loads (their time
  rates come with the Jacobian, :func:`contact_end`). Steps never depend on where
  output is requested, so a run advanced in chunks gives exactly the samples of
  one long run.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.core.caching import UserWideCacheLocator
from numba.extending import intrinsic, register_jitable
from numba.misc.appdirs import AppDirs

from .model import (
    C_ACCEL,
    C_BETA,
    C_C0,
    C_DS,
    C_DSZ,
    C_FCLS,
    C_GR,
    C_GST,
    C_HCUT,
    C_HFLOOR,
    C_HSMODEL,
    C_IT,
    C_KS,
    C_KSZ,
    C_M,
    C_MU,
    C_PI,
    C_PO,
    C_RI,
    C_RO,
    C_RQ0,
    C_RQN,
    C_RQREF,
    C_SIGMA,
    C_TDX,
    C_TGAIN,
    C_TGRADE,
    C_TLEFT,
    C_TQ0,
    C_TQN,
    C_TREFINE,
    C_TX0,
    FQ_1MS,
    FQ_DAM,
    FQ_R,
    FQ_R2,
    FQ_RMRI,
    FQ_W,
    HS_TILT_FREE,
    TQ_C2,
    TQ_S2,
    TQ_SC,
    KernelArrays,
)
from .numba_startup import defer_blas_check

defer_blas_check()  # before numba's CPU target starts (core/numba_startup.py)


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _seed(shipped: str, cache: str) -> None:
    """Copy a cache an install ships (read-only ``__pycache__``) to where numba will cache.

    numba reads and writes one folder; an install built with its kernels compiled (setup.py)
    but not writable at run time would otherwise compile them again. Files already there and
    at least as new are kept; index entries of other sources or CPUs are numba's to ignore.
    """
    try:
        names = [n for n in os.listdir(shipped) if n.endswith((".nbi", ".nbc"))]
    except OSError:
        return
    for name in names:
        src, dst = os.path.join(shipped, name), os.path.join(cache, name)
        try:
            if os.path.exists(dst) and os.path.getmtime(dst) >= os.path.getmtime(src):
                continue
            tmp = f"{dst}.seed-{os.getpid()}"
            shutil.copyfile(src, tmp)
            os.replace(tmp, dst)
        except OSError:
            return  # a cache that cannot take it compiles, as without the seed


def _numba_cache() -> bool:
    """Whether the compiled kernels can be cached on disk; where (docs/performance.md).

    numba's own order: ``NUMBA_CACHE_DIR``, else ``__pycache__`` next to this file, else the
    user's cache directory (``~/.cache/numba``). The build compiles the kernels into
    ``__pycache__`` (setup.py, :mod:`.precompile`), so a writable install loads them from its
    first start; a read-only one (``/opt/ros``, a system-wide pip install) gets the user's
    cache directory, seeded with what the install ships (:func:`_seed`). Where none of them is
    writable (a read-only install run without a writable home) the temp directory is used
    (seeded too); where not even that is, the kernels compile in every process instead of
    failing to import (numba refuses ``cache=True`` without a writable location). An explicit
    ``NUMBA_CACHE_DIR`` is used as it is.
    """
    if numba.config.CACHE_DIR:  # type: ignore[attr-defined]
        return True
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")
    if _writable(here):
        return True
    subpath = UserWideCacheLocator.get_suitable_cache_subpath(os.path.abspath(__file__))
    user = AppDirs(appname="numba", appauthor=False).user_cache_dir
    if _writable(os.path.join(user, subpath)):
        _seed(here, os.path.join(user, subpath))
        return True
    fallback = os.path.join(tempfile.gettempdir(), f"seal_rig-numba-cache-{os.getuid()}")
    if _writable(os.path.join(fallback, subpath)):
        _seed(here, os.path.join(fallback, subpath))
        numba.config.CACHE_DIR = fallback  # type: ignore[attr-defined]
        return True
    return False


#: numba caches the kernels on disk (see _numba_cache)
CACHE = _numba_cache()


def cache_location() -> str:
    """The folder numba caches these kernels in (numba's own choice, see :func:`_numba_cache`).

    ``__pycache__`` beside this file is where a build-time compile (``setup.py``,
    :mod:`seal_sim_pkg.core.precompile`) leaves the cache an install ships.
    """
    if not CACHE:
        return "none (nothing writable: the kernels compile in every process)"
    from numba.core.caching import FunctionCache

    return str(FunctionCache(_lu_factor.py_func).cache_path)


# ---------------------------------------------------------------- ROS34PW2 coefficients
GAMMA = 0.435866521508459
A21 = 0.87173304301691801
A31 = 0.84457060015369423
A32 = -0.11299064236484185
A41 = 0.0
A42 = 0.0
A43 = 1.0
G21 = -0.87173304301691801
G31 = -0.90338057013044082
G32 = 0.054180672388095326
G41 = 0.24212380706095346
G42 = -1.2232505839045147
G43 = 0.54526025533510214
B1 = 0.24212380706095346
B2 = -1.2232505839045147
B3 = 1.5452602553351020
B4 = 0.435866521508459
BH1 = 0.37810903145819369
BH2 = -0.096042292212423178
BH3 = 0.5
BH4 = 0.2179332607542295
E1, E2, E3, E4 = B1 - BH1, B2 - BH2, B3 - BH3, B4 - BH4

# ---------------------------------------------------------------- Shampine (1982), order 4
# Kaps-Rentrop form: (1/(gamma h) - J) g_i = f(y + sum a_ij g_j) + sum (c_ij / h) g_j; stage 4
# reuses stage 3's f. Coefficients as published by Shampine (ACM TOMS 8, 1982).
S_GAM = 0.5
S_A21, S_A31, S_A32 = 2.0, 48.0 / 25.0, 6.0 / 25.0
S_C21, S_C31, S_C32 = -8.0, 372.0 / 25.0, 12.0 / 5.0
S_C41, S_C42, S_C43 = -112.0 / 125.0, -54.0 / 125.0, -2.0 / 5.0
S_B1, S_B2, S_B3, S_B4 = 19.0 / 9.0, 0.5, 25.0 / 108.0, 125.0 / 108.0
S_E1, S_E2, S_E3, S_E4 = 17.0 / 54.0, 7.0 / 36.0, 0.0, 125.0 / 108.0

# ---------------------------------------------------------------- step-size control
# Named once (as scipy.integrate names SAFETY, MIN_FACTOR, MAX_FACTOR); the kernel reads them
# as compile-time constants.
#: largest step as a fraction of a revolution: no contact event can hide inside one step
MAX_STEP_FRACTION_OF_REV = 1.0 / 32.0
#: and in seconds, which bounds the step at standstill
MAX_STEP_S = 1.0e-3
#: step factor after a step: SAFETY * err^(-1/order), clipped to [MIN_FACTOR, MAX_FACTOR]
SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 4.0
#: after a rejected step: SAFETY * err^(-REJECT_EXPONENT), at least REJECT_MIN_FACTOR
#: (1/3: the error estimate of ROS34PW2 is of order 2; kept for both methods)
REJECT_EXPONENT = 1.0 / 3.0
REJECT_MIN_FACTOR = 0.1
#: step factor after a non-finite trial step and after a singular iteration matrix
NONFINITE_FACTOR = 0.1
SINGULAR_FACTOR = 0.25
#: error norm given to a non-finite trial step (rejected) and floor of an accepted one
NONFINITE_ERROR = 1.0e10
ERROR_NORM_FLOOR = 1.0e-10
#: PI control of Shampine's method (Gustafsson): SAFETY * err^(-PI_ALPHA/4) * err_prev^(PI_BETA/4)
PI_ALPHA = 0.7
PI_BETA = 0.4
#: the run stops after this many consecutive rejected steps
MAX_CONSECUTIVE_REJECTS = 60
#: the run stops when a step falls below this fraction of a revolution (at standstill: of the
#: time scale MAX_STEP_S / MAX_STEP_FRACTION_OF_REV, 32 ms)
STEP_COLLAPSE_FRACTION = 1.0e-12

# integrator status codes
ST_RUNNING = 0
ST_STEP_COLLAPSE = 1
ST_NONFINITE = 2
ST_TOO_MANY_REJECTS = 3
STATUS_TEXT = {
    ST_RUNNING: "ok",
    ST_STEP_COLLAPSE: (
        f"step size collapsed below {STEP_COLLAPSE_FRACTION:g} of a revolution "
        f"(or of {1e3 * MAX_STEP_S / MAX_STEP_FRACTION_OF_REV:g} ms at standstill)"
    ),
    ST_NONFINITE: "non-finite state or load",
    ST_TOO_MANY_REJECTS: f"more than {MAX_CONSECUTIVE_REJECTS} consecutive rejected steps",
}

# layout of the integrator's persistent float state (``ws``)
(
    W_T0,
    W_T1,
    W_H,
    W_NSTEP,
    W_NREJ,
    W_NFEV,
    W_NJEV,
    W_STATUS,
    W_HMAX,
    W_METHOD,
    W_GROW,
    W_ENPREV,
    W_PI,
    W_TLAND,
) = range(14)
N_WS = 14
#: integrators (ws[W_METHOD])
METHOD_ROS34PW2 = 0  # Rang & Angermann: order 3 (2), W-method, L-stable, 3 new f per step
METHOD_SHAMPINE4 = 1  # Shampine (1982) Rosenbrock: order 4 (3), A-stable, 2 new f per step, exact J
#: columns of the sample rows written by :func:`advance`
SAMPLE_COLUMNS = (
    "t",
    "gamma_xi",
    "gamma_eta",
    "u_z",
    "gamma_xi_dot",
    "gamma_eta_dot",
    "u_z_dot",
    "shaft_angle",
    "shaft_speed",
    "h_min",
    "h_min_at_inner",
    "contact_f_z",
    "contact_m_xi",
    "contact_m_eta",
)
N_SAMPLE_COLS = len(SAMPLE_COLUMNS)


@njit(cache=CACHE, inline="always")
def _table_eval(coeffs, x0, dx, x):
    """P_c and d P_c / dx at x = h/sigma.

    ``coeffs[i]`` holds, for interval i, the cubic of P_c (0-3) then of log P_c (4-7;
    used only below the table, where log P_c is extrapolated linearly). One row per
    interval keeps an evaluation inside one cache line.
    """
    n = coeffs.shape[0]
    if x < x0:
        p = math.exp(coeffs[0, 7] + coeffs[0, 6] * (x - x0))
        return p, p * coeffs[0, 6]
    i = int((x - x0) / dx)
    if i > n - 1:
        i = n - 1
    t = x - (x0 + i * dx)
    c0 = coeffs[i, 0]
    c1 = coeffs[i, 1]
    c2 = coeffs[i, 2]
    c3 = coeffs[i, 3]
    return ((c0 * t + c1) * t + c2) * t + c3, (3.0 * c0 * t + 2.0 * c1) * t + c2


#: lines per block of :func:`loads`' scratch rows: a compile-time row stride, so that LLVM sees
#: that the rows do not overlap and vectorises the loops over the lines (any N_theta: blocks)
LB = 32
# rows of the per-line scratch of loads: the line's geometry, then its radial sums
(
    L_ST,
    L_CT,
    L_W,
    L_G,
    L_GTH,
    L_A,
    L_HI,
    L_HO,
    L_HM,
    L_HIF,
    L_HOF,
    L_HMF,
    L_HIF2,
    L_INVHOHI,
    L_INVHM,
    L_FI,
    L_FO,
    L_FM,
    # film sums (wq = weight, k = 0 on cavitated nodes): wq r^2 p_f, wq r p_f
    L_P2,
    L_P1,
    # the Jacobian's: wq r^(2,1) qq, wq r^(2,1) qq (1/(h_o+h) - 1/(h_o+h_i)), wq r^(2,1) p_d,
    # wq r^(1,2,3) dP/dh, wq r^(1,2,3) dam/h^2
    L_Q2,
    L_Q1,
    L_O2,
    L_O1,
    L_D2,
    L_D1,
    L_H1,
    L_H2,
    L_H3,
    L_G1,
    L_G2,
    L_G3,
    # contact sums: w r^(2,1) P_c, w r^(2,1) dP_c/dh, w r^(3,2) dP_c/dh
    L_C2P,
    L_C1P,
    L_C2H,
    L_C1H,
    L_C2HR,
    L_C1HR,
    # the contact slots (lines that can touch): line index, h_i, h_o - h_i, s0, s1 - s0, and
    # their sums as above
    L_KLINE,
    L_KHI,
    L_KDH,
    L_KS0,
    L_KSPAN,
    L_K2P,
    L_K1P,
    L_K2H,
    L_K1H,
    L_K2HR,
) = range(48)
N_L = 48


def _line_scratch_typer(typingctx):
    """Pointer to N_L x LB doubles on the stack of the calling kernel (uninitialised).

    :func:`loads`' scratch rows: an ``np.empty`` costs a heap allocation and its release on
    every call (measured 100 ns, 10 % of a right-hand side), a stack buffer nothing. A raw
    pointer rather than an array: kernels compiled without NRT can hold it.
    """
    sig = types.CPointer(types.float64)()

    def codegen(context, builder, signature, args):
        ty = context.get_value_type(types.float64)
        return cgutils.alloca_once(builder, ty, size=N_L * LB, name="line_scratch")

    return sig, codegen


_line_scratch: Any = intrinsic(_line_scratch_typer)


@register_jitable(inline="always")
def _below_cut(hi, dh, h_cut):
    """(s0, span): where on a line the gap is below ``h_cut``, s in [s0, s0 + span].

    The line's gap is h = hi + dh s on s in [0, 1] (the dam from r_i to r_o); the caller knows
    that some of it is below ``h_cut``. Shared by :func:`loads` and :func:`film_losses`.
    """
    s0 = 0.0
    s1 = 1.0
    if dh > 0.0:
        sc = (h_cut - hi) / dh
        if sc < 1.0:
            s1 = sc
    elif dh < 0.0:
        sc = (h_cut - hi) / dh
        if sc > 0.0:
            s0 = sc
    return s0, s1 - s0


@register_jitable(inline="always")
def _graded_lines(c, y, tq, jb, m, L):
    """The geometry of lines jb .. jb + m - 1 of the graded circumferential grid at state y.

    Into the scratch rows (``L``: row k, line jj at L[k * LB + jj]) L_ST, L_CT (sin, cos
    theta_j), L_W (weight w_j), L_G, L_GTH (the tilt term g of the gap h = c0 + u_z +
    beta (r - r_i) + r g and its d/dtheta), L_A = n g_theta + 2 g_t (n h_theta + 2 h_t =
    r A + 2 u_z'), L_HI, L_HO, L_HM (h at r_i, r_o, r_m) and L_HIF, L_HOF, L_HMF (the same
    floored at the film floor). The graded grid about the thinnest line (model.theta_grid):
    grading eps at this relative tilt (model.grid_grading), nodes theta_j = theta0 + phi_j
    with cos/sin phi_j formed from the tabulated half angles of the uniform nodes
    (tan(phi/2) = eps tan(u/2)), sin/cos theta_j by angle addition, weight w_j of the
    mapping per line (model.theta_quadrature). Shared by :func:`loads` and
    :func:`film_losses` (inlined into both, compiled with their flags; a plain function
    registered for jitted callers, not a kernel entry point of its own).
    """
    ri = c[C_RI]
    ro = c[C_RO]
    dr = ro - ri
    rm = 0.5 * (ri + ro)
    beta = c[C_BETA]
    gr = c[C_GR]
    floor = c[C_HFLOOR]
    psi = y[6]
    n = y[7]
    cp = math.cos(psi)
    sp = math.sin(psi)
    a = y[0] - gr * cp
    b = y[1] - gr * sp
    ad = y[3] + gr * n * sp
    bd = y[4] - gr * n * cp
    # the line of thinnest film, theta0 = atan2(b, a) - pi/2: sin theta0 = -a/|g|,
    # cos theta0 = b/|g| (no atan2, sin, cos; theta0 = -pi/2 at zero tilt, as atan2(0, 0) = 0)
    g_abs = math.sqrt(a * a + b * b)
    if g_abs > 0.0:
        sth0 = -a / g_abs
        cth0 = b / g_abs
    else:
        sth0 = -1.0
        cth0 = 0.0
    eps = c[C_TGRADE]
    gain = c[C_TGAIN]
    if gain != 0.0:
        e4 = eps * eps * eps * eps
        v = 1.0 + gain * g_abs
        eps = math.sqrt(math.sqrt((e4 + 1.0 / (v * v)) / (1.0 + e4)))  # ** 0.25 without pow
    # the grid in force: nt columns of the table from q0 (model.refine_grid)
    q0 = int(c[C_TQ0])
    nt = int(c[C_TQN])
    # qn = (-(1 - eps) / (1 + eps)) ** nt by squaring (** calls pow)
    qb = -(1.0 - eps) / (1.0 + eps)
    qn = 1.0
    e = nt
    while e > 0:
        if e & 1:
            qn *= qb
        qb *= qb
        e >>= 1
    w_scale = (2.0 * math.pi / nt) * eps * ((1.0 - qn) / (1.0 + qn))
    e2 = eps * eps
    base = c[C_C0] + y[2]
    hb_o = base + beta * dr
    hb_m = base + 0.5 * beta * dr
    for jj in range(m):
        j = q0 + jb + jj
        c2 = tq[TQ_C2, j]
        s2 = tq[TQ_S2, j]
        inv_d = 1.0 / (c2 + e2 * s2)
        cphi = (c2 - e2 * s2) * inv_d
        sphi = 2.0 * eps * tq[TQ_SC, j] * inv_d
        st = sth0 * cphi + cth0 * sphi
        ct = cth0 * cphi - sth0 * sphi
        g = a * st - b * ct
        g_th = a * ct + b * st
        g_t = ad * st - bd * ct
        hi = base + ri * g
        ho = hb_o + ro * g
        hm = hb_m + rm * g
        L[L_ST * LB + jj] = st
        L[L_CT * LB + jj] = ct
        L[L_W * LB + jj] = w_scale * inv_d
        L[L_G * LB + jj] = g
        L[L_GTH * LB + jj] = g_th
        L[L_A * LB + jj] = n * g_th + 2.0 * g_t
        L[L_HI * LB + jj] = hi
        L[L_HO * LB + jj] = ho
        L[L_HM * LB + jj] = hm
        L[L_HIF * LB + jj] = hi if hi > floor else floor
        L[L_HOF * LB + jj] = ho if ho > floor else floor
        L[L_HMF * LB + jj] = hm if hm > floor else floor


@njit(
    cache=CACHE,
    fastmath={"contract", "arcp", "reassoc", "nsz"},
    error_model="numpy",
    inline="always",
)
def loads(ka, y, want_jac, out_total, out_contact, dload):
    """Film + contact loads (M_xi, M_eta, F_z) at state y, and d loads / d v.

    v = (u_z, a, b, u_z', a', b', n) are the kinematic variables of film_geometry;
    ``ka`` the run's :class:`model.KernelArrays`: ``fq`` the radial rule of the film
    (:func:`model.fluid_quadrature`; no columns: the contact alone), ``cx``, ``cw``
    the Gauss-Legendre rule on [0, 1] of the contact, ``tq`` the half angles of the uniform
    circumferential nodes (:func:`model.theta_table`) that the graded rule is formed from;
    ``dload`` (3 x 10) is filled only when ``want_jac``: columns 0-6 the derivatives of
    the total loads with respect to v, columns 7-9 those of the contact loads alone with
    respect to (u_z, a, b) (contact depends on the gap only), used for their time rate.

    Compiled with fastmath *without* nnan/ninf: reassociation and FMA contraction change
    results in the last bits only (tests hold the numpy model to 1e-11) and are worth 20 %
    of the cost; a NaN or inf still propagates to the caller's finiteness checks.

    Laid out for the vectoriser (measured, bench/bench_kernel.py, 32 x 5 x 6: rhs 1.87 -> 0.64
    us, rhs + Jacobian 3.41 -> 1.12 us, with the rest of docs/performance.md "Vectorised
    loads"): the per-line quantities go to scratch rows on the stack first (_graded_lines), the
    film is summed node by node with the lines as the inner loop (contiguous rows, no branch:
    the floors and the cavitation clip are selects, a cavitated node's derivatives masked by
    its weight), the contact node by node over slots holding the lines that can touch (the
    table lookup as gathers), and one pass projects every line's sums. The numpy error model
    matters: numba's default tests every float division for zero, and that branch alone kept
    every loop scalar (1.65 -> 1.04 us). Inlined into :func:`rhs_jac` (and compiled with its
    flags: the same fastmath, the numpy error model, no NRT). The Jacobian's radial sums are
    the distinct ones only (sum wq r^2 d equals the r-weighted sum wq r d r): 12, not 18.
    """
    c = ka.c
    coeffs = ka.coeffs
    fq = ka.fq
    cx = ka.cx
    cw = ka.cw
    tq = ka.tq
    ri = c[C_RI]
    ro = c[C_RO]
    dr = ro - ri
    rm = 0.5 * (ri + ro)
    c0 = c[C_C0]
    beta = c[C_BETA]
    p_i = c[C_PI]
    p_o = c[C_PO]
    dp = p_o - p_i
    mu = c[C_MU]
    sigma = c[C_SIGMA]
    inv_sigma = 1.0 / sigma
    h_cut = c[C_HCUT]
    tx0 = c[C_TX0]
    tdx = c[C_TDX]
    floor = c[C_HFLOOR]
    tilt_free = c[C_HSMODEL] == HS_TILT_FREE  # Eq. 15 read as the linear profile (flat face)
    # Eq. 15's h_i, h_o terms of the Jacobian vanish for the linear profile
    ktf = 0.0 if tilt_free else 1.0
    n = y[7]
    uzd = y[5]
    # the radial rule in force: columns q0 .. q0 + nr - 1 of fq (model.refine_grid); none in
    # a table without columns (the contact alone)
    q0 = int(c[C_RQ0])
    nr = int(c[C_RQN]) if fq.shape[1] > 0 else 0
    nc = cx.shape[0]
    nt = int(c[C_TQN])  # the lines in force (model.refine_grid)
    base = c0 + y[2]
    t0 = t1 = t2 = 0.0
    k0 = k1 = k2 = 0.0
    m00 = m01 = m02 = m03 = m04 = m05 = m06 = m07 = m08 = m09 = 0.0
    m10 = m11 = m12 = m13 = m14 = m15 = m16 = m17 = m18 = m19 = 0.0
    f0 = f1 = f2 = f3 = f4 = f5 = f6 = f7 = f8 = f9 = 0.0
    L = _line_scratch()  # row k, line jj: L[k * LB + jj]
    for jb in range(0, nt, LB):
        m = min(LB, nt - jb)
        # ---- per line: geometry and floors (shared with film_losses), the line factors of
        # the Jacobian
        _graded_lines(c, y, tq, jb, m, L)
        for jj in range(m):
            hi = L[L_HI * LB + jj]
            ho = L[L_HO * LB + jj]
            hm = L[L_HM * LB + jj]
            hi_f = L[L_HIF * LB + jj]
            ho_f = L[L_HOF * LB + jj]
            hm_f = L[L_HMF * LB + jj]
            inv_hohi = 1.0 / (ho_f + hi_f)
            inv_hm = 1.0 / hm_f
            L[L_HIF2 * LB + jj] = hi_f * hi_f * inv_hohi
            L[L_INVHOHI * LB + jj] = inv_hohi
            L[L_INVHM * LB + jj] = inv_hm
            # (1/0 masks: a branch here would keep the loop scalar)
            L[L_FI * LB + jj] = (-dp * ktf) * (2.0 / hi_f - inv_hohi) * (1.0 if hi > floor else 0.0)
            L[L_FO * LB + jj] = (-dp * ktf) * (1.0 if ho > floor else 0.0)
            L[L_FM * LB + jj] = -inv_hm * (1.0 if hm > floor else 0.0)
            L[L_P2 * LB + jj] = 0.0
            L[L_P1 * LB + jj] = 0.0
            L[L_C2P * LB + jj] = 0.0
            L[L_C1P * LB + jj] = 0.0
        # ---- film, node by node; the lines are the inner (vectorised) loop
        if want_jac:
            for jj in range(m):
                L[L_Q2 * LB + jj] = 0.0
                L[L_Q1 * LB + jj] = 0.0
                L[L_O2 * LB + jj] = 0.0
                L[L_O1 * LB + jj] = 0.0
                L[L_D2 * LB + jj] = 0.0
                L[L_D1 * LB + jj] = 0.0
                L[L_H1 * LB + jj] = 0.0
                L[L_H2 * LB + jj] = 0.0
                L[L_H3 * LB + jj] = 0.0
                L[L_G1 * LB + jj] = 0.0
                L[L_G2 * LB + jj] = 0.0
                L[L_G3 * LB + jj] = 0.0
                L[L_C2H * LB + jj] = 0.0
                L[L_C1H * LB + jj] = 0.0
                L[L_C2HR * LB + jj] = 0.0
                L[L_C1HR * LB + jj] = 0.0
        for q in range(q0, q0 + nr):
            r = fq[FQ_R, q]
            w1 = fq[FQ_W, q] * r
            w2 = fq[FQ_W, q] * fq[FQ_R2, q]
            w3 = w2 * r
            hq = base + beta * fq[FQ_RMRI, q]
            q1 = fq[FQ_1MS, q]
            kd = -3.0 * mu * fq[FQ_DAM, q]
            u2 = 2.0 * uzd
            if not want_jac:
                for jj in range(m):
                    h0 = hq + r * L[L_G * LB + jj]
                    h = floor if h0 < floor else h0
                    inv_h = 1.0 / h
                    qq = (
                        q1
                        if tilt_free
                        else q1 * L[L_HIF2 * LB + jj] * (L[L_HOF * LB + jj] + h) * inv_h * inv_h
                    )  # Eq. 15 (regular form; tilt-free: P_s linear in r, independent of h)
                    p_s = p_o - dp * qq
                    p_d = (
                        kd * (r * L[L_A * LB + jj] + u2) * L[L_INVHM * LB + jj] * inv_h * inv_h
                    )  # Eq. 18
                    p_f = p_s + p_d  # Eq. 19
                    p_f = 0.0 if p_f <= 0.0 else p_f  # cavitation (NaN passes)
                    L[L_P2 * LB + jj] += w2 * p_f
                    L[L_P1 * LB + jj] += w1 * p_f
            else:
                for jj in range(m):
                    h0 = hq + r * L[L_G * LB + jj]
                    h_on = 0.0 if h0 < floor else 1.0
                    h = floor if h0 < floor else h0
                    inv_h = 1.0 / h
                    inv_hoh = 1.0 / (L[L_HOF * LB + jj] + h)
                    qq = (
                        q1
                        if tilt_free
                        else q1 * L[L_HIF2 * LB + jj] * (L[L_HOF * LB + jj] + h) * inv_h * inv_h
                    )
                    p_s = p_o - dp * qq
                    gd = kd * inv_h * inv_h
                    p_d = (r * L[L_A * LB + jj] + u2) * L[L_INVHM * LB + jj] * gd
                    p_f = p_s + p_d
                    keep = 0.0 if p_f <= 0.0 else 1.0
                    p_f = 0.0 if p_f <= 0.0 else p_f
                    d_h = (ktf * (-dp * qq * (inv_hoh - 2.0 * inv_h)) - 2.0 * p_d * inv_h) * h_on
                    k1w = keep * w1
                    k2w = keep * w2
                    k3w = keep * w3
                    qo = qq * (inv_hoh - L[L_INVHOHI * LB + jj])
                    L[L_P2 * LB + jj] += w2 * p_f
                    L[L_P1 * LB + jj] += w1 * p_f
                    L[L_Q2 * LB + jj] += k2w * qq
                    L[L_Q1 * LB + jj] += k1w * qq
                    L[L_O2 * LB + jj] += k2w * qo
                    L[L_O1 * LB + jj] += k1w * qo
                    L[L_D2 * LB + jj] += k2w * p_d
                    L[L_D1 * LB + jj] += k1w * p_d
                    L[L_H1 * LB + jj] += k1w * d_h
                    L[L_H2 * LB + jj] += k2w * d_h
                    L[L_H3 * LB + jj] += k3w * d_h
                    L[L_G1 * LB + jj] += k1w * gd
                    L[L_G2 * LB + jj] += k2w * gd
                    L[L_G3 * LB + jj] += k3w * gd
        # ---- contact on the part of a line below h_cut (only lines that can touch): the lines
        # are gathered into slots and summed node by node with the slots as the inner loop
        # (measured: the contact part of a rhs 0.44 -> 0.29 us, the table lookups as gathers);
        # a line reaching below the table (x < x0: P_c extrapolated by exp) line by line instead
        nl = 0
        for jj in range(m):
            hi = L[L_HI * LB + jj]
            ho = L[L_HO * LB + jj]
            hmin_line = hi if hi < ho else ho
            if not hmin_line < h_cut:  # (a NaN line too: no table lookup at x = NaN)
                continue
            dh = ho - hi
            s0, span = _below_cut(hi, dh, h_cut)
            if hmin_line * inv_sigma >= tx0:
                L[L_KLINE * LB + nl] = jj
                L[L_KHI * LB + nl] = hi
                L[L_KDH * LB + nl] = dh
                L[L_KS0 * LB + nl] = s0
                L[L_KSPAN * LB + nl] = span
                L[L_K2P * LB + nl] = 0.0
                L[L_K1P * LB + nl] = 0.0
                L[L_K2H * LB + nl] = 0.0
                L[L_K1H * LB + nl] = 0.0
                L[L_K2HR * LB + nl] = 0.0
                nl += 1
                continue
            c2_p = c1_p = 0.0
            c2_h = c1_h = c2_hr = 0.0
            for q in range(nc):
                s = s0 + span * cx[q]
                wq = cw[q] * span * dr
                r = ri + dr * s
                x = (hi + dh * s) * inv_sigma
                pc, dpc = _table_eval(coeffs, tx0, tdx, x)
                w1 = wq * r
                w2 = w1 * r
                c2_p += w2 * pc
                c1_p += w1 * pc
                d_h = dpc * inv_sigma
                c2_h += w2 * d_h
                c1_h += w1 * d_h
                c2_hr += w2 * r * d_h
            L[L_C2P * LB + jj] = c2_p
            L[L_C1P * LB + jj] = c1_p
            if want_jac:
                L[L_C2H * LB + jj] = c2_h
                L[L_C1H * LB + jj] = c1_h
                L[L_C2HR * LB + jj] = c2_hr
                L[L_C1HR * LB + jj] = c2_h  # sum w r^2 dP_c/dh
        if nl > 0:
            n_tab = coeffs.shape[0]
            inv_tdx = 1.0 / tdx
            for q in range(nc):
                xq = cx[q]
                wq0 = cw[q] * dr
                for ll in range(nl):
                    # _table_eval without its branch: x >= x0 on these lines
                    span = L[L_KSPAN * LB + ll]
                    s = L[L_KS0 * LB + ll] + span * xq
                    wq = wq0 * span
                    r = ri + dr * s
                    x = (L[L_KHI * LB + ll] + L[L_KDH * LB + ll] * s) * inv_sigma
                    i = int((x - tx0) * inv_tdx)
                    i = n_tab - 1 if i > n_tab - 1 else i
                    t = x - (tx0 + i * tdx)
                    a3 = coeffs[i, 0]
                    a2 = coeffs[i, 1]
                    a1 = coeffs[i, 2]
                    pc = ((a3 * t + a2) * t + a1) * t + coeffs[i, 3]
                    w1 = wq * r
                    w2 = w1 * r
                    L[L_K2P * LB + ll] += w2 * pc
                    L[L_K1P * LB + ll] += w1 * pc
                    if want_jac:
                        d_h = ((3.0 * a3 * t + 2.0 * a2) * t + a1) * inv_sigma
                        L[L_K2H * LB + ll] += w2 * d_h
                        L[L_K1H * LB + ll] += w1 * d_h
                        L[L_K2HR * LB + ll] += w2 * r * d_h
            for ll in range(nl):
                jj = int(L[L_KLINE * LB + ll])
                L[L_C2P * LB + jj] = L[L_K2P * LB + ll]
                L[L_C1P * LB + jj] = L[L_K1P * LB + ll]
                if want_jac:
                    L[L_C2H * LB + jj] = L[L_K2H * LB + ll]
                    L[L_C1H * LB + jj] = L[L_K1H * LB + ll]
                    L[L_C2HR * LB + jj] = L[L_K2HR * LB + ll]
                    L[L_C1HR * LB + jj] = L[L_K2H * LB + ll]  # sum w r^2 dP_c/dh
        # ---- project on the basis (r^2 sin th, -r^2 cos th, r), with the line's weight
        for jj in range(m):
            wj = L[L_W * LB + jj]
            wst = wj * L[L_ST * LB + jj]
            wct = wj * L[L_CT * LB + jj]
            c2_p = L[L_C2P * LB + jj]
            c1_p = L[L_C1P * LB + jj]
            s2 = L[L_P2 * LB + jj] + c2_p
            t0 += s2 * wst
            t1 -= s2 * wct
            t2 += wj * (L[L_P1 * LB + jj] + c1_p)
            k0 += c2_p * wst
            k1 -= c2_p * wct
            k2 += wj * c1_p
        if want_jac:
            for jj in range(m):
                wj = L[L_W * LB + jj]
                st = L[L_ST * LB + jj]
                ct = L[L_CT * LB + jj]
                wst = wj * st
                wct = wj * ct
                fi = L[L_FI * LB + jj]
                fo = L[L_FO * LB + jj]
                fm = L[L_FM * LB + jj]
                ihm = L[L_INVHM * LB + jj]
                # the d/dh_theta, d/dh_t and d/dn sums are multiples of sum wq r^k dam/h^2
                kth = n * ihm
                ktt = 2.0 * ihm
                kn = L[L_GTH * LB + jj] * ihm
                c2h = L[L_C2H * LB + jj]
                c1h = L[L_C1H * LB + jj]
                c2hr = L[L_C2HR * LB + jj]
                c1hr = L[L_C1HR * LB + jj]
                g1 = L[L_G1 * LB + jj]
                g2 = L[L_G2 * LB + jj]
                g3 = L[L_G3 * LB + jj]
                # moments (weights r^2): M_xi with w st, M_eta with -w ct
                si = fi * L[L_Q2 * LB + jj]
                so = fo * L[L_O2 * LB + jj]
                sm = fm * L[L_D2 * LB + jj]
                lin = ri * si + ro * so + rm * sm + L[L_H3 * LB + jj] + c2hr
                sthr = kth * g3
                b0 = si + so + sm + L[L_H2 * LB + jj] + c2h
                b1 = st * lin + ct * sthr
                b2 = -ct * lin + st * sthr
                b3 = ktt * g2
                b4 = st * ktt * g3
                b5 = -ct * ktt * g3
                b6 = kn * g3
                b8 = st * c2hr
                b9 = -ct * c2hr
                m00 += wst * b0
                m01 += wst * b1
                m02 += wst * b2
                m03 += wst * b3
                m04 += wst * b4
                m05 += wst * b5
                m06 += wst * b6
                m07 += wst * c2h
                m08 += wst * b8
                m09 += wst * b9
                m10 -= wct * b0
                m11 -= wct * b1
                m12 -= wct * b2
                m13 -= wct * b3
                m14 -= wct * b4
                m15 -= wct * b5
                m16 -= wct * b6
                m17 -= wct * c2h
                m18 -= wct * b8
                m19 -= wct * b9
                # axial force (weights r)
                si = fi * L[L_Q1 * LB + jj]
                so = fo * L[L_O1 * LB + jj]
                sm = fm * L[L_D1 * LB + jj]
                lin = ri * si + ro * so + rm * sm + L[L_H2 * LB + jj] + c1hr
                sthr = kth * g2
                f0 += wj * (si + so + sm + L[L_H1 * LB + jj] + c1h)
                f1 += wj * (st * lin + ct * sthr)
                f2 += wj * (-ct * lin + st * sthr)
                f3 += wj * ktt * g1
                f4 += wj * st * ktt * g2
                f5 -= wj * ct * ktt * g2
                f6 += wj * kn * g2
                f7 += wj * c1h
                f8 += wj * st * c1hr
                f9 -= wj * ct * c1hr
    out_total[0] = t0
    out_total[1] = t1
    out_total[2] = t2
    out_contact[0] = k0
    out_contact[1] = k1
    out_contact[2] = k2
    if want_jac:
        dload[0, 0] = m00
        dload[0, 1] = m01
        dload[0, 2] = m02
        dload[0, 3] = m03
        dload[0, 4] = m04
        dload[0, 5] = m05
        dload[0, 6] = m06
        dload[0, 7] = m07
        dload[0, 8] = m08
        dload[0, 9] = m09
        dload[1, 0] = m10
        dload[1, 1] = m11
        dload[1, 2] = m12
        dload[1, 3] = m13
        dload[1, 4] = m14
        dload[1, 5] = m15
        dload[1, 6] = m16
        dload[1, 7] = m17
        dload[1, 8] = m18
        dload[1, 9] = m19
        dload[2, 0] = f0
        dload[2, 1] = f1
        dload[2, 2] = f2
        dload[2, 3] = f3
        dload[2, 4] = f4
        dload[2, 5] = f5
        dload[2, 6] = f6
        dload[2, 7] = f7
        dload[2, 8] = f8
        dload[2, 9] = f9


@njit(  # type: ignore[call-overload]  # _nrt: numba's flag, not in its stubs
    cache=CACHE,
    fastmath={"contract", "arcp", "reassoc", "nsz"},
    error_model="numpy",
    _nrt=False,
)
def rhs_jac(ka, y, want_jac, dy, jac, tot, con, dload):
    """Equations of motion (Eqs. 1-3) as dy = f(y), and J = df/dy when ``want_jac``.

    Callers pass ``want_jac`` as a run-time flag even where it is constant (``n > 0`` for True,
    ``n < 0`` for False, marked (*)): a literal True or False has numba compile a specialisation
    of this kernel for each, with :func:`loads` inlined and vectorised in every one, and the first
    compilation of the kernels took 35 s of CPU instead of 15 s (measured; the flag costs 4 % of
    the integration's speed, docs/performance.md "Vectorised loads").
    """
    loads(ka, y, want_jac, tot, con, dload)
    c = ka.c
    it = c[C_IT]
    ks = c[C_KS]
    ds = c[C_DS]
    m = c[C_M]
    ksz = c[C_KSZ]
    dsz = c[C_DSZ]
    dy[0] = y[3]
    dy[1] = y[4]
    dy[2] = y[5]
    dy[3] = (ks * c[C_GST] + tot[0] - ds * y[3] - ks * y[0]) / it  # Eq. 1
    dy[4] = (tot[1] - ds * y[4] - ks * y[1]) / it  # Eq. 2
    dy[5] = (tot[2] - c[C_FCLS] - dsz * y[5] - ksz * y[2]) / m  # Eq. 3
    dy[6] = y[7]
    dy[7] = c[C_ACCEL]
    if not want_jac:
        return
    gr = c[C_GR]
    psi = y[6]
    n = y[7]
    sp = math.sin(psi)
    cp = math.cos(psi)
    for i in range(8):
        for k in range(8):
            jac[i, k] = 0.0
    jac[0, 3] = 1.0
    jac[1, 4] = 1.0
    jac[2, 5] = 1.0
    jac[6, 7] = 1.0
    scale = (1.0 / it, 1.0 / it, 1.0 / m)
    for k in range(3):
        d = dload
        row = 3 + k
        sc = scale[k]
        jac[row, 0] += sc * d[k, 1]
        jac[row, 1] += sc * d[k, 2]
        jac[row, 2] += sc * d[k, 0]
        jac[row, 3] += sc * d[k, 4]
        jac[row, 4] += sc * d[k, 5]
        jac[row, 5] += sc * d[k, 3]
        jac[row, 6] += sc * (
            d[k, 1] * gr * sp - d[k, 2] * gr * cp + d[k, 4] * gr * n * cp + d[k, 5] * gr * n * sp
        )
        jac[row, 7] += sc * (d[k, 6] + d[k, 4] * gr * sp - d[k, 5] * gr * cp)
    jac[3, 0] -= ks / it
    jac[3, 3] -= ds / it
    jac[4, 1] -= ks / it
    jac[4, 4] -= ds / it
    jac[5, 2] -= ksz / m
    jac[5, 5] -= dsz / m


@njit(cache=CACHE)
def _lu_factor(a, piv):
    """In-place LU with partial pivoting of a small dense matrix (8x8 here); False if singular."""
    n = a.shape[0]
    for k in range(n):
        p = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > amax:
                amax = abs(a[i, k])
                p = i
        piv[k] = p
        if amax == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
    return True


@njit(cache=CACHE)
def _lu_solve(a, piv, b):
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(1, n):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]


@njit(cache=CACHE)
def contact_end(c, y, con, dload, out):
    """Contact loads at y and their time rate, for the dense output of contact (``out``: 6).

    ``con`` and ``dload`` come from :func:`loads` at y with ``want_jac``. Contact depends
    on the gap only, i.e. on (u_z, a, b) with a = gamma_xi - gamma_r cos psi,
    b = gamma_eta - gamma_r sin psi, so d con / dt = sum over those of (d con / d v) v'.
    """
    gr = c[C_GR]
    sp = math.sin(y[6])
    cp = math.cos(y[6])
    ad = y[3] + gr * y[7] * sp
    bd = y[4] - gr * y[7] * cp
    for k in range(3):
        out[k] = con[k]
        out[3 + k] = dload[k, 7] * y[5] + dload[k, 8] * ad + dload[k, 9] * bd


@njit(cache=CACHE)
def _sample_row(c, t, y, row, cl, w00, w10, w01, w11):
    """Fill one output row at state y.

    Contact loads are the cubic Hermite interpolant, in time, of their values and rates at
    the two ends of the step (``cl`` rows 0 and 1, weights w.. with the step length folded
    into w10, w11): the same dense output as the state's, instead of a fresh integration
    over the face per sample (which cost 20 % of a set-1 live run at 20480 samples/s). The
    axial force is kept >= 0 (a cubic may dip below zero where contact starts or ends).
    """
    row[0] = t
    for i in range(8):
        row[1 + i] = y[i]
    gr = c[C_GR]
    a = y[0] - gr * math.cos(y[6])
    b = y[1] - gr * math.sin(y[6])
    g = math.sqrt(a * a + b * b)
    inner = -c[C_RI] * g
    outer = c[C_BETA] * (c[C_RO] - c[C_RI]) - c[C_RO] * g
    if inner <= outer:
        row[9] = c[C_C0] + y[2] + inner
        row[10] = 1.0
    else:
        row[9] = c[C_C0] + y[2] + outer
        row[10] = 0.0
    fz = w00 * cl[0, 2] + w10 * cl[0, 5] + w01 * cl[1, 2] + w11 * cl[1, 5]
    row[11] = fz if fz > 0.0 else 0.0
    row[12] = w00 * cl[0, 0] + w10 * cl[0, 3] + w01 * cl[1, 0] + w11 * cl[1, 3]
    row[13] = w00 * cl[0, 1] + w10 * cl[0, 4] + w01 * cl[1, 1] + w11 * cl[1, 4]


@njit(cache=CACHE)
def _error_norm(err, y0, y1, scale, rtol, atol):
    acc = 0.0
    for i in range(6):
        yi = abs(y0[i]) if abs(y0[i]) > abs(y1[i]) else abs(y1[i])
        tol = atol + rtol * yi / scale[i]
        e = err[i] / scale[i] / tol
        acc += e * e
    return math.sqrt(acc / 6.0)


class StepWork(NamedTuple):
    """Scratch arrays of the trial steps, allocated once per call of :func:`advance`.

    ``k1`` .. ``k4`` the stages, ``yt`` the trial state (and the dense output's state between
    steps), ``ft`` f at a stage, ``tmp`` the stages' J sum (ROS34PW2), ``err`` the error
    estimate, ``wmat`` W = I - h gamma J (factored in place, pivots ``piv``), ``tot``, ``con``,
    ``dload`` the loads of a right-hand side and ``dummy_jac`` the Jacobian a stage does not form.
    """

    k1: np.ndarray
    k2: np.ndarray
    k3: np.ndarray
    k4: np.ndarray
    yt: np.ndarray
    ft: np.ndarray
    tmp: np.ndarray
    err: np.ndarray
    wmat: np.ndarray
    piv: np.ndarray
    tot: np.ndarray
    con: np.ndarray
    dload: np.ndarray
    dummy_jac: np.ndarray


@register_jitable
def step_work(n):
    """A :class:`StepWork` for states of ``n`` entries.

    Plain numpy when called from Python, compiled into :func:`advance`.
    """
    return StepWork(
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty(n),
        np.empty((n, n)),
        np.empty(n, dtype=np.int64),
        np.empty(3),
        np.empty(3),
        np.empty((3, 10)),
        np.empty((n, n)),
    )


class IntegratorState(NamedTuple):
    """The integrator's persistent arrays between calls of :func:`advance` (one run's).

    ``ws`` (:data:`N_WS` floats, ``W_*``: t0, t1, step, counters, status, h_max, method, ...);
    ``scale`` (8) the state's scales in the error norm; the last accepted step
    (``y0``, ``f0``) -> (``y1``, ``f1``); ``fn``, ``jac1``: f and J at y1 under the *current*
    controls (equal to f1 unless a control changed at t1; the pending step keeps interpolating
    with the f1 it was integrated with); ``cl`` (3 x 6): contact loads and their rates
    (:func:`contact_end`) at the step's start (row 0), its end as integrated (row 1) and at y1
    under the current controls (row 2), the same three roles as f0, f1 and fn.
    """

    ws: np.ndarray
    scale: np.ndarray
    y0: np.ndarray
    f0: np.ndarray
    y1: np.ndarray
    f1: np.ndarray
    fn: np.ndarray
    jac1: np.ndarray
    cl: np.ndarray


@njit(cache=CACHE, inline="always")
def _stage(ka, jac1, h, w, k_out):
    """One Rosenbrock-W stage at ``w.yt``: (I - h gamma J) k = h (f(yt) + J w.tmp)."""
    yt = w.yt
    tmp = w.tmp
    ft = w.ft
    n = yt.shape[0]
    # False (*)
    rhs_jac(ka, yt, n < 0, ft, w.dummy_jac, w.tot, w.con, w.dload)
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += jac1[i, k] * tmp[k]
        k_out[i] = h * (ft[i] + s)
    _lu_solve(w.wmat, w.piv, k_out)


# no NRT: the step functions allocate nothing, and the arrays they take out of the bundles would
# otherwise be increfed and decrefed (atomically) on every step
@njit(cache=CACHE, _nrt=False)  # type: ignore[call-overload]  # _nrt: numba's flag
def _ros34pw2_step(ka, y, fy, jac1, h, w):
    """One trial step of ROS34PW2 from (y, fy); ``w.wmat`` = I - h gamma J is factored.

    The new state goes to ``w.yt``, the error estimate to ``w.err``. False on a non-finite
    result.
    """
    n = y.shape[0]
    k1 = w.k1
    k2 = w.k2
    k3 = w.k3
    k4 = w.k4
    ynew = w.yt
    tmp = w.tmp
    err = w.err
    # stage 1
    for i in range(n):
        k1[i] = h * fy[i]
    _lu_solve(w.wmat, w.piv, k1)
    # stages 2-4
    for i in range(n):
        ynew[i] = y[i] + A21 * k1[i]
        tmp[i] = G21 * k1[i]
    _stage(ka, jac1, h, w, k2)
    for i in range(n):
        ynew[i] = y[i] + A31 * k1[i] + A32 * k2[i]
        tmp[i] = G31 * k1[i] + G32 * k2[i]
    _stage(ka, jac1, h, w, k3)
    for i in range(n):
        ynew[i] = y[i] + A41 * k1[i] + A42 * k2[i] + A43 * k3[i]
        tmp[i] = G41 * k1[i] + G42 * k2[i] + G43 * k3[i]
    _stage(ka, jac1, h, w, k4)
    finite = True
    for i in range(n):
        ynew[i] = y[i] + B1 * k1[i] + B2 * k2[i] + B3 * k3[i] + B4 * k4[i]
        err[i] = E1 * k1[i] + E2 * k2[i] + E3 * k3[i] + E4 * k4[i]
        if not math.isfinite(ynew[i]):
            finite = False
    return finite


@njit(cache=CACHE, _nrt=False)  # type: ignore[call-overload]  # _nrt: numba's flag
def _shampine_step(ka, y, fy, h, w):
    """One trial step of Shampine's order-4 Rosenbrock method from (y, fy).

    ``w.wmat`` = I - h gamma J is factored; (1/(gamma h) - J) g = v  is  g = gamma h W^-1 v.
    The new state goes to ``w.yt``, the error estimate to ``w.err``. Returns False on a
    non-finite result.
    """
    n = y.shape[0]
    g1 = w.k1
    g2 = w.k2
    g3 = w.k3
    g4 = w.k4
    ynew = w.yt
    err = w.err
    ft = w.ft
    wmat = w.wmat
    piv = w.piv
    gh = S_GAM * h
    for i in range(n):
        g1[i] = gh * fy[i]
    _lu_solve(wmat, piv, g1)
    for i in range(n):
        ynew[i] = y[i] + S_A21 * g1[i]
    rhs_jac(ka, ynew, n < 0, ft, w.dummy_jac, w.tot, w.con, w.dload)  # False (*)
    for i in range(n):
        g2[i] = gh * (ft[i] + S_C21 * g1[i] / h)
    _lu_solve(wmat, piv, g2)
    for i in range(n):
        ynew[i] = y[i] + S_A31 * g1[i] + S_A32 * g2[i]
    rhs_jac(ka, ynew, n < 0, ft, w.dummy_jac, w.tot, w.con, w.dload)  # False (*)
    for i in range(n):
        g3[i] = gh * (ft[i] + (S_C31 * g1[i] + S_C32 * g2[i]) / h)
    _lu_solve(wmat, piv, g3)
    for i in range(n):
        g4[i] = gh * (ft[i] + (S_C41 * g1[i] + S_C42 * g2[i] + S_C43 * g3[i]) / h)
    _lu_solve(wmat, piv, g4)
    finite = True
    for i in range(n):
        ynew[i] = y[i] + S_B1 * g1[i] + S_B2 * g2[i] + S_B3 * g3[i] + S_B4 * g4[i]
        err[i] = S_E1 * g1[i] + S_E2 * g2[i] + S_E3 * g3[i] + S_E4 * g4[i]
        if not math.isfinite(ynew[i]):
            finite = False
    return finite


# The entry points called once per chunk (advance, meters) take their bundles as plain tuples of
# the fields as well: numba types a plain tuple of arrays in C at the call, a namedtuple in
# Python, array by array (measured: 20-35 us more per call of advance, 5-7 % of a set-1 live run
# in 10 ms chunks). Simulation passes plain tuples; inside, the named bundles are rebuilt (free
# in compiled code) and used by their names.
@njit(cache=CACHE)
def advance(arrays, state, rtol, atol, sample_times, t_stop, out):
    """Integrate until every sample time <= t_stop is written and t1 >= t_stop.

    ``arrays``: the run's :class:`model.KernelArrays`; ``state``: its :class:`IntegratorState`,
    carried from call to call (either bundle may come as a plain tuple of its fields in order,
    as Simulation passes them: see the note above); ``rtol``, ``atol``: the error control's
    tolerances.
    Samples at ``sample_times`` (ascending, all > ws[W_T0]) are interpolated on the
    accepted step that contains them. Steps are never shortened to hit t_stop or a
    sample; only a t_stop with ``ws[W_HMAX] < 0`` (a hard stop: control change or
    ramp end) lands a step exactly on t_stop, and a step that would cross ``ws[W_TLAND]`` (the
    next such stop, beyond a soft t_stop; +inf for none) lands on it.

    Returns the number of sample rows written to ``out``. One loop over the steps, their
    samples and the step-size control, longer than 120 lines: the integrator's hot loop, where
    no call may cost what a split into functions would.
    """
    ka = KernelArrays(*arrays)
    st = IntegratorState(*state)
    c = ka.c
    ws = st.ws
    scale = st.scale
    y0 = st.y0
    f0 = st.f0
    y1 = st.y1
    f1 = st.f1
    fn = st.fn
    jac1 = st.jac1
    cl = st.cl
    n = 8
    method = int(ws[W_METHOD])
    hard = ws[W_HMAX] < 0.0
    h_max = abs(ws[W_HMAX])
    w = step_work(n)
    # the scratch taken out of its bundle once (not once per step)
    yt = w.yt
    wmat = w.wmat
    err = w.err
    piv = w.piv
    tot = w.tot
    con = w.con
    dload = w.dload
    ns = sample_times.shape[0]
    isample = 0
    consecutive_rejects = 0
    while True:
        # emit every sample inside the current step (t0, t1]
        t0 = ws[W_T0]
        t1 = ws[W_T1]
        dt = t1 - t0
        while isample < ns and sample_times[isample] <= t1 and sample_times[isample] <= t_stop:
            ts = sample_times[isample]
            if dt > 0.0:
                th = (ts - t0) / dt
                h00 = (1.0 + 2.0 * th) * (1.0 - th) ** 2
                h10 = th * (1.0 - th) ** 2 * dt
                h01 = th * th * (3.0 - 2.0 * th)
                h11 = th * th * (th - 1.0) * dt
            else:
                h00, h10, h01, h11 = 0.0, 0.0, 1.0, 0.0
            for i in range(n):
                yt[i] = h00 * y0[i] + h10 * f0[i] + h01 * y1[i] + h11 * f1[i]
            _sample_row(c, ts, yt, out[isample], cl, h00, h10, h01, h11)
            isample += 1
        if t1 >= t_stop and (isample >= ns or sample_times[isample] > t_stop):
            return isample
        if ws[W_STATUS] != ST_RUNNING:
            return isample
        # take one step from (t1, y1)
        h = ws[W_H]
        if h > h_max:
            h = h_max
        landing = False
        t_target = t_stop
        if hard and t1 + h >= t_stop:
            h = t_stop - t1
            landing = True
        elif ws[W_TLAND] > t1 and t1 + h >= ws[W_TLAND]:
            # the next control change lies beyond this call's (soft) t_stop: a step never
            # crosses it, so that a run advanced in any chunks lands where one long run does
            t_target = ws[W_TLAND]
            h = t_target - t1
            landing = True
        t_now = t1
        # Collapse threshold: STEP_COLLAPSE_FRACTION of a revolution; at (near) standstill, of the
        # h_max / MAX_STEP_FRACTION_OF_REV time scale instead (h_max = min(rev / 32, 1 ms)).
        # A short landing on a hard stop is fine.
        rev = min(2.0 * math.pi / max(abs(y1[7]), 1e-9), h_max / MAX_STEP_FRACTION_OF_REV)
        while True:
            if h < STEP_COLLAPSE_FRACTION * rev and not landing:
                ws[W_STATUS] = ST_STEP_COLLAPSE
                return isample
            gam = S_GAM if method == METHOD_SHAMPINE4 else GAMMA
            # W = I - h gamma J
            for i in range(n):
                for k in range(n):
                    wmat[i, k] = -h * gam * jac1[i, k]
                wmat[i, i] += 1.0
            if not _lu_factor(wmat, piv):
                h *= SINGULAR_FACTOR
                landing = False
                continue
            if method == METHOD_SHAMPINE4:
                finite = _shampine_step(ka, y1, fn, h, w)
                ws[W_NFEV] += 2
            else:
                finite = _ros34pw2_step(ka, y1, fn, jac1, h, w)
                ws[W_NFEV] += 3
            if finite:
                en = _error_norm(err, y1, yt, scale, rtol, atol)
            else:
                en = NONFINITE_ERROR
            if en <= 1.0:
                break
            ws[W_NREJ] += 1
            consecutive_rejects += 1
            if consecutive_rejects > MAX_CONSECUTIVE_REJECTS:
                ws[W_STATUS] = ST_TOO_MANY_REJECTS if finite else ST_NONFINITE
                return isample
            fac = SAFETY * en ** (-REJECT_EXPONENT) if finite else NONFINITE_FACTOR
            if fac < REJECT_MIN_FACTOR:
                fac = REJECT_MIN_FACTOR
            h *= fac
            landing = False
        rejected_now = consecutive_rejects > 0 and method == METHOD_SHAMPINE4
        consecutive_rejects = 0
        # accept: shift (y1, f1) -> (y0, f0), new point -> (y1, f1, jac1)
        for i in range(n):
            y0[i] = y1[i]
            f0[i] = fn[i]
            y1[i] = yt[i]
        # the grid refines itself once the relative tilt makes the contact band narrower than
        # its finest spacing (model.band_refinement_tilt, model.refine_grid: the same
        # operations, written here rather than called: numba's cache of this kernel is
        # invalidated by edits of this file only); at a step's end only, so that the
        # right-hand side is smooth within every step, whatever the chunks a run is advanced in
        ga = y1[0] - c[C_GR] * math.cos(y1[6])
        gb = y1[1] - c[C_GR] * math.sin(y1[6])
        if c[C_TLEFT] > 0.0 and ga * ga + gb * gb > c[C_TREFINE] * c[C_TREFINE]:
            c[C_TQ0] += c[C_TQN]
            c[C_TQN] *= 2.0
            c[C_TLEFT] -= 1.0
            c[C_TGRADE] *= 0.5
            c[C_TREFINE] = c[C_TREFINE] * 16.0 if c[C_TLEFT] > 0.0 else math.inf
            if c[C_RQREF] > 0.0:
                c[C_RQ0] = c[C_RQN]
                c[C_RQN] = c[C_RQREF]
                c[C_RQREF] = 0.0
        rhs_jac(ka, y1, n > 0, fn, jac1, tot, con, dload)  # True (*)
        for i in range(n):
            f1[i] = fn[i]
        for i in range(6):
            cl[0, i] = cl[2, i]
        contact_end(c, y1, con, dload, cl[2])
        for i in range(6):
            cl[1, i] = cl[2, i]
        ws[W_NFEV] += 1
        ws[W_NJEV] += 1
        finite = True
        for i in range(n):
            if not math.isfinite(fn[i]):
                finite = False
        ws[W_T0] = t_now
        ws[W_T1] = t_target if landing else t_now + h
        ws[W_NSTEP] += 1
        if not finite:
            ws[W_STATUS] = ST_NONFINITE
            return isample
        enc = en if en > ERROR_NORM_FLOOR else ERROR_NORM_FLOOR
        if method == METHOD_SHAMPINE4 and ws[W_PI] > 0.0 and ws[W_ENPREV] > 0.0:
            # PI step-size control (Gustafsson): damp the response to the error history
            fac = SAFETY * enc ** (-PI_ALPHA / 4.0) * ws[W_ENPREV] ** (PI_BETA / 4.0)
        else:
            fac = SAFETY * enc ** (-1.0 / (4.0 if method == METHOD_SHAMPINE4 else 3.0))
        ws[W_ENPREV] = enc
        fmax = ws[W_GROW] if method == METHOD_SHAMPINE4 else MAX_FACTOR
        if rejected_now and fac > 1.0:
            fac = 1.0  # no growth right after a rejection
        if fac > fmax:
            fac = fmax
        if fac < MIN_FACTOR:
            fac = MIN_FACTOR
        ws[W_H] = h * fac if not landing else max(ws[W_H], h)


@njit(cache=CACHE)
def eval_rhs(ka, y, want_jac):
    """Convenience wrapper returning (f, J, total loads, contact loads) for tests and baselines."""
    dy = np.empty(8)
    jac = np.zeros((8, 8))
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    rhs_jac(ka, y, want_jac, dy, jac, tot, con, dload)
    return dy, jac, tot, con


@njit(cache=CACHE)
def eval_contact_end(ka, y):
    """Contact loads (M_xi, M_eta, F_z) at y and their rates along y' (:func:`contact_end`)."""
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    # the contact alone: the same arrays with a film rule of no nodes
    contact_only = KernelArrays(ka.c, ka.coeffs, np.empty((6, 0)), ka.cx, ka.cw, ka.tq)
    # the loads of rhs_jac (one compiled copy of the inlined loads, the bits of advance's)
    jac_on = y.shape[0] > 0  # True (*)
    rhs_jac(contact_only, y, jac_on, np.empty(8), np.empty((8, 8)), tot, con, dload)
    out = np.empty(6)
    contact_end(ka.c, y, con, dload, out)
    return out


@njit(cache=CACHE)
def probe_gaps(c, data, sin_th, cos_th, r):
    """Gap (m) at proximity probes at radius r, stator-fixed angles theta (Eq. 12), per sample row.

    Compiled because it runs once per streamed block: the numpy version cost ~30 us of
    small-array overhead per 10 ms block, 4 % of a set-1 live run.
    """
    n = data.shape[0]
    m = sin_th.shape[0]
    out = np.empty((n, m))
    gr = c[C_GR]
    taper = c[C_BETA] * (r - c[C_RI])
    for i in range(n):
        psi = data[i, 7]
        a = data[i, 1] - gr * math.cos(psi)
        b = data[i, 2] - gr * math.sin(psi)
        base = c[C_C0] + data[i, 3] + taper
        for k in range(m):
            out[i, k] = base + r * (a * sin_th[k] - b * cos_th[k])
    return out


#: columns of the meter rows written by :func:`meters` (the bench's instruments beyond the probes)
METER_COLUMNS = (
    "leakage",
    "viscous_torque",
    "contact_friction_torque",
    "friction_torque",
    "friction_power",
    "face_temperature",
    "coning",
)
N_METER_COLS = len(METER_COLUMNS)
#: layout of the meters' persistent state (``ms``): the last evaluated leakage, viscous torque and
#: contact torque, the face temperature rise, the friction power held since the last evaluation
MS_LEAK, MS_TV, MS_TC, MS_DT, MS_POWER = range(5)
N_MS = 5
#: layout of the thermal constants (``th``): decay exp(-dt/tau) over one meter interval, the gain
#: on the held power, friction coefficient f, fluid temperature
TH_DECAY, TH_GAIN, TH_FRICTION, TH_FLUID_T = range(4)
N_TH = 4


class MeterArrays(NamedTuple):
    """The meters' per-run arrays (:func:`meters`).

    ``shear_x``, ``shear_w`` the Gauss-Legendre rule of the viscous torque
    (:func:`model.shear_rule`), ``thermal`` the thermal constants (``TH_*``), ``state`` their
    persistent state (``MS_*``, carried from call to call).
    """

    shear_x: np.ndarray
    shear_w: np.ndarray
    thermal: np.ndarray
    state: np.ndarray


def meter_arrays(
    shear_x: np.ndarray,
    shear_w: np.ndarray,
    decay: float,
    gain: float,
    friction_coefficient: float,
    fluid_temperature_k: float,
) -> MeterArrays:
    """The meters' arrays of a run, its thermal constants written by name, its state zero.

    ``decay`` = exp(-dt / tau_th) and ``gain`` over one meter interval dt
    (:meth:`thermal.ThermalModel.decay_gain`).
    """
    th = np.zeros(N_TH)
    th[TH_DECAY] = decay
    th[TH_GAIN] = gain
    th[TH_FRICTION] = friction_coefficient
    th[TH_FLUID_T] = fluid_temperature_k
    return MeterArrays(shear_x, shear_w, th, np.zeros(N_MS))


@njit(cache=CACHE, fastmath={"contract", "arcp", "reassoc", "nsz"})
def film_losses(ka, y, vx, vw, out):
    """Leakage Q, viscous torque T_v and contact torque integral I_c at state y (``out``: 3).

    The compiled twin of :func:`model.film_losses` (formulas there and in docs/model.md):
    the same graded circumferential rule as :func:`loads`; Q at the mean radius with the
    cavitated lines carrying no flow; T_v Gauss-Legendre (``vx``, ``vw`` on [0, 1]) on each
    side of h = sigma, the gap held at sigma below; I_c over the part of each line below h_cut.
    No right-hand side calls it: it runs on output samples only.
    """
    c = ka.c
    coeffs = ka.coeffs
    cx = ka.cx
    cw = ka.cw
    tq = ka.tq
    ri = c[C_RI]
    ro = c[C_RO]
    dr = ro - ri
    rm = 0.5 * (ri + ro)
    beta = c[C_BETA]
    p_o = c[C_PO]
    dp = p_o - c[C_PI]
    mu = c[C_MU]
    inv_sigma = 1.0 / c[C_SIGMA]
    hv = c[C_SIGMA]
    h_cut = c[C_HCUT]
    floor = c[C_HFLOOR]
    tilt_free = c[C_HSMODEL] == HS_TILT_FREE
    n = y[7]
    nt = int(c[C_TQN])  # the lines in force (model.refine_grid)
    dam = 0.25 * dr * dr
    nv = vx.shape[0]
    nc = cx.shape[0]
    leak = 0.0
    t_v = 0.0
    i_c = 0.0
    L = _line_scratch()  # the lines' geometry, as in loads
    for jb in range(0, nt, LB):
        m = min(LB, nt - jb)
        _graded_lines(c, y, tq, jb, m, L)
        for jj in range(m):
            wj = L[L_W * LB + jj]
            g = L[L_G * LB + jj]
            big_a_r = L[L_A * LB + jj]  # n g_theta + 2 g_t
            hi = L[L_HI * LB + jj]
            ho = L[L_HO * LB + jj]
            hm = L[L_HM * LB + jj]
            hi_f = L[L_HIF * LB + jj]
            ho_f = L[L_HOF * LB + jj]
            hm_f = L[L_HMF * LB + jj]
            # leakage through r_m
            inv_hm3 = 1.0 / (hm_f * hm_f * hm_f)
            if tilt_free:
                p_s = p_o - 0.5 * dp
                dps = dp / dr
            else:
                p_s = p_o - 0.5 * dp * hi_f * hi_f * (ho_f + hm_f) / (hm_f * hm_f * (ho_f + hi_f))
                dps = 2.0 * dp * hi_f * hi_f * ho_f * ho_f / (dr * (hi_f + ho_f)) * inv_hm3
            big_a = rm * big_a_r + 2.0 * y[5]
            slope = beta + g if hm > floor else 0.0
            p_d = -3.0 * mu * big_a * dam * inv_hm3
            dpd = -3.0 * mu * dam * inv_hm3 * (big_a_r - 2.0 * big_a * slope / hm_f)
            if p_s + p_d > 0.0:
                leak += wj * rm * hm_f * hm_f * hm_f / (12.0 * mu) * (dps + dpd)
            # viscous torque: parts of the line above and below h = sigma
            dh = ho - hi
            sc = 2.0  # no split
            if dh != 0.0:
                sc = (hv - hi) / dh
            if 0.0 < sc < 1.0:
                n_parts = 2
            else:
                n_parts = 1
            line = 0.0
            for part in range(n_parts):
                if n_parts == 1:
                    s0 = 0.0
                    s1 = 1.0
                    clip = hi <= hv and ho <= hv
                elif part == 0:
                    s0 = 0.0
                    s1 = sc
                    clip = hi < ho
                else:
                    s0 = sc
                    s1 = 1.0
                    clip = hi > ho
                span = s1 - s0
                acc = 0.0
                for q in range(nv):
                    s = s0 + span * vx[q]
                    r = ri + dr * s
                    h = hv if clip else hi + dh * s
                    acc += vw[q] * r * r * r / h
                line += span * acc
            t_v += wj * dr * line
            # contact torque integral on the part of the line below h_cut
            hmin_line = hi if hi < ho else ho
            if hmin_line < h_cut:
                s0, span = _below_cut(hi, dh, h_cut)
                acc = 0.0
                for q in range(nc):
                    s = s0 + span * cx[q]
                    r = ri + dr * s
                    pc, _ = _table_eval(coeffs, c[C_TX0], c[C_TDX], (hi + dh * s) * inv_sigma)
                    acc += cw[q] * pc * r * r
                i_c += wj * dr * span * acc
    out[0] = leak
    out[1] = mu * n * t_v
    out[2] = i_c


@njit(cache=CACHE)
def meters(arrays, meter_arrays, data, k0, stride, out):
    """The meter rows (:data:`METER_COLUMNS`) of the sample rows ``data`` (sample index k0 + i).

    Every ``stride``-th sample (k divisible by stride) the film losses are evaluated at the
    sample's state (:func:`film_losses`) and the face temperature rise is advanced over the
    meter interval by the exact solution of the lumped model with the friction power held
    since the last evaluation: dT <- dT decay + gain P (``th``; core/thermal.py); in between,
    every column holds its last value (``ms``, carried across calls, so chunked output equals
    one long run). friction_power = n (T_v + f I_c); coning = the beta in force (c[C_BETA]).
    ``arrays``, ``meter_arrays``: the run's :class:`model.KernelArrays` and :class:`MeterArrays`
    (or plain tuples of their fields, as for :func:`advance`).
    """
    ka = KernelArrays(*arrays)
    mt = MeterArrays(*meter_arrays)
    c = ka.c
    vx = mt.shear_x
    vw = mt.shear_w
    th = mt.thermal
    ms = mt.state
    lo = np.empty(3)
    y = np.empty(8)
    f = th[TH_FRICTION]
    for i in range(data.shape[0]):
        k = k0 + i
        if k % stride == 0:
            ms[MS_DT] = ms[MS_DT] * th[TH_DECAY] + th[TH_GAIN] * ms[MS_POWER]
            for m in range(8):
                y[m] = data[i, 1 + m]
            film_losses(ka, y, vx, vw, lo)
            ms[MS_LEAK] = lo[0]
            ms[MS_TV] = lo[1]
            ms[MS_TC] = f * lo[2]
            ms[MS_POWER] = abs(y[7]) * (lo[1] + f * lo[2])
        out[i, 0] = ms[MS_LEAK]
        out[i, 1] = ms[MS_TV]
        out[i, 2] = ms[MS_TC]
        out[i, 3] = ms[MS_TV] + ms[MS_TC]
        out[i, 4] = ms[MS_POWER]
        out[i, 5] = th[TH_FLUID_T] + ms[MS_DT]
        out[i, 6] = c[C_BETA]
