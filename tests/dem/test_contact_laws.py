"""Contact laws against analytic impact solutions (Hertz, linear spring-dashpot)."""

import math

import numpy as np
from scipy.integrate import quad

import dem

R = 1e-3
RHO = 2650.0
E = 1e7
NU = 0.3
G = E / (2 * (1 + NU))


def _impact(contact, v0, restitution=1.0, dt=None, steps=4000, **mat):
    """One ball flying at v0 into a wall at x = 0; returns (forces per step, sim)."""
    sim = dem.Simulation(contact=contact, gravity=(0.0, 0.0), dt=dt, inertia="sphere")
    m = sim.add_material("grain", density=RHO, **mat)
    sim.set_pair(m, m, friction=0.0, restitution=restitution)
    sim.add_balls([R * 1.05], [0.0], [R], material=m, vx=[-v0])
    sim.add_wall((0.0, -0.01), (0.0, 0.01), material=m)
    forces = []
    for _ in range(steps):
        sim.run(steps=1)
        forces.append(np.hypot(*sim.wall_forces()[0]))
        if forces[-1] == 0.0 and len(forces) > 2 and max(forces) > 0 and sim.snapshot().vx[0] > 0:
            break
    return np.array(forces), sim


def test_hertz_impact_duration_and_peak_force():
    # Hertz: F = K d^1.5, K = 4/3 E* sqrt(R*), sphere on a rigid-like wall of the same material:
    # E* = E / (2 (1 - nu^2)), R* = R, m* = m.
    v0 = 0.5
    m = RHO * 4 / 3 * math.pi * R**3
    estar = E / (2 * (1 - NU**2))
    K = 4 / 3 * estar * math.sqrt(R)
    # energy balance: m v0^2 / 2 = 2/5 K d_max^2.5
    d_max = (5 * m * v0**2 / (4 * K)) ** 0.4
    f_peak = K * d_max**1.5
    # duration: t_c = 2 (d_max / v0) int_0^1 dx / sqrt(1 - x^2.5) = 2.9432 d_max / v0
    t_c = 2 * d_max / v0 * quad(lambda x: 1 / math.sqrt(1 - x**2.5), 0, 1)[0]
    dt = t_c / 400
    f, sim = _impact("hertz", v0, dt=dt, shear_modulus=G, poisson=NU)
    n_contact = np.count_nonzero(f > 0)
    assert abs(n_contact * dt - t_c) / t_c < 0.02
    assert abs(f.max() - f_peak) / f_peak < 0.02
    # no damping: the ball leaves with its impact speed
    assert abs(sim.snapshot().vx[0] - v0) / v0 < 1e-3


def test_linear_restitution_from_viscous_damping():
    # linear spring-dashpot: zeta = -ln e / sqrt(pi^2 + ln^2 e) gives exactly e
    kn = 1e4
    for e in (0.3, 0.5, 0.8):
        m = RHO * 4 / 3 * math.pi * R**3
        t_c = math.pi * math.sqrt(m / kn)
        f, sim = _impact("linear", 0.2, restitution=e, dt=t_c / 400, kn=2 * kn, ks=2 * kn)
        assert abs(sim.snapshot().vx[0] / 0.2 - e) / e < 0.02


def test_hertz_restitution_tsuji():
    # Tsuji damping: e depends on alpha(e) only, not on the impact speed
    for v0 in (0.1, 1.0):
        m = RHO * 4 / 3 * math.pi * R**3
        estar = E / (2 * (1 - NU**2))
        d_max = (5 * m * v0**2 / (4 * 4 / 3 * estar * math.sqrt(R))) ** 0.4
        f, sim = _impact("hertz", v0, restitution=0.5, dt=2.94 * d_max / v0 / 400,
                         shear_modulus=G, poisson=NU)
        assert abs(sim.snapshot().vx[0] / v0 - 0.5) / 0.5 < 0.02
