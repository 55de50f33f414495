"""Issue 17, round 5: two neighbouring corners are merged into one circle only while the
RMS distance from it stays at the outline's roughness (``corners.MERGE_RMS_FACTOR``,
``corners.MERGE_RMS_FLOOR``), not only while the largest distance is within the
tolerance: a rough rounded hexagon's systematic departure from one circle is smaller than
its roughness's largest deviation, but raises the RMS."""

import numpy as np
import pytest

from labkit.shape.corners import outline_roughness
from labkit.shape.measure import measure_image
from labkit.shape.synth import disc, render_photo, rounded_ngon


def _rough(grain, seed):
    return render_photo([grain], [(150, 150)], (300, 300), angles=[0.3 * seed],
                        rim_roughness=1.0, rim_correlation_px=3.0, seed=seed)


def test_a_rough_rounded_hexagon_is_not_one_circle():
    R = [measure_image(_rough(rounded_ngon(6, 1.0, 0.65).scaled(70.0), seed).image,
                       10.0).grains[0].roundness for seed in range(6)]
    # true R 0.65, 1 px RMS roughness at 70 px: measured 0.55 0.57 0.78 0.63 0.81 0.70,
    # mean abs(R error) 0.090 (without the RMS test: 0.85 0.79 1.00 1.00 0.81 1.00, 0.258;
    # three of six read as one circle)
    assert max(R) < 0.9
    assert np.mean(np.abs(np.array(R) - 0.65)) < 0.15


def test_a_rough_disc_is_still_one_circle():
    R = [measure_image(_rough(disc(70.0), seed).image, 10.0).grains[0].roundness
         for seed in range(6)]
    assert np.mean(R) >= 0.93


def test_outline_roughness_is_the_rms_about_short_circles():
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    rng = np.random.default_rng(1)
    r = 50.0 + 0.3 * rng.standard_normal(t.size)
    xy = np.column_stack([r * np.cos(t), r * np.sin(t)])
    ds = 2 * np.pi * 50 / t.size
    # white radial noise of 0.3 px: a circle fitted over +-0.2 r leaves about that RMS
    assert outline_roughness(xy, ds, 50.0) == pytest.approx(0.3, rel=0.1)
