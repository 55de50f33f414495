"""The randomized benchmark of the diagnosis (labkit.validation.randomized), a small slice
with fixed seeds on the analytic toy (toy_world.py); the DEM drum version is
benchmarks/diagnose_randomized.py --world drum."""

import numpy as np
import pytest
from toy_world import toy_world
from validation_toy import toy_predict

from labkit.validation.randomized import draw_case, run_randomized, summarize


def test_drawn_designs_vary_kept_factors_and_record_unused_covariates():
    rng = np.random.default_rng(5)
    for k in range(20):
        design, case, info = draw_case(toy_world(), rng, k)
        assert 8 <= len(design) <= 16
        kept = info["factors"].split(",")
        assert len(kept) >= 2
        # every kept factor shows at least two levels; the others one
        for f in toy_world().factors:
            assert (design[f].nunique() >= 2) == (f in kept), (f, kept)
        assert {"humidity_percent", "operator"} <= set(design.columns)
        assert case.hidden in (None, "unexplained", "rolling_resistance", "cohesion",
                               "base_friction")


def test_randomized_slice_meets_the_targets_on_the_toy():
    # 30 cases drawn with seed 7 (a seed not used while the method was built; measured:
    # 18 single-effect cases, 7 of them beyond 2 noise sd after a common shift). Over 180
    # cases of seeds 1-3 a wrong effect was named in 1.7-3.3 %, so a 30-case slice may hold
    # 2 by chance: at most 2 is the bound
    res = run_randomized(toy_predict, toy_world(), 30, seed=7)
    s = summarize(res)
    assert s["cases"] == 30
    assert int(res["wrong_strong"].sum()) <= 2
    assert s["cases_effect_ge_2sd"] >= 5
    assert s["right_first_rate"] >= 0.9
    # the truth inside the re-fit's 95 % interval in most of them
    assert s["truth_in_95ci_rate"] >= 0.8
    # no hidden effect: "no effect needed" every time
    assert s["no_effect_said_none"] == pytest.approx(1.0)
    assert s["rmse_after_over_noise_median"] <= 1.5
