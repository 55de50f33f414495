"""Ball-wall contacts: faces, end points and polyline joints (thesis Fig. 6.3)."""

import math

import numpy as np

import dem

R = 1e-3


def _sim(gravity=(0.0, 0.0)):
    sim = dem.Simulation(contact="hertz", gravity=gravity)
    m = sim.add_material("g", density=2650.0, shear_modulus=4e6, poisson=0.3)
    sim.set_pair(m, m, friction=0.0, restitution=1.0)
    return sim, m


def _collide(sim, steps=3000):
    n_max = 0
    for _ in range(steps // 50):
        sim.run(steps=50)
        n_max = max(n_max, sim.snapshot().contact_i.size)
    return n_max


def test_end_point_contact_normal_along_line_to_end_point():
    # ball approaches the free end (0, 0) of a segment along the diagonal: in region 1 of
    # Fig. 6.3 the normal joins the end point and the centre, so an elastic frictionless
    # bounce sends it straight back (a face contact would only flip vy)
    sim, m = _sim()
    sim.add_wall((-0.01, 0.0), (0.0, 0.0), material=m)
    v = 0.3 / math.sqrt(2)
    sim.add_balls([1.5 * R], [1.5 * R], [R], material=m, vx=[-v], vy=[-v])
    n_max = _collide(sim)
    s = sim.snapshot()
    assert n_max == 1
    assert abs(s.vx[0] - v) < 1e-3 * v and abs(s.vy[0] - v) < 1e-3 * v


def test_head_on_end_point_contact():
    sim, m = _sim()
    sim.add_wall((-0.01, 0.0), (0.0, 0.0), material=m)
    sim.add_balls([1.5 * R], [0.0], [R], material=m, vx=[-0.3])
    _collide(sim)
    s = sim.snapshot()
    assert abs(s.vx[0] - 0.3) < 3e-4 and abs(s.vy[0]) < 1e-9


def test_convex_polyline_joint_counts_one_contact():
    # corner B = (0, 0) of A(-L, 0) -> B -> C(0, -L); a ball coming from the (+x, +y)
    # quadrant is in region 3: both segments have B as nearest point, only one contact counts
    sim, m = _sim()
    sim.add_polyline([(-0.01, 0.0), (0.0, 0.0), (0.0, -0.01)], material=m)
    v = 0.3 / math.sqrt(2)
    sim.add_balls([1.5 * R], [1.5 * R], [R], material=m, vx=[-v], vy=[-v])
    n_max = _collide(sim)
    s = sim.snapshot()
    assert n_max == 1
    assert abs(s.vx[0] - v) < 1e-3 * v and abs(s.vy[0] - v) < 1e-3 * v


def test_concave_corner_two_face_contacts_share_the_weight():
    # frictionless ball resting in an L-shaped corner with gravity along the bisector: each
    # face carries m g cos(45 deg) (with friction the split would be statically
    # indeterminate); local damping settles it
    g = 9.81
    sim = dem.Simulation(contact="linear", gravity=(-g / math.sqrt(2), -g / math.sqrt(2)),
                         local_damping=0.7)
    m = sim.add_material("g", density=2650.0, kn=2e5, ks=2e5)
    sim.set_pair(m, m, friction=0.0, restitution=0.5)
    floor, side = sim.add_polyline([(0.01, 0.0), (0.0, 0.0), (0.0, 0.01)], material=m)
    sim.add_balls([R], [R], [R], material=m)
    sim.run(steps=20_000)
    mass = 2650.0 * 4 / 3 * math.pi * R**3
    f = sim.wall_forces()
    assert sim.snapshot().contact_i.size == 2
    assert abs(-f[floor][1] - mass * g / math.sqrt(2)) < 1e-3 * mass * g
    assert abs(-f[side][0] - mass * g / math.sqrt(2)) < 1e-3 * mass * g


def test_removed_wall_stops_interacting():
    sim, m = _sim(gravity=(0.0, -9.81))
    gate = sim.add_wall((-0.01, 0.0), (0.01, 0.0), material=m)
    sim.add_balls([0.0], [R * 0.999], [R], material=m)
    sim.run(steps=1)
    assert sim.snapshot().contact_i.size == 1
    sim.remove_wall(gate)
    y0 = sim.snapshot().y[0]
    sim.run(steps=2000)
    s = sim.snapshot()
    assert s.contact_i.size == 0 and s.y[0] < y0 - R
    assert not s.wall_active[gate]


def test_moving_wall_pushes_ball():
    # a wall moving at constant speed into a resting ball: after an elastic frictionless
    # collision with an infinitely massive wall the ball moves at 2 u
    sim, m = _sim()
    u = 0.1
    sim.add_wall((0.0, -0.01), (0.0, 0.01), material=m, velocity=(u, 0.0))
    sim.add_balls([1.2 * R], [0.0], [R], material=m)
    sim.run(steps=6000)
    assert np.isclose(sim.snapshot().vx[0], 2 * u, rtol=2e-3)
