"""Re-fits compared (labkit.validation.compare) on the analytic toy (validation_toy.py):
ranked by BIC = chi2 + k ln n, a tie said where the design cannot tell, and the next tests
run with each effect at its own fit separate the tie once measured."""

import math

import pandas as pd
import pytest
from test_nexttest import confounded_design
from test_workflow_toy import MODEL, truth
from validation_toy import toy_predict

from labkit.errors import InputError
from labkit.validation.compare import TIE_BIC, compare_effects
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.nexttest import propose_tests
from labkit.validation.synth import synthesize

T = truth(effects={"rolling_resistance": {"mu_r": 0.1}})


def test_a_tie_on_a_confounded_design_is_separated_by_the_proposed_rows():
    design = confounded_design()
    meas = synthesize(toy_predict, T, design, noise_deg=0.5, seed=3)
    table = MeasurementTable.from_frame(meas)
    model = ModelFile.from_dict(MODEL)
    comp = compare_effects(toy_predict, model, table, ["rolling_resistance", "cohesion"])
    a, b = comp.alternatives
    # -2 ln L = chi2 + sum ln sigma^2, and k = 2 (friction, the strength) on n = 8 rows
    ln_s2 = sum(math.log(s * s) for s in a.validation.calibration.sigma_total)
    assert a.bic == pytest.approx(a.chi2 + ln_s2 + 2 * math.log(8))
    assert b.bic - a.bic < TIE_BIC and set(comp.tied) == {"rolling_resistance", "cohesion"}
    assert comp.pairs() == [(comp.best, next(t for t in comp.tied if t != comp.best))]
    fits = comp.fits()
    assert set(fits["cohesion"]) == {"friction", "effects.cohesion.gamma"}
    props = propose_tests(toy_predict, model, table, a.validation.calibration, None,
                          pairs=comp.pairs(), fits=fits, n_best=2)
    assert {(p.conditions["balls_per_clump"], p.conditions["d50_mm"]) for p in props} == \
        {(1, 1.2), (4, 0.3)}
    new = pd.DataFrame([{**design.iloc[0].to_dict(), **p.conditions} for p in props])
    more = pd.concat([meas, synthesize(toy_predict, T, new, noise_deg=0.5, seed=4)],
                     ignore_index=True)
    comp2 = compare_effects(toy_predict, model, MeasurementTable.from_frame(more),
                            ["rolling_resistance", "cohesion"])
    assert comp2.best == "rolling_resistance" and comp2.tied == ("rolling_resistance",)
    assert comp2.alternatives[1].bic - comp2.alternatives[0].bic > 10
    v, se = comp2.alternatives[0].strength()["effects.rolling_resistance.mu_r"]
    assert v == pytest.approx(0.1, rel=0.3) and se > 0


def test_one_effect_is_no_comparison():
    table = MeasurementTable.from_frame(synthesize(toy_predict, T, confounded_design(),
                                                   noise_deg=0.5, seed=3))
    with pytest.raises(InputError, match="at least two"):
        compare_effects(toy_predict, ModelFile.from_dict(MODEL), table,
                        ["cohesion", "cohesion"])


def _loop_parts(model, table):
    from labkit.validation.workflow import add_effects, validate

    calls = []

    def refit(effects, starts, warm):
        return validate(toy_predict, add_effects(model, effects, starts).with_start(warm),
                        table)

    def compare(effects, names, starts, warm):
        calls.append((effects, list(names)))
        return compare_effects(toy_predict, add_effects(model, effects, starts), table, names,
                               starts=starts, warm=warm)

    return refit, compare, calls


