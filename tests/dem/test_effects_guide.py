"""The test template of docs/effects_guide.md: a new effect defined only through the interface."""

import numpy as np
import pytest
from numba import njit

import dem


@njit  # no cache=True here: a test module is not importable by name (pytest importlib mode)
def push_body(p, i, x, y, vx, vy, w, r, m, I, dt):
    return p[0], p[1], 0.0


@dem.register_effect
class ConstantPush(dem.Effect):
    name = "test_constant_push"
    doc = "constant force (fx, fy) on every ball, N"
    kind = "body"
    kernel = push_body
    defaults = {"fx": 0.0, "fy": 0.0}

    def pack(self, sim):
        return np.array([self.params["fx"], self.params["fy"]])


def test_constant_push_accelerates_as_f_over_m():
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-5)
    mat = sim.add_material("g", density=2650.0, kn=1e5, ks=1e5)
    sim.add_balls([0.0], [0.0], [1e-3], material=mat)
    sim.add_effect("test_constant_push", fx=1e-4)
    sim.run(steps=1000)
    m = 2650.0 * 4 / 3 * np.pi * 1e-9           # sphere mass
    # leapfrog under a constant force is exact: v = F t / m
    assert sim.snapshot().vx[0] == pytest.approx(1e-4 * 1000 * 1e-5 / m, rel=1e-12)
