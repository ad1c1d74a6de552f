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
import tempfile

import numba
import numpy as np
from numba import njit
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
    C_SIGMA,
    C_TDX,
    C_TGAIN,
    C_TGRADE,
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
)


def _writable(path: str) -> bool:
    try:
        os.makedirs(path, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _numba_cache() -> bool:
    """Whether the compiled kernels can be cached on disk; where (docs/performance.md).

    numba's own order: ``NUMBA_CACHE_DIR``, else ``__pycache__`` next to this file, else the
    user's cache directory (``~/.cache/numba``): a read-only install (colcon ``install/``,
    ``/opt/ros``) gets the latter, and the first run of a fresh install compiles while later
    ones load. Where none of them is writable (a read-only install run without a writable home)
    the temp directory is used; where not even that is, the kernels compile in every process
    instead of failing to import (numba refuses ``cache=True`` without a writable location).
    """
    if numba.config.CACHE_DIR:  # type: ignore[attr-defined]
        return True
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), "__pycache__")
    if _writable(here) or _writable(AppDirs(appname="numba", appauthor=False).user_cache_dir):
        return True
    fallback = os.path.join(tempfile.gettempdir(), f"seal_rig-numba-cache-{os.getuid()}")
    if _writable(fallback):
        numba.config.CACHE_DIR = fallback  # type: ignore[attr-defined]
        return True
    return False


#: numba caches the kernels on disk (see _numba_cache)
CACHE = _numba_cache()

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
) = range(13)
N_WS = 13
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


