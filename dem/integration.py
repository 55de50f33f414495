"""Law of motion (thesis eqs. 6.13-6.20): central differences for balls and rigid clumps.

Velocities live at half steps: ``v(t + dt/2) = v(t - dt/2) + (F(t)/m + g) dt``,
``x(t + dt) = x(t) + v(t + dt/2) dt``. PFC local damping replaces ``F`` by
``F - alpha |F| sign(v)`` per degree of freedom (gravity included in ``F``).
Each function returns the largest squared displacement since the last list build in units of
the ball's own share of the skin (``|x - x_ref|^2 / h^2``, :func:`dem.neighbours.ball_skins`;
inf on NaN), which decides the next rebuild.
"""

import math

import numpy as np
from numba import njit

from dem.contact_laws import sign


@njit(cache=True, error_model="numpy", inline="always")
def take_forces(fx, fy, mz, i):
    """Ball ``i``'s force and moment summed over the chunk buffers (chunk 0 first), which
    are left zeroed for the next step."""
    fxi = fx[0, i]
    fyi = fy[0, i]
    mzi = mz[0, i]
    fx[0, i] = 0.0
    fy[0, i] = 0.0
    mz[0, i] = 0.0
    for b in range(1, fx.shape[0]):
        fxi += fx[b, i]
        fyi += fy[b, i]
        mzi += mz[b, i]
        fx[b, i] = 0.0
        fy[b, i] = 0.0
        mz[b, i] = 0.0
    return fxi, fyi, mzi


@njit(cache=True, error_model="numpy")
def integrate_free(fx, fy, mz, x, y, vx, vy, w, th, inv_m, inv_I, clump, xref, yref, ih2,
                   gx, gy, alpha, dt, lo, hi):
    """Sum the chunk buffers of the free balls among lo..hi-1 and advance them.

    The buffers are left zeroed for the next step's forces: one pass over them instead of a
    pass to clear and one to read. A clump member's buffers are summed and cleared by
    :func:`integrate_clumps`, which visits its members anyway: summed here, on two threads,
    they made this pass 23 us of the paper pour's 180 us step (8,000 members; now 5-7 us).
    """
    dmax = 0.0
    for i in range(lo, hi):
        if clump[i] >= 0:
            continue
        fxi, fyi, mzi = take_forces(fx, fy, mz, i)
        if alpha > 0.0:
            fgx = fxi + gx / inv_m[i]
            fgy = fyi + gy / inv_m[i]
            fxi -= alpha * abs(fgx) * sign(vx[i])
            fyi -= alpha * abs(fgy) * sign(vy[i])
            mzi -= alpha * abs(mzi) * sign(w[i])
        vx[i] += (fxi * inv_m[i] + gx) * dt
        vy[i] += (fyi * inv_m[i] + gy) * dt
        w[i] += mzi * inv_I[i] * dt
        x[i] += vx[i] * dt
        y[i] += vy[i] * dt
        th[i] += w[i] * dt
        ddx = x[i] - xref[i]
        ddy = y[i] - yref[i]
        dd = (ddx * ddx + ddy * ddy) * ih2[i]
        if dd > dmax or dd != dd:
            dmax = dd if dd == dd else np.inf
    return dmax


#: Below this rotation per step (rad) the clump's rotation increment is taken from Taylor
#: series (errors dth^6/720 and dth^7/5040: under 1e-18 at 3e-3) instead of cos and sin,
#: which were a third of the cost of advancing 500 four-ball clumps.
TAYLOR_MAX_DTH = 3.0e-3


@njit(cache=True, error_model="numpy")
def rotate(c0, s0, dth):
    """cos and sin of ``theta + dth`` from those of ``theta`` (renormalised to unit length).

    >>> c, s = rotate(1.0, 0.0, 1e-3)
    >>> abs(c - math.cos(1e-3)) < 1e-16 and abs(s - math.sin(1e-3)) < 1e-16
    True
    """
    if abs(dth) < TAYLOR_MAX_DTH:
        d2 = dth * dth
        cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0))
        sd = dth * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)))
    else:
        cd = math.cos(dth)
        sd = math.sin(dth)
    c = c0 * cd - s0 * sd
    s = s0 * cd + c0 * sd
    # one Newton step towards c^2 + s^2 = 1 keeps rounding from growing over millions of steps
    f = 1.5 - 0.5 * (c * c + s * s)
    return c * f, s * f


