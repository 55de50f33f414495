"""Cohesion: DMT-type constant adhesive pull-off force while two bodies touch.

Notes
-----
Derjaguin-Muller-Toporov: a sphere pair with surface energy ``gamma`` (J/m^2) attracts with the
pull-off force ``F_c = 4 pi gamma R*`` (R* = r_i r_j / (r_i + r_j); the ball radius against a
wall), added to the normal force while the overlap is positive. Give ``pull_off`` (N) to set F_c
directly. The friction limit uses the repulsive normal force (before adhesion).

References
----------
Derjaguin, Muller & Toporov (1975), J. Colloid Interface Sci. 53, 314-326,
doi:10.1016/0021-9797(75)90018-1.
"""

import math

import numpy as np
from numba import njit

from dem.effects import Effect, register_effect


@njit(cache=True, error_model="numpy")
def cohesion_contact(p, h, k, hb, ov, nx, ny, vn, vt, wi, wj, ri, rj, reff, meff,
                     m_i, I_i, m_j, I_j, kn, fn, fs, mu, dt, is_wall):
    if is_wall == 1 and p[2] == 0.0:
        return 0.0, 0.0, 0.0, 0.0
    fc = p[0] if p[0] > 0.0 else 4.0 * math.pi * p[1] * reff
    return -fc, 0.0, 0.0, 0.0


@register_effect
class Cohesion(Effect):
    name = "cohesion"
    doc = ("DMT constant pull-off adhesion F_c = 4 pi gamma R* while in contact; "
           "surface_energy (J/m^2) or pull_off (N); walls: also on ball-wall")
    kind = "contact"
    kernel = cohesion_contact
    n_history = 0
    defaults = {"surface_energy": None, "pull_off": None, "walls": False}
    optional = ("surface_energy", "pull_off")

    def validate(self):
        g, f = self.params["surface_energy"], self.params["pull_off"]
        if (g is None) == (f is None):
            raise ValueError("cohesion: give exactly one of surface_energy (J/m^2) or pull_off (N)")
        if (g is not None and g < 0) or (f is not None and f <= 0):
            raise ValueError("cohesion: surface_energy must be >= 0 and pull_off > 0")

    def pack(self, sim):
        p = self.params
        return np.array([float(p["pull_off"] or 0.0), float(p["surface_energy"] or 0.0),
                         1.0 if p["walls"] else 0.0])