@njit(cache=CACHE, fastmath={"contract", "arcp", "reassoc", "nsz"})
def loads(c, coeffs, y, fq, cx, cw, tq, want_jac, out_total, out_contact, dload):
    """Film + contact loads (M_xi, M_eta, F_z) at state y, and d loads / d v.

    v = (u_z, a, b, u_z', a', b', n) are the kinematic variables of film_geometry;
    ``fq`` is the radial rule of the film (:func:`model.fluid_quadrature`), ``cx``, ``cw``
    the Gauss-Legendre rule on [0, 1] of the contact, ``tq`` the half angles of the uniform
    circumferential nodes (:func:`model.theta_table`) that the graded rule is formed from;
    ``dload`` (3 x 10) is filled only when ``want_jac``: columns 0-6 the derivatives of
    the total loads with respect to v, columns 7-9 those of the contact loads alone with
    respect to (u_z, a, b) (contact depends on the gap only), used for their time rate.

    Compiled with fastmath *without* nnan/ninf: reassociation and FMA contraction change
    results in the last bits only (tests hold the numpy model to 1e-11) and are worth 20 %
    of the cost; a NaN or inf still propagates to the caller's finiteness checks.
    """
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
    gr = c[C_GR]
    sigma = c[C_SIGMA]
    inv_sigma = 1.0 / sigma
    h_cut = c[C_HCUT]
    tx0 = c[C_TX0]
    tdx = c[C_TDX]
    floor = c[C_HFLOOR]
    tilt_free = c[C_HSMODEL] == HS_TILT_FREE  # Eq. 15 read as the linear profile (flat face)
    uz = y[2]
    psi = y[6]
    n = y[7]
    cp = math.cos(psi)
    sp = math.sin(psi)
    a = y[0] - gr * cp
    b = y[1] - gr * sp
    ad = y[3] + gr * n * sp
    bd = y[4] - gr * n * cp
    uzd = y[5]
    theta0 = math.atan2(b, a) - 0.5 * math.pi
    sth0 = math.sin(theta0)
    cth0 = math.cos(theta0)
    nr = fq.shape[1]
    nc = cx.shape[0]
    for k in range(3):
        out_total[k] = 0.0
        out_contact[k] = 0.0
        if want_jac:
            for q in range(10):
                dload[k, q] = 0.0
    base = c0 + uz
    # graded grid about the thinnest line (model.theta_grid): grading eps at this relative tilt
    # (model.grid_grading), nodes theta_j = theta0 + phi_j with cos/sin phi_j formed from the
    # tabulated half angles of the uniform nodes (tan(phi/2) = eps tan(u/2)), sin/cos theta_j by
    # angle addition, weight w_j of the mapping per line (model.theta_quadrature)
    eps = c[C_TGRADE]
    gain = c[C_TGAIN]
    if gain != 0.0:
        e4 = eps * eps * eps * eps
        v = 1.0 + gain * math.sqrt(a * a + b * b)
        eps = ((e4 + 1.0 / (v * v)) / (1.0 + e4)) ** 0.25
    nt = tq.shape[1]
    qn = (-(1.0 - eps) / (1.0 + eps)) ** nt
    w_scale = (2.0 * math.pi / nt) * eps * ((1.0 - qn) / (1.0 + qn))
    e2 = eps * eps
    for j in range(nt):
        c2 = tq[TQ_C2, j]
        s2 = tq[TQ_S2, j]
        inv_d = 1.0 / (c2 + e2 * s2)
        cphi = (c2 - e2 * s2) * inv_d
        sphi = 2.0 * eps * tq[TQ_SC, j] * inv_d
        wj = w_scale * inv_d
        st = sth0 * cphi + cth0 * sphi
        ct = cth0 * cphi - sth0 * sphi
        g = a * st - b * ct
        g_th = a * ct + b * st
        g_t = ad * st - bd * ct
        hi = base + ri * g
        ho = base + beta * dr + ro * g
        hm = base + 0.5 * beta * dr + rm * g
        hi_f = hi if hi > floor else floor
        ho_f = ho if ho > floor else floor
        hm_f = hm if hm > floor else floor
        dhi_on = 1.0 if hi > floor else 0.0
        dho_on = 1.0 if ho > floor else 0.0
        dhm_on = 1.0 if hm > floor else 0.0
        # radial sums for basis u in (r^2, r): P, dP/dh_i, dP/dh_o, dP/dh_m, dP/dh, dP/dh*r,
        # dP/dh_theta*r, dP/dh_t, dP/dh_t*r, dP/dn
        s2_p = 0.0
        s1_p = 0.0
        s2_i = s1_i = s2_o = s1_o = s2_m = s1_m = 0.0
        s2_h = s1_h = s2_hr = s1_hr = s2_thr = s1_thr = 0.0
        s2_t = s1_t = s2_tr = s1_tr = s2_n = s1_n = 0.0
        inv_hohi = 1.0 / (ho_f + hi_f)
        inv_hm = 1.0 / hm_f
        for q in range(nr):
            wq = fq[FQ_W, q]
            r = fq[FQ_R, q]
            h = base + beta * fq[FQ_RMRI, q] + r * g
            h_on = 1.0
            if h < floor:
                h = floor
                h_on = 0.0
            h_th = r * g_th
            h_t = uzd + r * g_t
            inv_h = 1.0 / h
            if tilt_free:
                qq = fq[FQ_1MS, q]  # Eq. 15, tilt-free: P_s linear in r, independent of h
            else:
                qq = (
                    fq[FQ_1MS, q] * hi_f * hi_f * (ho_f + h) * inv_h * inv_h * inv_hohi
                )  # Eq. 15 (regular form)
            p_s = p_o - dp * qq
            gg = fq[FQ_DAM, q] * inv_hm * inv_h * inv_h
            p_d = -3.0 * mu * (n * h_th + 2.0 * h_t) * gg  # Eq. 18
            p_f = p_s + p_d  # Eq. 19
            if p_f <= 0.0:  # cavitation
                continue
            r2 = fq[FQ_R2, q]
            s2_p += wq * p_f * r2
            s1_p += wq * p_f * r
            if want_jac:
                d_hm = -p_d * inv_hm * dhm_on
                if tilt_free:  # P_s does not depend on h_i, h_o, h
                    d_hi = 0.0
                    d_ho = 0.0
                    d_h = -2.0 * p_d * inv_h * h_on
                else:
                    inv_hoh = 1.0 / (ho_f + h)
                    d_hi = -dp * qq * (2.0 / hi_f - inv_hohi) * dhi_on
                    d_ho = -dp * qq * (inv_hoh - inv_hohi) * dho_on
                    d_h = (-dp * qq * (inv_hoh - 2.0 * inv_h) - 2.0 * p_d * inv_h) * h_on
                d_th = -3.0 * mu * n * gg
                d_t = -6.0 * mu * gg
                d_n = -3.0 * mu * h_th * gg
                w2 = wq * r2
                w1 = wq * r
                s2_i += w2 * d_hi
                s1_i += w1 * d_hi
                s2_o += w2 * d_ho
                s1_o += w1 * d_ho
                s2_m += w2 * d_hm
                s1_m += w1 * d_hm
                s2_h += w2 * d_h
                s1_h += w1 * d_h
                s2_hr += w2 * d_h * r
                s1_hr += w1 * d_h * r
                s2_thr += w2 * d_th * r
                s1_thr += w1 * d_th * r
                s2_t += w2 * d_t
                s1_t += w1 * d_t
                s2_tr += w2 * d_t * r
                s1_tr += w1 * d_t * r
                s2_n += w2 * d_n
                s1_n += w1 * d_n
        # contact on the part of the line below h_cut
        c2_p = 0.0
        c1_p = 0.0
        c2_h = c1_h = c2_hr = c1_hr = 0.0
        hmin_line = hi if hi < ho else ho
        if hmin_line < h_cut:
            dh = ho - hi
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
            span = s1 - s0
            for q in range(nc):
                s = s0 + span * cx[q]
                wq = cw[q] * span * dr
                r = ri + dr * s
                h = hi + dh * s
                x = h * inv_sigma
                pc, dpc = _table_eval(coeffs, tx0, tdx, x)
                r2 = r * r
                c2_p += wq * pc * r2
                c1_p += wq * pc * r
                if want_jac:
                    d_h = dpc * inv_sigma
                    c2_h += wq * r2 * d_h
                    c1_h += wq * r * d_h
                    c2_hr += wq * r2 * d_h * r
                    c1_hr += wq * r * d_h * r
            if want_jac:
                s2_h += c2_h
                s1_h += c1_h
                s2_hr += c2_hr
                s1_hr += c1_hr
        # project on the basis (r^2 sin th, -r^2 cos th, r), with the line's weight
        wst = wj * st
        wct = wj * ct
        out_total[0] += (s2_p + c2_p) * wst
        out_total[1] += -(s2_p + c2_p) * wct
        out_total[2] += wj * (s1_p + c1_p)
        out_contact[0] += c2_p * wst
        out_contact[1] += -c2_p * wct
        out_contact[2] += wj * c1_p
        if want_jac:
            for k in range(3):
                if k == 0:
                    fac = wst
                    si, so, sm, sh, shr, sthr, sT, sTr, sn = (
                        s2_i,
                        s2_o,
                        s2_m,
                        s2_h,
                        s2_hr,
                        s2_thr,
                        s2_t,
                        s2_tr,
                        s2_n,
                    )
                elif k == 1:
                    fac = -wct
                    si, so, sm, sh, shr, sthr, sT, sTr, sn = (
                        s2_i,
                        s2_o,
                        s2_m,
                        s2_h,
                        s2_hr,
                        s2_thr,
                        s2_t,
                        s2_tr,
                        s2_n,
                    )
                else:
                    fac = wj
                    si, so, sm, sh, shr, sthr, sT, sTr, sn = (
                        s1_i,
                        s1_o,
                        s1_m,
                        s1_h,
                        s1_hr,
                        s1_thr,
                        s1_t,
                        s1_tr,
                        s1_n,
                    )
                lin = ri * si + ro * so + rm * sm + shr
                dload[k, 0] += fac * (si + so + sm + sh)
                dload[k, 1] += fac * (st * lin + ct * sthr)
                dload[k, 2] += fac * (-ct * lin + st * sthr)
                dload[k, 3] += fac * sT
                dload[k, 4] += fac * st * sTr
                dload[k, 5] += fac * (-ct * sTr)
                dload[k, 6] += fac * sn
                ch = c1_h if k == 2 else c2_h
                chr_ = c1_hr if k == 2 else c2_hr
                dload[k, 7] += fac * ch
                dload[k, 8] += fac * st * chr_
                dload[k, 9] += fac * (-ct) * chr_


