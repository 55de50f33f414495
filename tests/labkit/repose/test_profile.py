import math

import numpy as np
import pytest

from labkit.errors import InputError
from labkit.repose.profile import measure_profile


def wedge(left_deg, right_deg, height=1.0, n=2001, apex=0.0):
    x = np.linspace(-4.0, 4.0, n)
    tl, tr = math.tan(math.radians(left_deg)), math.tan(math.radians(right_deg))
    y = np.where(x < apex, height + (x - apex) * tl, height - (x - apex) * tr)
    return x, np.clip(y, 0.0, None)


def test_asymmetric_wedge():
    x, y = wedge(25.0, 40.0, apex=0.3)
    r = measure_profile(x, y, base_y=0.0)
    assert r.left_deg == pytest.approx(25.0, abs=1e-6)
    assert r.right_deg == pytest.approx(40.0, abs=1e-6)
    assert r.mean_deg == pytest.approx(32.5, abs=1e-6)
    assert r.left_right_diff_deg == pytest.approx(15.0, abs=1e-6)
    assert r.diff_flag
    assert r.apex_x == pytest.approx(0.3, abs=0.004)
    # toe to toe: 1/tan25 + 1/tan40 = 2.14451 + 1.19175 = 3.33626 (grid step 0.004)
    assert r.fitted_base_width == pytest.approx(3.33626, abs=1e-4)
    assert r.base_width == pytest.approx(3.33626, abs=0.05)
    # cross-check atan(2H/D) = atan(2 / 3.33626) = 30.94 deg
    assert r.cross_check_deg == pytest.approx(30.94, abs=0.3)


def test_band_fraction_sets_fit_range():
    x, y = wedge(30.0, 30.0)
    r = measure_profile(x, y, base_y=0.0, band=(0.4, 0.6))
    # left flank y = 1 + x tan30; y = 0.4 at x = -0.6/tan30 = -1.0392, 0.6 at -0.6928
    assert r.left_fit.x0 == pytest.approx(-1.0392, abs=0.01)
    assert r.left_fit.x1 == pytest.approx(-0.6928, abs=0.01)
    assert r.band_y == pytest.approx((0.4, 0.6))


def test_rounded_crest_and_concave_toe_outside_band_do_not_matter():
    # 35 deg straight between 0.2 and 0.8 of the height, curved above and below
    x, y = wedge(35.0, 35.0, height=1.0)
    t = math.tan(math.radians(35.0))
    h = y.copy()
    crest = h > 0.85
    h[crest] = 0.85 + (h[crest] - 0.85) * 0.4
    toe = h < 0.15
    h[toe] = 0.15 * (h[toe] / 0.15) ** 2
    r = measure_profile(x, h, base_y=0.0)
    assert r.left_deg == pytest.approx(35.0, abs=1e-6)
    assert r.right_deg == pytest.approx(35.0, abs=1e-6)
    assert t > 0


def test_lone_grain_beyond_a_gap_is_not_the_toe():
    x, y = wedge(30.0, 30.0)
    y[(x > 3.5) & (x < 3.6)] = 0.05  # a grain lying on the plate past the right toe
    r = measure_profile(x, y, base_y=0.0)
    assert r.toe_right_x < 1.8  # toe at 1/tan30 = 1.732


@pytest.mark.parametrize("band", [(0.8, 0.2), (-0.1, 0.5), (0.2, 1.5)])
def test_bad_band(band):
    x, y = wedge(30.0, 30.0)
    with pytest.raises(InputError, match="band"):
        measure_profile(x, y, band=band)


def test_flat_profile_rejected():
    with pytest.raises(InputError, match="no height"):
        measure_profile(np.arange(20.0), np.zeros(20))
