"""Clumps: union mass properties against analytic values, library file, incline test."""

import json
import math

import numpy as np
import pytest

import dem


def test_single_disk_and_sphere():
    m, c, i = dem.clump_mass_properties([[0.3, -0.2, 2.0]], 3.0, inertia="disk")
    assert m == pytest.approx(3.0 * math.pi * 4.0, rel=1e-12)          # rho pi r^2
    assert c == pytest.approx([0.3, -0.2], abs=1e-12)
    assert i == pytest.approx(0.5 * m * 4.0, rel=1e-12)                # m r^2 / 2
    m, c, i = dem.clump_mass_properties([[0.0, 0.0, 2.0]], 3.0, inertia="sphere")
    assert m == pytest.approx(3.0 * 4 / 3 * math.pi * 8.0, rel=1e-6)   # rho 4/3 pi r^3
    assert i == pytest.approx(0.4 * m * 4.0, rel=1e-6)                 # 2/5 m r^2


def test_disjoint_members_parallel_axis():
    # two unit disks 3 apart: I = 2 (pi/2 + pi * 1.5^2)
    m, c, i = dem.clump_mass_properties([[0, 0, 1], [3, 0, 1]], 1.0, inertia="disk")
    assert m == pytest.approx(2 * math.pi, rel=1e-12)
    assert c == pytest.approx([1.5, 0.0], abs=1e-12)
    assert i == pytest.approx(2 * (math.pi / 2 + math.pi * 1.5**2), rel=1e-12)
    m, c, i = dem.clump_mass_properties([[0, 0, 1], [3, 0, 1]], 1.0, inertia="sphere")
    ms = 4 / 3 * math.pi
    assert m == pytest.approx(2 * ms, rel=1e-3)
    assert i == pytest.approx(2 * (0.4 * ms + ms * 1.5**2), rel=1e-3)


def test_overlapping_disks_not_double_counted():
    # unit disks at (0,0) and (1,0): the lens is two circular segments of half-angle
    # a = acos(1/2); segment area R^2 (a - sin a cos a); polar moment about its circle's
    # centre J_seg = R^4 a / 2 - h^4 / 4 (2 tan a + 2/3 tan^3 a), h = R cos a
    R, d = 1.0, 1.0
    a = math.acos(d / (2 * R))
    A_seg = R**2 * (a - math.sin(a) * math.cos(a))
    h = R * math.cos(a)
    J_seg_O = R**4 * a / 2 - h**4 / 4 * (2 * math.tan(a) + 2 / 3 * math.tan(a) ** 3)
    xbar = 2 * R**3 * math.sin(a) ** 3 / (3 * A_seg)      # segment centroid from its centre
    # about the union centroid (d/2, 0): parallel axis through the segment centroid
    J_seg_P = J_seg_O - A_seg * xbar**2 + A_seg * (d / 2 - xbar) ** 2
    J_disk_P = math.pi * R**4 / 2 + math.pi * R**2 * (d / 2) ** 2
    area = 2 * math.pi * R**2 - 2 * A_seg
    J = 2 * J_disk_P - 2 * J_seg_P
    m, c, i = dem.clump_mass_properties([[0, 0, 1], [1, 0, 1]], 2.0, inertia="disk")
    assert m == pytest.approx(2.0 * area, rel=1e-10)
    assert c == pytest.approx([0.5, 0.0], abs=1e-12)
    assert i == pytest.approx(2.0 * J, rel=1e-10)
    # a disk inside another adds nothing
    m2, _, i2 = dem.clump_mass_properties([[0, 0, 1], [0.2, 0, 0.5]], 1.0, inertia="disk")
    assert m2 == pytest.approx(math.pi, rel=1e-12) and i2 == pytest.approx(math.pi / 2)
    # spheres: union volume 2 (4/3 pi) - lens, lens = pi (4R + d)(2R - d)^2 / 12
    m3, _, _ = dem.clump_mass_properties([[0, 0, 1], [1, 0, 1]], 1.0, inertia="sphere")
    assert m3 == pytest.approx(8 / 3 * math.pi - math.pi * 5 / 12, rel=1e-3)


