"""The whole workflow on the analytic toy of conftest.py: synth -> validate -> diagnose ->
add the effect -> error falls. The DEM versions are in test_hidden_dem.py."""

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from validation_toy import toy_predict

from labkit.validation.history import load_history, record_step
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.report import write_report
from labkit.validation.synth import synthesize
from labkit.validation.workflow import add_effects, validate

COLUMNS = {"balls_per_clump": "balls_per_clump", "d50_mm": "d50_mm",
           "drop_height_mm": "drop_height_mm"}
MODEL = {"seeds": [1, 2], "setup": {"friction": 0.5},
         "conditions": {"columns": COLUMNS},
         "calibrate": [{"name": "friction", "start": 0.5, "step": 0.05, "lower": 0.05,
                        "upper": 2.0}],
         "candidates": [
             {"name": "rolling_resistance", "param": "effects.rolling_resistance.mu_r",
              "probe": 0.05, "lower": 0.0, "upper": 1.0},
             {"name": "base_friction", "param": "effects.base_friction.mu", "off": 0.5,
              "probe": 0.3, "per": "base_material", "lower": 0.0, "upper": 2.0},
             {"name": "cohesion", "param": "effects.cohesion.gamma", "probe": 0.2,
              "lower": 0.0, "upper": 5.0}]}


def design():
    rows = []
    for i, (bpc, d50, mat) in enumerate(itertools.product([1, 4], [0.3, 1.2],
                                                          ["glass", "rubber"])):
        rows.append({"balls_per_clump": bpc, "d50_mm": d50, "base_material": mat,
                     "drop_height_mm": 100 + 100 * (i % 3)})
    return pd.DataFrame(rows)


def truth(**extra):
    return ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.7},
                                "conditions": {"columns": COLUMNS}, **extra})


def run_case(t, noise=0.5):
    meas = synthesize(toy_predict, t, design(), noise_deg=noise, seed=3)
    table = MeasurementTable.from_frame(meas)
    model = ModelFile.from_dict(MODEL)
    return table, model, validate(toy_predict, model, table)


def test_synth_writes_nothing_of_the_truth():
    t = truth(effects={"rolling_resistance": {"mu_r": 0.1}})
    meas = synthesize(toy_predict, t, design(), noise_deg=0.5, seed=3)
    assert list(meas.columns) == list(design().columns) + ["repose_deg", "repose_sd_deg"]
    assert (meas["repose_sd_deg"] == 0.5).all()
    # same seed, same table; another noise seed, another table
    again = synthesize(toy_predict, t, design(), noise_deg=0.5, seed=3)
    assert meas.equals(again)
    other = synthesize(toy_predict, t, design(), noise_deg=0.5, seed=4)
    assert not np.allclose(meas["repose_deg"], other["repose_deg"])


@pytest.mark.parametrize("name, extra, truth_value", [
    ("rolling_resistance", {"effects": {"rolling_resistance": {"mu_r": 0.1}}}, 0.1),
    ("cohesion", {"effects": {"cohesion": {"gamma": 0.5}}}, 0.5),
])
def test_hidden_effect_found_and_error_falls(name, extra, truth_value):
    table, model, res = run_case(truth(**extra))
    d = res.diagnosis
    assert d.verdict == "effect" and d.best == name
    after = validate(toy_predict, add_effects(model, [name], {name: float(
        d.result(name).strength[0])}), table, run_diagnosis=False)
    fitted = after.calibration.params[d.result(name).param]
    assert abs(fitted - truth_value) <= 0.3 * truth_value
    assert after.metrics["rmse_deg"] <= 1.5 * 0.5 < res.metrics["rmse_deg"]


def test_no_hidden_effect_needs_none():
    _, _, res = run_case(truth())
    d = res.diagnosis
    assert d.verdict == "no effect needed"
    # the verdict carries the best candidate's cross-validation and the residual's
    # covariate test, like every other verdict (issue 18): the strongest of the 4 columns
    # at p = 0.52 is 1 after Bonferroni (4 x 0.52, capped)
    best = d.ranking[0]
    assert f"cross-validated {100 * best.cv_explained:.0f} %" in d.message
    a = d.association[0]
    assert (f"the residual follows no recorded column (strongest: {a['covariate']}, "
            f"{a['test']} {a['signed']:+.2f}, p = {a['p_value']:.2g}, "
            f"{min(1.0, a['p_value'] * len(d.association)):.2g} over the "
            f"{len(d.association)} columns tested)") in d.message
    # and what it could not have seen: sqrt(mean sigma^2) x sqrt((chi2_99(dof) - dof) / n)
    sig = res.calibration.sigma_total
    dof = d.dof
    lim = math.sqrt(float(np.mean(sig**2))) * math.sqrt(
        (stats.chi2.ppf(0.99, dof) - dof) / sig.size)
    assert f"would show half the time from about {lim:.2g} deg RMS over the rows" in d.message


