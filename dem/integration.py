"""Law of motion (thesis eqs. 6.13-6.20): central differences for balls and rigid clumps.

Velocities live at half steps: ``v(t + dt/2) = v(t - dt/2) + (F(t)/m + g) dt``,
``x(t + dt) = x(t) + v(t + dt/2) dt``. PFC local damping replaces ``F`` by
``F - alpha |F| sign(v)`` per degree of freedom (gravity included in ``F``).
Each function returns the largest squared displacement since the last list build (inf on NaN),
which decides the next rebuild.
"""

import math

import numpy as np
from numba import njit

from dem.contact_laws import sign


@njit(cache=True)
def integrate_free(fx, fy, mz, x, y, vx, vy, w, th, inv_m, inv_I, clump, xref, yref,
                   gx, gy, alpha, dt, lo, hi):
    """Sum the chunk buffers of balls lo..hi-1, advance the free ones, keep member sums."""
    C = fx.shape[0]
    dmax = 0.0
    for i in range(lo, hi):
        fxi = fx[0, i]
        fyi = fy[0, i]
        mzi = mz[0, i]
        for b in range(1, C):
            fxi += fx[b, i]
            fyi += fy[b, i]
            mzi += mz[b, i]
        if clump[i] >= 0:
            fx[0, i] = fxi
            fy[0, i] = fyi
            mz[0, i] = mzi
            continue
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
        dd = ddx * ddx + ddy * ddy
        if dd > dmax or dd != dd:
            dmax = dd if dd == dd else np.inf
    return dmax


@njit(cache=True)
def integrate_clumps(fx, fy, mz, x, y, vx, vy, w, th, xref, yref, cx, cy, cvx, cvy, cw, cth,
                     c_inv_m, c_inv_I, c_start, c_count, c_members, dx0, dy0, gx, gy, alpha,
                     dt):
    """Advance rigid clumps from their members' summed forces (in ``fx[0]`` etc.)."""
    dmaxc = 0.0
    for k in range(cx.shape[0]):
        fxc = 0.0
        fyc = 0.0
        mzc = 0.0
        for q in range(c_start[k], c_start[k] + c_count[k]):
            i = c_members[q]
            fxc += fx[0, i]
            fyc += fy[0, i]
            mzc += mz[0, i] + (x[i] - cx[k]) * fy[0, i] - (y[i] - cy[k]) * fx[0, i]
        if alpha > 0.0:
            fgx = fxc + gx / c_inv_m[k]
            fgy = fyc + gy / c_inv_m[k]
            fxc -= alpha * abs(fgx) * sign(cvx[k])
            fyc -= alpha * abs(fgy) * sign(cvy[k])
            mzc -= alpha * abs(mzc) * sign(cw[k])
        cvx[k] += (fxc * c_inv_m[k] + gx) * dt
        cvy[k] += (fyc * c_inv_m[k] + gy) * dt
        cw[k] += mzc * c_inv_I[k] * dt
        cx[k] += cvx[k] * dt
        cy[k] += cvy[k] * dt
        cth[k] += cw[k] * dt
        cs_ = math.cos(cth[k])
        sn_ = math.sin(cth[k])
        for q in range(c_start[k], c_start[k] + c_count[k]):
            i = c_members[q]
            ox = cs_ * dx0[i] - sn_ * dy0[i]
            oy = sn_ * dx0[i] + cs_ * dy0[i]
            x[i] = cx[k] + ox
            y[i] = cy[k] + oy
            vx[i] = cvx[k] - cw[k] * oy
            vy[i] = cvy[k] + cw[k] * ox
            w[i] = cw[k]
            th[i] = cth[k]
            ddx = x[i] - xref[i]
            ddy = y[i] - yref[i]
            dd = ddx * ddx + ddy * ddy
            if dd > dmaxc or dd != dd:
                dmaxc = dd if dd == dd else np.inf
    return dmaxc


@njit(cache=True)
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