def test_the_effect_loop_compares_confusable_candidates_before_it_adds_one():
    # noise seed 3 on the confounded design: the diagnosis names cohesion, confusable with
    # rolling resistance (the truth); the loop re-fits both, adds the better fit and starts
    # its step where that fit ended (one Gauss-Newton step, the same chi-square)
    from labkit.validation import effect_loop, validate

    table = MeasurementTable.from_frame(synthesize(toy_predict, T, confounded_design(),
                                                   noise_deg=0.5, seed=3))
    model = ModelFile.from_dict(MODEL)
    res = validate(toy_predict, model, table)
    assert res.diagnosis.best == "cohesion"
    assert res.diagnosis.confusable_with("cohesion") == ["rolling_resistance"]
    refit, compare, calls = _loop_parts(model, table)
    loop = effect_loop(refit, res, max_effects=2, compare=compare)
    assert calls == [((), ["cohesion", "rolling_resistance"])]
    comp = loop.comparisons[0]
    assert loop.effects == (comp.best,) and set(comp.tied) == {"cohesion", "rolling_resistance"}
    step = loop.steps[0].calibration
    assert step.chi2 == pytest.approx(comp.alternatives[0].validation.calibration.chi2,
                                      rel=1e-3)
    assert step.iterations <= 1
    # without compare the loop adds what the diagnosis named
    plain = effect_loop(refit, res, max_effects=2)
    assert plain.effects[0] == "cohesion" and plain.comparisons == (None,) * len(plain.steps)


def test_an_unreached_ranking_adds_the_best_refit_only_where_it_beats_the_model_without():
    from types import SimpleNamespace

    from labkit.validation import effect_loop

    # the wiring on a stub: an "unexplained" diagnosis whose ranking is no evidence
    # (unreached) has every candidate compared; BIC of the model without = 40 + 1 ln 8
    d = SimpleNamespace(verdict="unexplained", best=None, suggested=(), unreached=True,
                        ranking=(SimpleNamespace(name="a"), SimpleNamespace(name="b")),
                        strengths=lambda: {"a": 0.1, "b": 0.2})
    done = SimpleNamespace(verdict="no effect needed", best=None, suggested=(),
                           unreached=False, ranking=())
    base_cal = SimpleNamespace(chi2=40.0, labels=("friction",), residual=[0.0] * 8,
                               neg2_log_likelihood=lambda: 40.0,
                               warm_start_values=lambda: {"friction": 0.5})
    first = SimpleNamespace(calibration=base_cal, diagnosis=d)
    base = 40.0 + math.log(8)

    def comparison(bic_best):
        cal = SimpleNamespace(warm_start_values=lambda: {"friction": 0.6, "a": 0.15})
        alt = SimpleNamespace(effect="a", bic=bic_best, acts=lambda: True,
                              validation=SimpleNamespace(calibration=cal))
        return SimpleNamespace(alternatives=(alt,), best="a", message="a best")

    seen = []

    def refit(effects, starts, warm):
        seen.append((effects, starts, warm))
        cal = SimpleNamespace(chi2=5.0, warm_start_values=lambda: {})
        return SimpleNamespace(calibration=cal, diagnosis=done)

    loop = effect_loop(refit, first, max_effects=2,
                       compare=lambda e, names, s, w: comparison(base - TIE_BIC + 0.5))
    assert loop.steps == () and "none beats the model without it" in loop.stopped
    loop = effect_loop(refit, first, max_effects=2,
                       compare=lambda e, names, s, w: comparison(base - TIE_BIC - 0.5))
    assert loop.effects == ("a",)
    assert seen[-1] == (("a",), {"a": 0.1}, {"friction": 0.6, "a": 0.15})


def test_a_refit_whose_strength_stays_within_its_interval_of_off_does_not_show_it_acting():
    # no effect in the truth: both re-fits put their strength within 1.96 se of 0 (the
    # toy at noise seed 3: mu_r 0.005 +- 0.012, gamma 0.046 +- 0.095) and the message says
    # the model fits as well without; with rolling resistance 0.1 in the truth its re-fit
    # reads 0.115 +- 0.033, 3.5 se from 0
    from test_workflow_toy import run_case, truth

    table, model, _ = run_case(truth())
    comp = compare_effects(toy_predict, model, table, ["rolling_resistance", "cohesion"])
    assert [a.acts() for a in comp.alternatives] == [False, False]
    assert "the model fits as well without" in comp.message
    table, model, _ = run_case(T)
    comp = compare_effects(toy_predict, model, table, ["rolling_resistance", "cohesion"])
    rr = next(a for a in comp.alternatives if a.effect == "rolling_resistance")
    v, se = rr.strength()["effects.rolling_resistance.mu_r"]
    assert rr.acts() and v / se > 1.96
    assert "fits as well without" not in comp.message