def test_detection_limit_matches_a_simulated_half_detection():
    # the verdict holds while chi2 < chi2_99(dof): an effect at the stated limit, drawn
    # with noise, should pass unseen about half the time (Monte Carlo, 4,000 draws)
    from labkit.validation.diagnose import detection_limit

    rng = np.random.default_rng(3)
    n = dof = 12           # no parameter fitted here: every row's residual counts
    sig = np.full(n, 0.7)
    lim = detection_limit(sig, dof)
    e = np.full(n, lim)   # the same size on every row (a shift the fit does not absorb)
    chi2 = (((e + rng.normal(0, 0.7, (4000, n))) / sig) ** 2).sum(axis=1)
    # exactly: the noncentral chi2 (12 dof, lambda = chi2_crit - 12 = 14.2) is below
    # chi2_crit = 26.2 with probability 0.540 (scipy.stats.ncx2); measured 0.5445
    unseen = float(np.mean(chi2 < stats.chi2.ppf(0.99, dof)))
    assert unseen == pytest.approx(
        stats.ncx2.cdf(stats.chi2.ppf(0.99, dof), dof, stats.chi2.ppf(0.99, dof) - dof),
        abs=0.03)


def test_unregistered_effect_is_unexplained_with_its_condition():
    _, _, res = run_case(truth(effects={"user_drag": {"k": 1.5}}))
    assert res.diagnosis.verdict == "unexplained"
    assert res.diagnosis.follows["covariate"] == "drop_height_mm"


def test_report_files_and_history(tmp_path):
    table, model, res = run_case(truth(effects={"rolling_resistance": {"mu_r": 0.1}}))
    s0 = res.summary()
    steps = record_step(tmp_path, {"effects": [], "rmse_deg": s0["rmse_deg"]}, "h")
    after = validate(toy_predict, add_effects(model, ["rolling_resistance"]), table)
    steps = record_step(tmp_path, {"effects": ["rolling_resistance"],
                                   "rmse_deg": after.metrics["rmse_deg"]}, "h")
    files = write_report(tmp_path, after, steps, title="toy")
    for key in ("report", "predictions", "parity", "residuals", "rmse_by_step", "diagnosis"):
        assert (tmp_path / files[key].split("/")[-1]).stat().st_size > 0
    html = (tmp_path / "report.html").read_text()
    assert "rmse_by_step.png" in html and "Diagnosis" in html
    pred = pd.read_csv(tmp_path / "predictions.csv")
    # disagreeing rows first
    flags = pred["disagree"].tolist()
    assert flags == sorted(flags, reverse=True)
    assert [s["label"] for s in load_history(tmp_path, "h")] == ["base", "+rolling_resistance"]
    assert load_history(tmp_path, "other-table") == []


def test_run_hidden_checks_issue_criteria():
    from labkit.validation.hidden import HiddenCase, run_hidden

    model = ModelFile.from_dict(MODEL)
    cases = [HiddenCase("rr", truth(effects={"rolling_resistance": {"mu_r": 0.1}}),
                        "rolling_resistance", 0.1),
             HiddenCase("none", truth(), None),
             HiddenCase("user", truth(effects={"user_drag": {"k": 1.5}}), "unexplained")]
    results = [run_hidden(toy_predict, model, design(), c, noise_seed=3, base_iter=6)
               for c in cases]
    assert all(r.passed for r in results), [r.line() for r in results]
    rr = results[0]
    assert rr.ranking[0] == "rolling_resistance"
    assert abs(rr.strength_fitted - 0.1) <= 0.03 and rr.rmse_after <= 0.75
    # a wrong truth value is caught
    bad = run_hidden(toy_predict, model, design(),
                     HiddenCase("rr-wrong", cases[0].truth, "rolling_resistance", 0.3),
                     noise_seed=3, base_iter=6)
    assert not bad.passed and "within 30 %" in bad.failures[0]


