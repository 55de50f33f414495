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
