"""Small beds the engine's tests share."""

import math

import numpy as np

import dem


def bed_in_box(skin="auto", n=60, seed=3, threads=1, rolling=False):
    """Balls and two-ball clumps dropped into a box: a stream, impacts, then a resting bed
    (with rolling resistance 0.3 when ``rolling``)."""
    sim = dem.Simulation(contact="hertz", gravity=(0.0, -9.81), seed=seed, skin=skin,
                         tangential_damping=1.0, threads=threads)
    m = sim.add_material("sand", density=2650.0, youngs_modulus=1e7, poisson=0.3)
    sim.set_pair(m, m, friction=0.5, restitution=0.4)
    if rolling:
        sim.add_effect("rolling_resistance", mu_r=0.3)
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    x = (k % 8 + 0.5) * 3e-3 + rng.uniform(-2e-4, 2e-4, n)
    y = 5e-3 + (k // 8) * 3e-3
    r = rng.uniform(0.5e-3, 1.0e-3, n)
    ball = k % 2 == 0
    sim.add_balls(x[ball], y[ball], r[ball], material=m)
    pair = np.array([[-0.4, 0.0, 0.6], [0.4, 0.0, 0.6]])
    sim.add_clumps([pair], np.zeros((~ball).sum(), np.int64), x[~ball], y[~ball],
                   angle=rng.uniform(0, math.pi, (~ball).sum()), scale=r[~ball] * 1.2,
                   material=m)
    sim.add_polyline([(0.0, 0.2), (0.0, 0.0), (24e-3, 0.0), (24e-3, 0.2)], material=m)
    return sim