def test_signatures_per_label_and_off_named_parameter():
    from labkit.validation.diagnose import measure_signatures
    from labkit.validation.fit import calibrate

    table, model, _ = run_case(truth())
    m = ModelFile.from_dict({**MODEL, "candidates": [
        {"name": "bf", "param": "effects.base_friction.mu", "off": "friction", "probe": 0.3,
         "per": "base_material", "lower": 0.0, "upper": 2.0}]})
    cal = calibrate(toy_predict, m, table)
    (sig,) = measure_signatures(toy_predict, m, table, cal)
    mu = cal.theta[0]
    # toy: angle(mu_b) - angle(absent, mu_b = 0.5) = -5 (exp(-0.3/0.2) - exp(-0.5/0.2));
    # the signature divides by probe - off = 0.3 - calibrated friction
    expect = -5 * (math.exp(-1.5) - math.exp(-2.5)) / (0.3 - mu)
    assert sig.levels == ("glass", "rubber")
    glass = (table.frame["base_material"] == "glass").to_numpy()
    assert sig.matrix[glass, 0] == pytest.approx(np.full(glass.sum(), expect), rel=1e-9)
    assert np.all(sig.matrix[glass, 1] == 0) and np.all(sig.matrix[~glass, 0] == 0)
    assert sig.off == pytest.approx(mu)
    # the toy's scatter is common to both sides, so the signature has no seed noise
    assert sig.noise_ratio == pytest.approx(0.0, abs=1e-9)


def test_signatures_at_start_reuse_the_start_runs():
    calls = []

    def counting(configs, seeds):
        calls.append(len(configs) * len(seeds))
        return toy_predict(configs, seeds)

    table, model, _ = run_case(truth(effects={"cohesion": {"gamma": 0.5}}))
    res = validate(counting, model, table, signatures_at="start")
    # first call: the start values; the last three: one batch per candidate
    assert calls[-3:] == [16, 16, 16]
    assert res.diagnosis.best == "cohesion"


def test_an_effect_along_a_parameter_stuck_on_its_bound_is_still_seen():
    from labkit.validation.workflow import validate

    # angle = 20 + 10 mu + 20 k on every row: k's signature is parallel to friction's
    # sensitivity, which could absorb it, but friction is capped at 0.6 and the data
    # (mu 0.6, k 0.2: 4 deg more) push it there
    def predict(configs, seeds):
        return np.array([[20 + 10 * c["friction"] + 20 * c.get("effects.k.k", 0.0)
                          for _ in seeds] for c in configs])

    frame = pd.DataFrame({"test_id": [f"T{i}" for i in range(6)],
                          "drop_height_mm": [100, 200, 300] * 2,
                          "repose_deg": np.full(6, 20 + 10 * 0.6 + 20 * 0.2)})
    table = MeasurementTable.from_frame(frame)
    model = ModelFile.from_dict({
        "seeds": [0], "calibrate": [{"name": "friction", "start": 0.3, "step": 0.05,
                                     "lower": 0.0, "upper": 0.6}],
        "candidates": [{"name": "k", "param": "effects.k.k", "off": 0.0, "probe": 0.1,
                        "lower": 0.0, "upper": 1.0}]})
    res = validate(predict, model, table)
    assert res.calibration.at_bound().tolist() == [True]
    assert res.diagnosis.best == "k"
    # the whole 4 deg residual over 20 deg per unit
    assert float(res.diagnosis.result("k").strength[0]) == pytest.approx(0.2, abs=1e-6)


def _refit(model, table):
    def refit(effects, starts, warm):
        return validate(toy_predict, add_effects(model, effects, starts).with_start(warm),
                        table)
    return refit


def test_effect_loop_adds_the_named_effect_and_stops_at_the_noise():
    from labkit.validation import effect_loop

    table, model, res = run_case(truth(effects={"rolling_resistance": {"mu_r": 0.1}}))
    loop = effect_loop(_refit(model, table), res, max_effects=3)
    assert loop.effects == ("rolling_resistance",)
    after = loop.steps[-1]
    # the re-fit recovers the truth (0.1) within 30 % and the error falls to the noise
    # (0.5 deg x the 1.5 criterion of the hidden-effect check)
    fitted = after.calibration.params["effects.rolling_resistance.mu_r"]
    assert abs(fitted - 0.1) <= 0.03
    assert after.metrics["rmse_deg"] <= 0.75 < res.metrics["rmse_deg"]
    assert after.diagnosis.verdict == "no effect needed"
    assert loop.stopped.startswith("the diagnosis names no effect to add (no effect needed")


