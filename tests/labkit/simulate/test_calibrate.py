"""Calibration's uncertainty when the model is noisy (labkit.simulate.calibrate)."""

import numpy as np

from labkit.simulate import calibrate


def test_noisy_single_seed_model_gets_an_honest_uncertainty():
    # theta = 20 + 2 mu + N(0, 2) deg with one seed per run: the response (2 deg per unit
    # friction) is buried in the noise, so a tight calibration would be false. A narrow final
    # secant between two noisy points can be very steep; sigma must not shrink with it. The
    # scatter about the fitted line (~2 deg) is the model's noise: sigma_theta =
    # hypot(~2, 0.5) > 0.5, and sigma = sigma_theta / |slope| with |slope| a few deg per unit
    rng = np.random.default_rng(0)           # seed 0 brackets the 21 deg target
    c = calibrate(lambda mu: [20 + 2 * mu + rng.normal(0, 2.0)], 21.0, (0.0, 1.0),
                  max_evals=8)
    assert c.status != "not_bracketed"
    assert c.sigma_theta_deg > 1.0           # the scatter is counted, not 0 from one seed
    assert "1 seed per run" in c.statement
    assert c.sigma > 0.25                    # >= 1 deg / 4 deg per unit


def test_noise_free_model_keeps_the_secant_uncertainty():
    # exact line theta = 20 + 20 mu: least squares and secant agree, no scatter, so
    # sigma = 0.5 deg (measurement) / 20 deg per unit = 0.025
    c = calibrate(lambda mu: [20 + 20 * mu], 35.0, (0.2, 1.0))
    assert abs(c.value - 0.75) < 1e-9 and abs(c.sigma - 0.025) < 1e-9