@njit(cache=CACHE)
def rhs_jac(c, coeffs, y, fq, cx, cw, tq, want_jac, dy, jac, tot, con, dload):
    """Equations of motion (Eqs. 1-3) as dy = f(y), and J = df/dy when ``want_jac``."""
    loads(c, coeffs, y, fq, cx, cw, tq, want_jac, tot, con, dload)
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


@njit(cache=CACHE, inline="always")
def _stage(
    c,
    coeffs,
    fq,
    cx,
    cw,
    tq,
    yt,
    tmp,
    jac1,
    h,
    wmat,
    piv,
    ft,
    dummy_jac,
    tot,
    con,
    dload,
    k_out,
):
    """One Rosenbrock-W stage: (I - h gamma J) k = h (f(yt) + J tmp)."""
    n = yt.shape[0]
    rhs_jac(c, coeffs, yt, fq, cx, cw, tq, False, ft, dummy_jac, tot, con, dload)
    for i in range(n):
        s = 0.0
        for k in range(n):
            s += jac1[i, k] * tmp[k]
        k_out[i] = h * (ft[i] + s)
    _lu_solve(wmat, piv, k_out)


@njit(cache=CACHE)
def _ros34pw2_step(
    c,
    coeffs,
    fq,
    cx,
    cw,
    tq,
    y,
    fy,
    jac1,
    h,
    wmat,
    piv,
    ft,
    dummy_jac,
    tot,
    con,
    dload,
    k1,
    k2,
    k3,
    k4,
    ynew,
    tmp,
    err,
):
    """One trial step of ROS34PW2; W = I - h gamma J is factored. False on a non-finite result."""
    n = y.shape[0]
    # stage 1
    for i in range(n):
        k1[i] = h * fy[i]
    _lu_solve(wmat, piv, k1)
    # stages 2-4
    for i in range(n):
        ynew[i] = y[i] + A21 * k1[i]
        tmp[i] = G21 * k1[i]
    _stage(
        c,
        coeffs,
        fq,
        cx,
        cw,
        tq,
        ynew,
        tmp,
        jac1,
        h,
        wmat,
        piv,
        ft,
        dummy_jac,
        tot,
        con,
        dload,
        k2,
    )
    for i in range(n):
        ynew[i] = y[i] + A31 * k1[i] + A32 * k2[i]
        tmp[i] = G31 * k1[i] + G32 * k2[i]
    _stage(
        c,
        coeffs,
        fq,
        cx,
        cw,
        tq,
        ynew,
        tmp,
        jac1,
        h,
        wmat,
        piv,
        ft,
        dummy_jac,
        tot,
        con,
        dload,
        k3,
    )
    for i in range(n):
        ynew[i] = y[i] + A41 * k1[i] + A42 * k2[i] + A43 * k3[i]
        tmp[i] = G41 * k1[i] + G42 * k2[i] + G43 * k3[i]
    _stage(
        c,
        coeffs,
        fq,
        cx,
        cw,
        tq,
        ynew,
        tmp,
        jac1,
        h,
        wmat,
        piv,
        ft,
        dummy_jac,
        tot,
        con,
        dload,
        k4,
    )
    finite = True
    for i in range(n):
        ynew[i] = y[i] + B1 * k1[i] + B2 * k2[i] + B3 * k3[i] + B4 * k4[i]
        err[i] = E1 * k1[i] + E2 * k2[i] + E3 * k3[i] + E4 * k4[i]
        if not math.isfinite(ynew[i]):
            finite = False
    return finite


