import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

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


@settings(max_examples=40, deadline=None)
@given(left=st.floats(15.0, 60.0), right=st.floats(15.0, 60.0),
       apex=st.floats(-0.5, 0.5), base=st.floats(-10.0, 10.0), height=st.floats(0.1, 10.0))
def test_any_wedge_recovered_exactly(left, right, apex, base, height):
    # invariants: angles do not depend on where the pile stands, its height or base level
    x = np.linspace(-1.0, 1.0, 1601) * height * 4.0 + apex
    tl, tr = math.tan(math.radians(left)), math.tan(math.radians(right))
    y = np.where(x < apex, height + (x - apex) * tl, height - (x - apex) * tr)
    y = base + np.clip(y, 0.0, None)
    r = measure_profile(x, y, base_y=base)
    assert r.left_deg == pytest.approx(left, abs=1e-6)
    assert r.right_deg == pytest.approx(right, abs=1e-6)
    assert r.height == pytest.approx(height, rel=1e-3)
    assert r.left_fit.x0 < r.left_fit.x1 < r.apex_x < r.right_fit.x0 < r.right_fit.x1


def test_scaled_result_converts_lengths_only():
    x, y = wedge(30.0, 35.0)
    r = measure_profile(x, y, base_y=0.0)
    s = r.scaled(10.0, "mm")  # e.g. 0.1 px per mm
    assert s.unit == "mm"
    assert s.height == pytest.approx(10.0 * r.height)
    assert s.base_width == pytest.approx(10.0 * r.base_width)
    assert s.left_deg == r.left_deg and s.right_deg == r.right_deg
    # a line scaled in both axes keeps its slope; the intercept scales
    assert s.left_fit.slope == r.left_fit.slope
    assert s.left_fit.intercept == pytest.approx(10.0 * r.left_fit.intercept)


def test_nan_marks_no_surface():
    x, y = wedge(30.0, 30.0)
    y = np.where(y > 0, y, np.nan)  # outside the pile: no surface at all
    r = measure_profile(x, y, base_y=0.0)
    assert r.left_deg == pytest.approx(30.0, abs=1e-6)
