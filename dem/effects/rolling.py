"""Rolling resistance: Ai et al. (2011) type C, elastic-plastic spring-dashpot (EPSD).

Notes
-----
Per contact, the relative rotation ``w_i - w_j`` loads a rolling spring
``k_r = 2.25 kn mu_r^2 R_r^2`` (kn the tangent normal stiffness, R_r = R* for ball-ball, the
ball radius for ball-wall); the spring moment is capped at ``M_m = mu_r R_r Fn``; while it is
below the cap a viscous moment ``-C_r (w_i - w_j)``, ``C_r = eta_r 2 sqrt(I_r k_r)``,
``I_r = (1/(I_i + m_i r_i^2) + 1/(I_j + m_j r_j^2))^-1``, is added (off when fully mobilised,
the f = 0 option). A ball rolling on a plate at the cap decelerates at
``mu_r g / (1 + beta)`` (beta = I / (m r^2)).

References
----------
Ai, Chen, Rotter & Ooi (2011), Powder Technol. 206, 269-282, doi:10.1016/j.powtec.2010.09.030.
"""

import math

import numpy as np
from numba import njit

from dem.effects import Effect, register_effect


@njit(cache=True, error_model="numpy")
def rolling_contact(p, h, k, hb, ov, nx, ny, vn, vt, wi, wj, ri, rj, reff, meff,
                    m_i, I_i, m_j, I_j, kn, fn, fs, mu, dt, is_wall):
    if is_wall == 1 and p[2] == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    mu_r = p[0]
    kr = 2.25 * kn * mu_r * mu_r * reff * reff
    wrel = wi - wj
    mlim = mu_r * reff * fn if fn > 0.0 else 0.0
    m = h[k, hb] - kr * wrel * dt
    if abs(m) >= mlim:
        m = mlim if m > 0.0 else -mlim
        h[k, hb] = m
        return 0.0, 0.0, m, -m
    h[k, hb] = m
    inv = 1.0 / (I_i + m_i * ri * ri)
    if is_wall == 0:
        inv += 1.0 / (I_j + m_j * rj * rj)
    cr = p[1] * 2.0 * math.sqrt(kr / inv)
    mt = m - cr * wrel
    return 0.0, 0.0, mt, -mt


@register_effect
class RollingResistance(Effect):
    name = "rolling_resistance"
    doc = ("Ai et al. (2011) type C elastic-plastic spring-dashpot rolling moment; "
           "mu_r (-) rolling coefficient, eta_r (-) damping ratio, walls: also on ball-wall")
    kind = "contact"
    kernel = rolling_contact
    dissipative = True
    n_history = 1
    # the spring moment follows w_i - w_j
    history_swap = (-1.0,)
    defaults = {"mu_r": None, "eta_r": 0.3, "walls": True}

    def validate(self):
        if not self.params["mu_r"] >= 0.0:
            raise ValueError("rolling_resistance: mu_r must be >= 0")
        if not 0.0 <= self.params["eta_r"] <= 1.0:
            raise ValueError("rolling_resistance: eta_r must be in [0, 1]")

    def pack(self, sim):
        p = self.params
        return np.array([float(p["mu_r"]), float(p["eta_r"]), 1.0 if p["walls"] else 0.0])