def test_effect_loop_respects_max_effects_and_nothing_to_add():
    from labkit.validation import effect_loop

    table, model, res = run_case(truth(effects={"rolling_resistance": {"mu_r": 0.1}}))
    loop = effect_loop(_refit(model, table), res, max_effects=0)
    assert loop.steps == () and "at most 0 effect" in loop.stopped
    table, model, res = run_case(truth())
    loop = effect_loop(_refit(model, table), res, max_effects=2)
    assert loop.steps == () and "(no effect needed)" in loop.stopped


def test_effect_loop_tries_the_candidate_an_unexplained_diagnosis_suggests():
    from types import SimpleNamespace

    import pandas as pd

    from labkit.validation import effect_loop
    from labkit.validation.diagnose import Signature, diagnose

    # the suggestion of tests/labkit/validation/test_diagnose_linear.py (a plate effect
    # whose straight line explains 25 %): "unexplained", plates suggested
    lab = np.array(list("abababab"))
    m = np.zeros((8, 2))
    m[0, 0] = m[1, 1] = 1.0
    plates = Signature("plates", "p.plates", 0.0, 1.0, ("a", "b"), m, np.zeros_like(m))
    d = diagnose(np.where(lab == "a", 1.0, -1.0), np.full(8, 0.5), np.ones((8, 1)),
                 [plates], pd.DataFrame({"base_material": lab}))
    assert d.verdict == "unexplained" and d.suggested == ("plates",)
    none = SimpleNamespace(verdict="no effect needed", best=None, suggested=())

    def step(chi2, diagnosis):
        cal = SimpleNamespace(chi2=chi2, warm_start_values=lambda: {"friction": 0.5})
        return SimpleNamespace(calibration=cal, diagnosis=diagnosis)

    calls = []

    def refit(chi2):
        def f(effects, starts, warm):
            calls.append((effects, starts))
            return step(chi2, none)
        return f

    loop = effect_loop(refit(6.0), step(32.0, d), max_effects=2)
    assert loop.effects == ("plates",) and calls[0][0] == ("plates",)
    assert set(calls[0][1]["plates"]) == {"a", "b"}
    assert loop.stopped == "the diagnosis names no effect to add (no effect needed)"
    # a suggestion that does not lower the chi-square is not kept as a gain
    loop = effect_loop(refit(40.0), step(32.0, d), max_effects=2)
    assert loop.stopped == "adding plates did not lower the chi-square (32.0 -> 40.0)"


def test_run_hidden_compares_refits_where_the_diagnosis_says_its_ranking_is_no_evidence(
        monkeypatch):
    # the wiring of labkit.validation.hidden: a diagnosis flagged ``unreached`` (seed 9
    # R13 of the DEM drum, not drawn by the toy) has every candidate re-fitted alone; the
    # truth's re-fit is best here (the full design tells the three apart)
    import dataclasses

    import labkit.validation.hidden as H

    real = H.validate

    def flagged(*a, **k):
        v = real(*a, **k)
        if v.diagnosis is None:
            return v
        return dataclasses.replace(v, diagnosis=dataclasses.replace(v.diagnosis,
                                                                    unreached=True))

    monkeypatch.setattr(H, "validate", flagged)
    res = H.run_hidden(toy_predict, ModelFile.from_dict(MODEL), design(),
                       H.HiddenCase("rr", truth(effects={"rolling_resistance": {"mu_r": 0.1}}),
                                    "rolling_resistance", 0.1), noise_seed=3, base_iter=6)
    assert res.compared == ("rolling_resistance",)


def test_a_calibrated_value_pushed_against_its_bound_is_said_in_the_verdict():
    # truth: friction 0.9, no effect; the model file caps friction at 0.6, so friction ends
    # there with the residual pushing it further (10 atan(0.9) - 10 atan(0.6) = 1.9 deg on
    # every row) and is not projected out: a candidate takes up the shift, and the verdict
    # must say that the bound, not an effect, may be what is missing
    import copy

    m = copy.deepcopy(MODEL)
    m["calibrate"][0]["upper"] = 0.6
    t = ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.9},
                             "conditions": {"columns": COLUMNS}})
    table = MeasurementTable.from_frame(synthesize(toy_predict, t, design(), noise_deg=0.5,
                                                   seed=3))
    d = validate(toy_predict, ModelFile.from_dict(m), table).diagnosis
    assert d.bound == ("friction",) and d.to_dict()["bound"] == ["friction"]
    assert "friction ended on its upper bound 0.6 with the residual pushing it further" \
        in d.message and "widen the bound" in d.message
    # within its range nothing is said
    _, _, res = run_case(t)
    assert res.diagnosis.bound == () and "bound" not in res.diagnosis.message
