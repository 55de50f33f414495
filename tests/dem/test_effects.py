"""Effects switched on by name: rolling resistance, cohesion, air drag, base-plate friction."""

import math

import numpy as np
import pytest

import dem

R = 1e-3
RHO = 2650.0
G = 9.81
MASS = RHO * 4 / 3 * math.pi * R**3


def _plate(mu=0.5, e=0.5, kn=2e5):
    sim = dem.Simulation(contact="linear", gravity=(0.0, -G))
    ball = sim.add_material("ball", density=RHO, kn=kn, ks=kn)
    plate = sim.add_material("plate", density=7800.0, kn=kn, ks=kn)
    sim.set_pair(ball, plate, friction=mu, restitution=e)
    w = sim.add_wall((-0.5, 0.0), (0.5, 0.0), material=plate)
    return sim, ball, plate, w


def test_rolling_resistance_stopping_distance():
    # rolling at the cap M = mu_r R Fn (Ai et al. 2011 EPSD): energy balance
    # d/dt (m v^2/2 + I w^2/2) = -M w with w = v / R gives a = mu_r g / (1 + beta),
    # stopping distance s = v0^2 (1 + beta) / (2 mu_r g); beta = 2/5 (spheres)
    mu_r, v0 = 0.1, 0.05
    sim, ball, plate, w = _plate()
    kn = 1e5                                          # series pair stiffness of 2e5 and 2e5
    y0 = R - MASS * G / kn                            # start at the static overlap
    sim.add_balls([0.0], [y0], [R], material=ball, vx=[v0], omega=[-v0 / R])
    sim.add_effect("rolling_resistance", mu_r=mu_r)
    s_pred = v0**2 * 1.4 / (2 * mu_r * G)
    t_stop = v0 / (mu_r * G / 1.4)
    sim.run(steps=int(1.5 * t_stop / sim.critical_time_step() / sim.dt_safety))
    snap = sim.snapshot()
    assert abs(snap.vx[0]) < 1e-4 * v0
    assert snap.x[0] == pytest.approx(s_pred, rel=0.02)


def test_without_rolling_resistance_ball_keeps_rolling():
    sim, ball, plate, w = _plate()
    y0 = R - MASS * G / 1e5
    sim.add_balls([0.0], [y0], [R], material=ball, vx=[0.05], omega=[-0.05 / R])
    sim.run(steps=20_000)
    assert sim.snapshot().vx[0] == pytest.approx(0.05, rel=1e-3)


def test_cohesion_holds_ball_under_ceiling_iff_pull_off_exceeds_weight():
    # DMT pull-off F_c = 4 pi gamma R (ball against a flat wall, R* = R); hanging under a
    # ceiling the ball is held iff F_c > m g, at overlap (F_c - m g) / kn
    for factor, held in ((2.0, True), (0.5, False)):
        sim = dem.Simulation(contact="linear", gravity=(0.0, -G), local_damping=0.5)
        m = sim.add_material("g", density=RHO, kn=2e5, ks=2e5)
        sim.set_pair(m, m, friction=0.5, restitution=0.3)
        sim.add_wall((-0.01, 0.0), (0.01, 0.0), material=m)
        sim.add_balls([0.0], [-R * (1 - 1e-7)], [R], material=m)
        gamma = factor * MASS * G / (4 * math.pi * R)
        sim.add_effect("cohesion", surface_energy=gamma, walls=True)
        sim.run(steps=20_000)
        y = sim.snapshot().y[0]
        if held:
            overlap = R + y                               # ball centre below y = 0
            assert overlap == pytest.approx((factor - 1) * MASS * G / 1e5, rel=1e-3)
        else:
            # detached and falling (local damping slows the fall, so only a little way)
            assert y < -1.5 * R and sim.snapshot().contact_i.size == 0


def test_air_drag_terminal_velocity():
    # quadratic drag F = -1/2 rho Cd A |v| v: falling from rest v(t) = v_t tanh(g t / v_t),
    # v_t = sqrt(2 m g / (rho Cd A)), A = pi R^2
    rho_air, cd = 500.0, 0.5
    sim = dem.Simulation(contact="linear", gravity=(0.0, -G), dt=1e-5)
    m = sim.add_material("g", density=RHO, kn=1e5, ks=1e5)
    sim.add_balls([0.0], [0.0], [R], material=m)
    sim.add_effect("air_drag", rho_air=rho_air, cd=cd)
    vt = math.sqrt(2 * MASS * G / (rho_air * cd * math.pi * R**2))
    sim.run(steps=5000)
    t = sim.time
    assert -sim.snapshot().vy[0] == pytest.approx(vt * math.tanh(G * t / vt), rel=2e-3)


def test_base_plate_friction_effect_sets_ball_wall_friction():
    # a block sliding on the plate decelerates at mu g: mu from the effect, not the pair
    sim, ball, plate, w = _plate(mu=0.9, e=0.2)
    sim.add_effect("base_plate_friction", material="plate", friction=0.2)
    tpl = np.array([[-R, 0, R], [0, 0, R], [R, 0, R]])
    sim.add_clumps([tpl], [0], [0.0], [R * 0.999], material=ball, vx=[0.2])
    n = 3000
    sim.run(steps=n)
    x1, v1 = sim.snapshot().clump_x[0], sim.snapshot().clump_vx[0]
    sim.run(steps=n)
    v2 = sim.snapshot().clump_vx[0]
    assert (v1 - v2) / (n * sim.dt) == pytest.approx(0.2 * G, rel=0.02)
    assert x1 > 0


def test_unknown_effect_and_parameters_are_named():
    sim = dem.Simulation()
    with pytest.raises(ValueError, match="available"):
        sim.add_effect("magnetism")
    with pytest.raises(ValueError, match="mu_r"):
        sim.add_effect("rolling_resistance", mu_r=-1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        sim.add_effect("air_drag", rho=1.0)