@njit(cache=CACHE)
def _shampine_step(
    c,
    coeffs,
    fq,
    cx,
    cw,
    tq,
    y,
    fy,
    h,
    wmat,
    piv,
    ft,
    dummy_jac,
    tot,
    con,
    dload,
    g1,
    g2,
    g3,
    g4,
    ynew,
    err,
):
    """One trial step of Shampine's order-4 Rosenbrock method; W = I - h gamma J is factored.

    (1/(gamma h) - J) g = v  is  g = gamma h W^-1 v. Returns False on a non-finite result.
    """
    n = y.shape[0]
    gh = S_GAM * h
    for i in range(n):
        g1[i] = gh * fy[i]
    _lu_solve(wmat, piv, g1)
    for i in range(n):
        ynew[i] = y[i] + S_A21 * g1[i]
    rhs_jac(c, coeffs, ynew, fq, cx, cw, tq, False, ft, dummy_jac, tot, con, dload)
    for i in range(n):
        g2[i] = gh * (ft[i] + S_C21 * g1[i] / h)
    _lu_solve(wmat, piv, g2)
    for i in range(n):
        ynew[i] = y[i] + S_A31 * g1[i] + S_A32 * g2[i]
    rhs_jac(c, coeffs, ynew, fq, cx, cw, tq, False, ft, dummy_jac, tot, con, dload)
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