@njit(cache=True, error_model="numpy")
def integrate_clumps(fx, fy, mz, x, y, vx, vy, w, th, xref, yref, ih2, cx, cy, cvx, cvy, cw,
                     cth, ccs, csn, c_inv_m, c_inv_I, c_start, c_count, c_members, dx0, dy0, gx,
                     gy, alpha, dt, lo, hi):
    """Advance rigid clumps lo..hi-1 from their members' forces, summed over the chunk
    buffers ``fx[b]`` etc. (cleared once read; in the order :func:`integrate_free` sums a
    free ball's).

    ``ccs``/``csn`` hold cos and sin of each clump's angle ``cth``, advanced by
    :func:`rotate`; the members are placed from them.
    """
    # two passes: the clumps' own update, then their members. One pass was 9 % slower on
    # 500 four-ball clumps: an iteration was too long for the processor to overlap the next
    # one's rotation (a chain of dependent multiplications) with this one's member stores.
    for k in range(lo, hi):
        s = c_start[k]
        e = s + c_count[k]
        cxk = cx[k]
        cyk = cy[k]
        fxc = 0.0
        fyc = 0.0
        mzc = 0.0
        for q in range(s, e):
            i = c_members[q]
            fxi, fyi, mzi = take_forces(fx, fy, mz, i)
            fxc += fxi
            fyc += fyi
            mzc += mzi + (x[i] - cxk) * fyi - (y[i] - cyk) * fxi
        im = c_inv_m[k]
        if alpha > 0.0:
            fgx = fxc + gx / im
            fgy = fyc + gy / im
            fxc -= alpha * abs(fgx) * sign(cvx[k])
            fyc -= alpha * abs(fgy) * sign(cvy[k])
            mzc -= alpha * abs(mzc) * sign(cw[k])
        vxk = cvx[k] + (fxc * im + gx) * dt
        vyk = cvy[k] + (fyc * im + gy) * dt
        wk = cw[k] + mzc * c_inv_I[k] * dt
        cvx[k] = vxk
        cvy[k] = vyk
        cw[k] = wk
        cx[k] = cxk + vxk * dt
        cy[k] = cyk + vyk * dt
        cth[k] = cth[k] + wk * dt
        cs_, sn_ = rotate(ccs[k], csn[k], wk * dt)
        ccs[k] = cs_
        csn[k] = sn_
    dmaxc = 0.0
    nan = False
    for k in range(lo, hi):
        s = c_start[k]
        e = s + c_count[k]
        cs_ = ccs[k]
        sn_ = csn[k]
        cxk = cx[k]
        cyk = cy[k]
        vxk = cvx[k]
        vyk = cvy[k]
        wk = cw[k]
        thk = cth[k]
        for q in range(s, e):
            i = c_members[q]
            ox = cs_ * dx0[i] - sn_ * dy0[i]
            oy = sn_ * dx0[i] + cs_ * dy0[i]
            xi = cxk + ox
            yi = cyk + oy
            x[i] = xi
            y[i] = yi
            vx[i] = vxk - wk * oy
            vy[i] = vyk + wk * ox
            w[i] = wk
            th[i] = thk
            ddx = xi - xref[i]
            ddy = yi - yref[i]
            dd = (ddx * ddx + ddy * ddy) * ih2[i]
            if dd > dmaxc:
                dmaxc = dd
            elif dd != dd:
                nan = True
    if nan:
        return np.inf
    return dmaxc


@njit(cache=True, error_model="numpy")
def move_walls(wax, way, wbx, wby, wvx, wvy, wact, wdisp, dt):
    """Translate active walls by their prescribed velocity; returns the largest travel."""
    wmax = 0.0
    for k in range(wax.shape[0]):
        if wact[k] == 0:
            continue
        wax[k] += wvx[k] * dt
        way[k] += wvy[k] * dt
        wbx[k] += wvx[k] * dt
        wby[k] += wvy[k] * dt
        wdisp[k] += math.sqrt(wvx[k] * wvx[k] + wvy[k] * wvy[k]) * dt
        if wdisp[k] > wmax:
            wmax = wdisp[k]
    return wmax
