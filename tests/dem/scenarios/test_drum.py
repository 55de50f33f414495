"""The rotating drum on the public dem API: the surface measurement by hand, tiny real runs."""

import math

import numpy as np
import pytest

from dem.scenarios import ContactSpec, DrumGeometry, GrainSet, drum_radius, rotating_drum
from dem.scenarios.drum import drum_surface_angle

# soft Hertz contacts: grains in a drum meet at a few cm/s (no drop)
SOFT = ContactSpec(youngs_modulus=3e5, restitution=0.3, dt=5e-5)


def test_drum_radius_fills_the_asked_fraction():
    # 100 disks of 0.5 mm: area 100 pi (0.5e-3)^2; at solid fraction 0.8 they cover 35 %
    area = 100 * math.pi * 0.5e-3**2
    R = drum_radius(area, 0.35)
    assert 0.8 * 0.35 * math.pi * R**2 == pytest.approx(area)
    assert DrumGeometry(froude=0.1).omega(R) == pytest.approx(math.sqrt(0.1 * 9.81 / R))


def test_surface_angle_of_a_tilted_line_of_disks_and_of_a_flat_one():
    x = np.linspace(-8e-3, 8e-3, 81)
    r = np.full(x.size, 0.2e-3)
    # a 30 deg surface: y = tan(30 deg) x; the envelope (tops) is the same line shifted by r
    assert drum_surface_angle(x, math.tan(math.radians(30)) * x, r, 10e-3) == \
        pytest.approx(30.0, abs=1e-6)
    # a descending surface gives the same magnitude (the drum may turn either way)
    assert drum_surface_angle(x, -math.tan(math.radians(30)) * x, r, 10e-3) == \
        pytest.approx(30.0, abs=1e-6)
    assert drum_surface_angle(x, np.zeros(x.size), r, 10e-3) == pytest.approx(0.0, abs=1e-9)
    # buried disks do not move the envelope: add a layer below the surface
    xb = np.r_[x, x]
    yb = np.r_[0.5 * x, 0.5 * x - 1e-3]
    assert drum_surface_angle(xb, yb, np.r_[r, r], 10e-3) == \
        pytest.approx(math.degrees(math.atan(0.5)), abs=1e-6)


def test_surface_angle_needs_three_envelope_points():
    assert math.isnan(drum_surface_angle([0.0, 1e-4], [0.0, 0.0], [1e-4, 1e-4], 10e-3))


def _disks(n, seed=0):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.4e-3, 0.5e-3, n)
    return GrainSet(radius=r, template=np.full(n, -1), density=2650.0)


@pytest.fixture(scope="module")
def rough_run():
    return rotating_drum(_disks(80), friction=0.5, wall_friction=0.5, contact=SOFT,
                         geometry=DrumGeometry(froude=0.1), effects={
                             "rolling_resistance": {"mu_r": 0.2}},
                         spin_up_turns=0.3, measure_turns=0.4, seed=3)


def test_drum_run_measures_a_steady_surface_inside_the_drum(rough_run):
    res = rough_run
    # 0.4 turns in samples of 0.008 turns: 50 samples
    assert res.angles_deg.size == 50
    assert np.all(np.isfinite(res.angles_deg))
    # a rolling bed of rough disks stands between the 2D disk values reported for drums
    # (about 20-45 deg); a bed that did not turn (0) or slid flat would be far outside
    assert 15.0 < res.mean_deg < 55.0
    assert 0.0 < res.mean_se_deg < 3.0
    # inside the drum, but for contact overlaps (below a tenth of a radius at E = 3e5 Pa)
    assert res.peak_overlap < 0.1
    assert np.all(np.hypot(res.x, res.y) + res.r <= res.radius + 0.1 * res.r)
    # omega = sqrt(Fr g / R), and the measured span is 0.7 turns after the fill
    assert res.simulated_s - res.fill_s == pytest.approx(0.7 * 2 * math.pi / res.omega,
                                                         rel=0.02)


def test_same_seed_same_drum_run(rough_run):
    again = rotating_drum(_disks(80), friction=0.5, wall_friction=0.5, contact=SOFT,
                          geometry=DrumGeometry(froude=0.1), effects={
                              "rolling_resistance": {"mu_r": 0.2}},
                          spin_up_turns=0.3, measure_turns=0.4, seed=3)
    assert np.array_equal(again.angles_deg, rough_run.angles_deg)


def test_a_frictionless_lining_lets_the_bed_slide(rough_run):
    # with no friction on the lining the bed slips instead of being carried up: it leans far
    # less than the rough drum's bed
    slip = rotating_drum(_disks(80), friction=0.5, wall_friction=0.0, contact=SOFT,
                         geometry=DrumGeometry(froude=0.1), effects={
                             "rolling_resistance": {"mu_r": 0.2}},
                         spin_up_turns=0.3, measure_turns=0.4, seed=3)
    assert slip.mean_deg < rough_run.mean_deg - 10.0


def test_a_drum_too_full_for_its_lower_half_is_refused():
    with pytest.raises(ValueError, match="lower half"):
        rotating_drum(_disks(80), friction=0.5, wall_friction=0.5, contact=SOFT,
                      geometry=DrumGeometry(fill_fraction=0.49), spin_up_turns=0.0,
                      measure_turns=0.05, seed=1)