@njit(cache=CACHE)
def advance(
    c,
    coeffs,
    fq,
    cx,
    cw,
    tq,
    rtol,
    atol,
    scale,
    ws,
    y0,
    f0,
    y1,
    f1,
    fn,
    jac1,
    cl,
    sample_times,
    t_stop,
    out,
):
    """Integrate until every sample time <= t_stop is written and t1 >= t_stop.

    Persistent state between calls: ``ws`` (t0, t1, step, counters, status,
    h_max), the last accepted step (y0, f0) -> (y1, f1), and ``fn``, ``jac1``: f and
    J at y1 under the *current* controls (equal to f1 unless a control changed at t1;
    the pending step keeps interpolating with the f1 it was integrated with).
    ``cl`` (3 x 6): contact loads and their rates (:func:`contact_end`) at the step's
    start (row 0), its end as integrated (row 1) and at y1 under the current controls
    (row 2), the same three roles as f0, f1 and fn.
    Samples at ``sample_times`` (ascending, all > ws[W_T0]) are interpolated on the
    accepted step that contains them. Steps are never shortened to hit t_stop or a
    sample; only a t_stop with ``ws[W_HMAX] < 0`` (a hard stop: control change or
    ramp end) lands a step exactly on t_stop.

    Returns the number of sample rows written to ``out``.
    """
    n = 8
    method = int(ws[W_METHOD])
    hard = ws[W_HMAX] < 0.0
    h_max = abs(ws[W_HMAX])
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    yt = np.empty(n)
    ft = np.empty(n)
    tmp = np.empty(n)
    err = np.empty(n)
    wmat = np.empty((n, n))
    piv = np.empty(n, dtype=np.int64)
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    dummy_jac = np.empty((n, n))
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
        if hard and t1 + h >= t_stop:
            h = t_stop - t1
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
                finite = _shampine_step(
                    c,
                    coeffs,
                    fq,
                    cx,
                    cw,
                    tq,
                    y1,
                    fn,
                    h,
                    wmat,
                    piv,
                    ft,
                    dummy_jac,
                    tot,
                    con,
                    dload,
                    k1,
                    k2,
                    k3,
                    k4,
                    yt,
                    err,
                )
                ws[W_NFEV] += 2
            else:
                finite = _ros34pw2_step(
                    c,
                    coeffs,
                    fq,
                    cx,
                    cw,
                    tq,
                    y1,
                    fn,
                    jac1,
                    h,
                    wmat,
                    piv,
                    ft,
                    dummy_jac,
                    tot,
                    con,
                    dload,
                    k1,
                    k2,
                    k3,
                    k4,
                    yt,
                    tmp,
                    err,
                )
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
        rhs_jac(c, coeffs, y1, fq, cx, cw, tq, True, fn, jac1, tot, con, dload)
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
        ws[W_T1] = t_stop if landing else t_now + h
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
def eval_rhs(c, coeffs, y, fq, cx, cw, tq, want_jac):
    """Convenience wrapper returning (f, J, total loads, contact loads) for tests and baselines."""
    dy = np.empty(8)
    jac = np.zeros((8, 8))
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    rhs_jac(c, coeffs, y, fq, cx, cw, tq, want_jac, dy, jac, tot, con, dload)
    return dy, jac, tot, con


@njit(cache=CACHE)
def eval_contact_end(c, coeffs, y, cx, cw, tq):
    """Contact loads (M_xi, M_eta, F_z) at y and their rates along y' (:func:`contact_end`)."""
    tot = np.empty(3)
    con = np.empty(3)
    dload = np.empty((3, 10))
    no_film = np.empty((6, 0))
    loads(c, coeffs, y, no_film, cx, cw, tq, True, tot, con, dload)
    out = np.empty(6)
    contact_end(c, y, con, dload, out)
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


