"""The randomized benchmark of the diagnosis (labkit.validation.randomized), a small slice
with fixed seeds on the analytic toy (toy_world.py); the DEM drum version is
benchmarks/diagnose_randomized.py --world drum."""

import math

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
    # an "unexplained" verdict's suggestion names the truth (seed 7: case 4, base-plate
    # friction 1.93 sd, suggested; over 1,200 cases of seeds 1-4, 11, 12, 25 of 25 did)
    sugg = res[res["suggested"].fillna("") != ""]
    assert len(sugg) >= 1
    assert sugg["right_suggested"].all()
    assert s["right_named_or_suggested_rate"] >= s["right_named_rate"]



def test_signatures_at_calibrated_probe_the_candidates_where_the_base_fit_ends(monkeypatch):
    # the benchmark's --signatures calibrated takes labkit diagnose's path: the candidates'
    # signatures are measured at the calibrated friction, not at the model's start (0.5)
    import labkit.validation.workflow as wf

    seen = []

    def recording(predict, model, table, cal, *, seeds=None, theta=None):
        seen.append(float((cal.theta if theta is None else theta)[0]))
        return real(predict, model, table, cal, seeds=seeds, theta=theta)

    real = wf.measure_signatures
    monkeypatch.setattr(wf, "measure_signatures", recording)
    run_randomized(toy_predict, toy_world(), 2, seed=7, signatures_at="start")
    assert seen == [0.5, 0.5]
    seen.clear()
    res = run_randomized(toy_predict, toy_world(), 2, seed=7, signatures_at="calibrated")
    assert len(seen) == 2 and all(abs(f - 0.5) > 1e-3 for f in seen)
    assert len(res) == 2


def test_a_case_replayed_alone_gets_the_row_it_had_in_the_whole_run():
    # the other cases are still drawn (their designs, truths and the noise seed follow
    # the case number), so case 5 alone is case 5 of the run: measured on the toy, seed 7
    whole = run_randomized(toy_predict, toy_world(), 6, seed=7)
    alone = run_randomized(toy_predict, toy_world(), 6, seed=7, only=[5])
    assert list(alone["case"]) == ["R5"]
    a, b = whole.iloc[4].to_dict(), alone.iloc[0].to_dict()

    def same(x, y):
        missing = (x is None or x != x) and (y is None or y != y)
        return missing or x == y

    assert {k for k in a if not same(a[k], b[k])} == set()


def test_unabsorbed_is_what_the_calibrated_model_misses_of_the_truth_beyond_seed_scatter():
    from labkit.validation.randomized import unabsorbed

    truth = np.array([30.0, 31.0, 32.0, 33.0])
    # 0.4 deg off on every row: RMS 0.4 with exact seed means
    assert unabsorbed(truth, np.zeros(4), truth + 0.4, np.zeros(4)) == \
        pytest.approx(0.4, abs=1e-12)
    # seed means of 0.3 deg each side: 0.16 - (0.09 + 0.09) < 0, nothing left
    assert unabsorbed(truth, np.full(4, 0.3), truth + 0.4, np.full(4, 0.3)) == 0.0
    # 1 deg off with 0.3 deg each side: sqrt(1 - 0.18)
    assert unabsorbed(truth, np.full(4, 0.3), truth - 1.0, np.full(4, 0.3)) == \
        pytest.approx(math.sqrt(0.82), abs=1e-12)
    # on the toy every single-effect case gets a value, and a case whose calibrated model
    # misses the truth by far gets a large one
    res = run_randomized(toy_predict, toy_world(), 12, seed=7)
    one = res[res["effect"].isin(["rolling_resistance", "cohesion", "base_friction"])]
    assert len(one) >= 3
    assert (one["unabsorbed_sd"] >= 0).all()
    assert np.isfinite(one["unabsorbed_sd"]).all()


def test_summary_reports_the_rates_beyond_the_calibration_beside_the_targets():
    import pandas as pd

    base = {"verdict": "effect", "wrong_strong": False, "right_named": True,
            "right_suggested": False, "compared": "", "right_compared": False,
            "compared_best_right": False, "truth_in_95ci": True,
            "rmse_after_over_noise": 1.0}
    rows = [
        # 3 sd beyond a shift, but the calibrated friction absorbs all but 0.5 sd: missed
        {**base, "effect": "cohesion", "beyond_shift_sd": 3.0, "unabsorbed_sd": 0.5,
         "right_first": False, "strength_ok": False},
        {**base, "effect": "cohesion", "beyond_shift_sd": 3.0, "unabsorbed_sd": 2.5,
         "right_first": True, "strength_ok": True},
        # below 2 sd beyond a shift, 2.2 sd that the calibration leaves: counted there only
        {**base, "effect": "rolling_resistance", "beyond_shift_sd": 1.5,
         "unabsorbed_sd": 2.2, "right_first": True, "strength_ok": False},
    ]
    s = summarize(pd.DataFrame(rows))
    assert s["cases_effect_ge_2sd"] == 2
    assert s["right_first_rate"] == pytest.approx(0.5)
    assert s["strength_within_30pct_rate"] == pytest.approx(0.5)
    assert s["cases_unabsorbed_ge_2sd"] == 2
    assert s["right_first_rate_unabsorbed"] == pytest.approx(1.0)
    assert s["strength_within_30pct_rate_unabsorbed"] == pytest.approx(0.5)
    # the target is still judged on the shift's denominator
    assert s["met"]["right_first"] is False