def test_load_clump_library(tmp_path):
    doc = {"format": "dem-clump-library", "version": 1, "libraries": {
        "sandA": {"templates": [{"name": "g1", "disks": [[-0.2, 0, 0.4], [0.2, 0, 0.4]],
                                 "source": {"image": "a.png"}, "fidelity": {"iou": 0.9}}]},
        "sandB": {"templates": [{"name": "g2", "disks": [[0, 0, 0.56]]}]}}}
    p = tmp_path / "lib.json"
    p.write_text(json.dumps(doc))
    lib = dem.load_clump_library(p)
    assert [t.name for t in lib] == ["g1", "g2"]
    assert lib[0].disks.shape == (2, 3) and lib[0].fidelity["iou"] == 0.9
    assert [t.name for t in dem.load_clump_library(p, sample="sandB")] == ["g2"]
    doc["libraries"]["sandA"]["templates"][0]["disks"] = [[0, 0, -1]]
    p.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=r"templates\[0\]\.disks"):
        dem.load_clump_library(p)


def _block_on_incline(theta_deg, mu, t_end=0.045):
    # tilt gravity instead of the plane: slope along +x
    g = 9.81
    th = math.radians(theta_deg)
    sim = dem.Simulation(contact="linear", gravity=(g * math.sin(th), -g * math.cos(th)))
    m = sim.add_material("g", density=2650.0, kn=2e5, ks=2e5)
    sim.set_pair(m, m, friction=mu, restitution=0.2)
    R = 1e-3
    tpl = np.array([[-R, 0, R], [0, 0, R], [R, 0, R]])
    sim.add_wall((-0.05, 0.0), (0.05, 0.0), material=m)
    cid = sim.add_clumps([tpl], [0], [0.0], [R * 0.999], material=m)[0]
    n = int(t_end / sim.critical_time_step() / sim.dt_safety) // 3
    xs = []
    for _ in range(3):
        sim.run(steps=n)
        xs.append(sim.snapshot().clump_x[cid])
    T = n * sim.dt
    # constant acceleration over the last two thirds: a = (x3 - 2 x2 + x1) / T^2
    return xs, (xs[2] - 2 * xs[1] + xs[0]) / T**2, sim.snapshot().clump_angle[cid]


def test_block_slides_if_and_only_if_tan_theta_exceeds_mu():
    mu = 0.5                                  # tan(26.57 deg) = 0.5
    # sticks: after the landing transient (slip of ~2 um while it settles) it stays put
    xs, acc, ang = _block_on_incline(23.0, mu)
    assert abs(xs[2] - xs[1]) < 1e-9 and abs(xs[2]) < 1e-5 and abs(ang) < 1e-3
    xs, acc, ang = _block_on_incline(30.0, mu)
    th = math.radians(30.0)
    a = 9.81 * (math.sin(th) - mu * math.cos(th))   # sliding: a = g (sin - mu cos) = 0.657
    assert acc == pytest.approx(a, rel=0.02)
    assert xs[2] - xs[1] > 1e-4 and abs(ang) < 1e-3


def test_spinning_clump_keeps_its_shape_and_angle():
    # a free three-ball clump in zero gravity turns at constant omega: after N steps its
    # angle is omega N dt and every member sits at R(angle) times its body offset (the
    # rotation is advanced from cos/sin of the last step, dem.integration.rotate, not
    # recomputed: rounding must not grow)
    sim = dem.Simulation(contact="linear", gravity=(0.0, 0.0), dt=1e-4)
    m = sim.add_material("g", density=1000.0, kn=1e4, ks=1e4)
    sim.set_pair(m, m, friction=0.5, restitution=0.5)
    tpl = np.array([[-1e-3, 0.0, 1e-3], [1e-3, 0.0, 1e-3], [0.0, 1.5e-3, 0.8e-3]])
    sim.add_clumps([tpl], [0], x=[0.0], y=[0.0], angle=0.3, material=m, omega=[2.0])
    body = sim.snapshot()
    b0 = np.column_stack([body.x, body.y]) - [body.clump_x[0], body.clump_y[0]]
    rot0 = np.array([[math.cos(0.3), math.sin(0.3)], [-math.sin(0.3), math.cos(0.3)]])
    local = b0 @ rot0.T                        # offsets in the clump's own frame
    steps = 200_000                            # dth = 2e-4 a step (Taylor branch)
    sim.run(steps=steps, check_every=50_000)
    snap = sim.snapshot()
    # the angle is a sum of 200,000 increments: 40.3 rad to within 1e-10
    ang = 0.3 + 2.0 * steps * 1e-4
    assert snap.clump_angle[0] == pytest.approx(ang, abs=1e-10)
    rot = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    want = local @ rot.T + [snap.clump_x[0], snap.clump_y[0]]
    got = np.column_stack([snap.x, snap.y])
    # members where the exact turn puts them to within 1e-13 of their 1 mm offsets
    # (measured 8e-18 m; cos/sin of the summed angle would be off by 7e-14 m)
    assert np.abs(got - want).max() < 1e-16
