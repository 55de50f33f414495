"""Issue 17: the corner-fit tolerance follows the outline's own departure from a circle, so
R does not change with resolution and rough rims are not cut into corners."""

import numpy as np
import pytest

from labkit.shape.corners import CORNER_MAX_RADIUS, outline_departure
from labkit.shape.measure import measure_contour, measure_image
from labkit.shape.synth import render_photo, rounded_rectangle


def _wavy_disc(r0, seed):
    """A disc whose radius wavers by 0.6 % in each of the modes 2..8 (S about 0.96)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, int(2 * np.pi * r0 * 4), endpoint=False)
    r = np.ones_like(t)
    for k in range(2, 9):
        r += 0.006 * np.cos(k * t + rng.uniform(0, 2 * np.pi))
    return np.column_stack([r0 * r * np.cos(t), r0 * r * np.sin(t)])


def test_departure_of_a_circle_is_zero_and_of_a_sine_is_its_sagitta():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    ds = 2 * np.pi * 100 / 2000
    circle = np.column_stack([100 * np.cos(t), 100 * np.sin(t)])
    assert outline_departure(circle, ds, 100.0) < 1e-9
    # 1 px waves, 40 a turn (wavelength 15.7 px, much shorter than the 40 px windows):
    # every window holds crests and troughs, so the departure is about the amplitude
    wavy = circle * (1 + 0.01 * np.cos(40 * t))[:, None]
    assert outline_departure(wavy, ds, 100.0) == pytest.approx(1.0, abs=0.15)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_roundness_of_a_wavy_disc_does_not_change_with_resolution(seed):
    R = [measure_contour(_wavy_disc(r0, seed), 1.0).roundness for r0 in (20.0, 60.0)]
    # measured 0.80-0.83 at both sizes (a 0.1 px pixel floor gave 0.76-0.90 at 20 px and
    # 0.79-0.80 at 60 px)
    assert abs(R[0] - R[1]) <= 0.05
    assert min(R) >= 0.75


def test_corner_circles_are_drawn_at_the_radius_r_uses_and_merged_ones_rechecked():
    for seed in range(3):
        g = measure_contour(_wavy_disc(40.0, seed), 1.0)
        r_in = g.inscribed_radius_mm
        assert g.geometry.corners
        for c in g.geometry.corners:
            assert c.r <= r_in + 1e-9
            assert c.r == pytest.approx(min(c.r_fit, r_in))
            assert c.r_fit <= CORNER_MAX_RADIUS * r_in


def test_rim_roughened_by_1_px_is_not_cut_into_corners():
    g = rounded_rectangle(1.5, 1.0, 0.5).scaled(70.0)
    err, flags = [], []
    for seed in range(3):
        p = render_photo([g], [(200, 200)], (400, 420), angles=[0.3], rim_roughness=1.0,
                         seed=seed)
        m = measure_image(p.image, 10.0).grains[0]
        err.append(abs(m.roundness - 0.5))
        flags.append(m.quality)
    # measured 0.105, 0.031, 0.030 (issue 17 found mean errors of 0.19-0.25 on such rims)
    assert np.mean(err) <= 0.08
    assert all("rough" in f for f in flags)
    clean = measure_image(render_photo([g], [(200, 200)], (400, 420), angles=[0.3],
                                       seed=0).image, 10.0).grains[0]
    assert clean.quality == "ok"
    assert clean.roundness == pytest.approx(0.5, abs=0.01)


def test_same_grain_at_1x_and_3x():
    g = rounded_rectangle(1.4, 1.0, 0.45)
    R = []
    for rin in (25.0, 75.0):
        size = int(rin * 4.4)
        p = render_photo([g.scaled(rin)], [(size / 2, size / 2)], (size, size), angles=[0.7],
                         seed=5, blur_px=1.2 * rin / 25.0)
        R.append(measure_image(p.image, 10.0).grains[0].roundness)
    assert abs(R[0] - R[1]) <= 0.05
    assert np.mean(R) == pytest.approx(0.45, abs=0.03)
