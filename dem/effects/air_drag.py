"""Air drag on each ball: quadratic (form) drag plus an optional linear (Stokes-like) term.

Written only through the effect interface (docs/effects_guide.md): no line of the core loop
knows about it.

Notes
-----
``F = -(1/2 rho_air Cd A |v| + c_lin) v``, ``A = pi r^2`` the ball's projected area (N, with
``c_lin`` in N s/m). No moment.
"""

import math

import numpy as np
from numba import njit

from dem.effects import Effect, register_effect


@njit(cache=True, error_model="numpy")
def air_drag_body(p, i, x, y, vx, vy, w, r, m, I, dt):
    speed = math.sqrt(vx * vx + vy * vy)
    c = 0.5 * p[0] * p[1] * math.pi * r * r * speed + p[2]
    return -c * vx, -c * vy, 0.0


@register_effect
class AirDrag(Effect):
    name = "air_drag"
    doc = ("Air drag -(1/2 rho_air Cd pi r^2 |v| + linear) v on each ball; "
           "rho_air (kg/m^3), cd (-), linear (N s/m)")
    kind = "body"
    kernel = air_drag_body
    dissipative = True
    n_history = 0
    defaults = {"rho_air": 1.2, "cd": 0.47, "linear": 0.0}

    def validate(self):
        for k in self.defaults:
            if not self.params[k] >= 0.0:
                raise ValueError(f"air_drag: {k} must be >= 0")

    def pack(self, sim):
        p = self.params
        return np.array([float(p["rho_air"]), float(p["cd"]), float(p["linear"])])