@njit(cache=CACHE, fastmath={"contract", "arcp", "reassoc", "nsz"})
def film_losses(c, coeffs, y, cx, cw, tq, vx, vw, out):
    """Leakage Q, viscous torque T_v and contact torque integral I_c at state y (``out``: 3).

    The compiled twin of :func:`model.film_losses` (formulas there and in docs/model.md):
    the same graded circumferential rule as :func:`loads`; Q at the mean radius with the
    cavitated lines carrying no flow; T_v Gauss-Legendre (``vx``, ``vw`` on [0, 1]) on each
    side of h = sigma, the gap held at sigma below; I_c over the part of each line below h_cut.
    No right-hand side calls it: it runs on output samples only.
    """
    ri = c[C_RI]
    ro = c[C_RO]
    dr = ro - ri
    rm = 0.5 * (ri + ro)
    beta = c[C_BETA]
    p_o = c[C_PO]
    dp = p_o - c[C_PI]
    mu = c[C_MU]
    gr = c[C_GR]
    inv_sigma = 1.0 / c[C_SIGMA]
    hv = c[C_SIGMA]
    h_cut = c[C_HCUT]
    floor = c[C_HFLOOR]
    tilt_free = c[C_HSMODEL] == HS_TILT_FREE
    psi = y[6]
    n = y[7]
    cp = math.cos(psi)
    sp = math.sin(psi)
    a = y[0] - gr * cp
    b = y[1] - gr * sp
    ad = y[3] + gr * n * sp
    bd = y[4] - gr * n * cp
    theta0 = math.atan2(b, a) - 0.5 * math.pi
    sth0 = math.sin(theta0)
    cth0 = math.cos(theta0)
    eps = c[C_TGRADE]
    gain = c[C_TGAIN]
    if gain != 0.0:
        e4 = eps * eps * eps * eps
        v = 1.0 + gain * math.sqrt(a * a + b * b)
        eps = ((e4 + 1.0 / (v * v)) / (1.0 + e4)) ** 0.25
    nt = tq.shape[1]
    qn = (-(1.0 - eps) / (1.0 + eps)) ** nt
    w_scale = (2.0 * math.pi / nt) * eps * ((1.0 - qn) / (1.0 + qn))
    e2 = eps * eps
    base = c[C_C0] + y[2]
    dam = 0.25 * dr * dr
    nv = vx.shape[0]
    nc = cx.shape[0]
    leak = 0.0
    t_v = 0.0
    i_c = 0.0
    for j in range(nt):
        c2 = tq[TQ_C2, j]
        s2 = tq[TQ_S2, j]
        inv_d = 1.0 / (c2 + e2 * s2)
        cphi = (c2 - e2 * s2) * inv_d
        sphi = 2.0 * eps * tq[TQ_SC, j] * inv_d
        wj = w_scale * inv_d
        st = sth0 * cphi + cth0 * sphi
        ct = cth0 * cphi - sth0 * sphi
        g = a * st - b * ct
        g_th = a * ct + b * st
        g_t = ad * st - bd * ct
        hi = base + ri * g
        ho = base + beta * dr + ro * g
        hm = base + 0.5 * beta * dr + rm * g
        hi_f = hi if hi > floor else floor
        ho_f = ho if ho > floor else floor
        hm_f = hm if hm > floor else floor
        # leakage through r_m
        inv_hm3 = 1.0 / (hm_f * hm_f * hm_f)
        if tilt_free:
            p_s = p_o - 0.5 * dp
            dps = dp / dr
        else:
            p_s = p_o - 0.5 * dp * hi_f * hi_f * (ho_f + hm_f) / (hm_f * hm_f * (ho_f + hi_f))
            dps = 2.0 * dp * hi_f * hi_f * ho_f * ho_f / (dr * (hi_f + ho_f)) * inv_hm3
        big_a = n * rm * g_th + 2.0 * (y[5] + rm * g_t)
        big_a_r = n * g_th + 2.0 * g_t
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
            s0 = 0.0
            s1 = 1.0
            if dh > 0.0:
                sc2 = (h_cut - hi) / dh
                if sc2 < 1.0:
                    s1 = sc2
            elif dh < 0.0:
                sc2 = (h_cut - hi) / dh
                if sc2 > 0.0:
                    s0 = sc2
            span = s1 - s0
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
def meters(c, coeffs, data, k0, stride, cx, cw, tq, vx, vw, th, ms, out):
    """The meter rows (:data:`METER_COLUMNS`) of the sample rows ``data`` (sample index k0 + i).

    Every ``stride``-th sample (k divisible by stride) the film losses are evaluated at the
    sample's state (:func:`film_losses`) and the face temperature rise is advanced over the
    meter interval by the exact solution of the lumped model with the friction power held
    since the last evaluation: dT <- dT decay + gain P (``th``; core/thermal.py); in between,
    every column holds its last value (``ms``, carried across calls, so chunked output equals
    one long run). friction_power = n (T_v + f I_c); coning = the beta in force (c[C_BETA]).
    """
    lo = np.empty(3)
    y = np.empty(8)
    f = th[TH_FRICTION]
    for i in range(data.shape[0]):
        k = k0 + i
        if k % stride == 0:
            ms[MS_DT] = ms[MS_DT] * th[TH_DECAY] + th[TH_GAIN] * ms[MS_POWER]
            for m in range(8):
                y[m] = data[i, 1 + m]
            film_losses(c, coeffs, y, cx, cw, tq, vx, vw, lo)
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
