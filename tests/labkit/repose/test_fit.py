import math

import numpy as np
import pytest

from labkit.repose.fit import robust_line_fit


def test_exact_line_recovered():
    # y = 3 - 0.75 x exactly: slope -0.75, atan(0.75) = 36.8699 deg
    x = np.linspace(0.0, 10.0, 50)
    f = robust_line_fit(x, 3.0 - 0.75 * x)
    assert f.slope == pytest.approx(-0.75, abs=1e-12)
    assert f.intercept == pytest.approx(3.0, abs=1e-12)
    assert f.angle_deg == pytest.approx(math.degrees(math.atan(0.75)), abs=1e-9)


def test_outliers_do_not_pull_the_fit():
    # 10 % of the points lifted by 50 (a grain or clutter blob); least squares would tilt.
    rng = np.random.default_rng(3)
    x = np.linspace(0.0, 100.0, 200)
    y = 0.5 * x + rng.normal(0.0, 0.3, x.size)
    y[20:40] += 50.0
    f = robust_line_fit(x, y)
    assert f.slope == pytest.approx(0.5, abs=0.01)


def test_uncertainty_matches_scatter_of_repeats():
    # white noise sigma 1 on 101 points over x in [0, 100]: Sxx = sum (x - 50)^2 = 85850,
    # so the slope standard error is 1 / sqrt(85850) = 0.003413
    rng = np.random.default_rng(7)
    x = np.linspace(0.0, 100.0, 101)
    fits = [robust_line_fit(x, 0.2 * x + rng.normal(0.0, 1.0, x.size)) for _ in range(200)]
    se = np.median([f.slope_se for f in fits])
    spread = np.std([f.slope for f in fits])
    assert se == pytest.approx(1.0 / math.sqrt(85850.0), rel=0.2)
    assert spread == pytest.approx(1.0 / math.sqrt(85850.0), rel=0.2)


def test_correlated_noise_inflates_uncertainty():
    # the same noise smoothed over 9 points: neighbours correlated, n_eff < n
    rng = np.random.default_rng(1)
    x = np.arange(300.0)
    noise = np.convolve(rng.normal(0, 1, 308), np.ones(9) / 9, mode="valid")
    f = robust_line_fit(x, 0.1 * x + noise)
    assert f.n_eff < 0.5 * f.n


def test_too_few_points():
    with pytest.raises(ValueError, match="at least 3"):
        robust_line_fit([1.0, 2.0], [1.0, 2.0])
