"""The next test to run, on the analytic toy (validation_toy.py): a design in which grain
shape and grain size move together cannot tell rolling resistance (acts on round grains,
1 / balls_per_clump) from cohesion (acts on fine grains, 1 / d50); the proposed rows vary
the two apart, and adding them (measured from the same truth) separates the pair."""

import pandas as pd
from test_workflow_toy import MODEL, truth
from validation_toy import toy_predict

from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.nexttest import pairs_to_separate, propose_tests
from labkit.validation.synth import synthesize
from labkit.validation.workflow import validate


def confounded_design():
    # balls_per_clump 1 always with d50 0.3 mm, 4 always with 1.2 mm
    return pd.DataFrame([{"balls_per_clump": bpc, "d50_mm": d50, "base_material": "glass",
                          "drop_height_mm": 100 + 50 * i}
                         for i, (bpc, d50) in enumerate([(1, 0.3), (4, 1.2)] * 4)])


def test_proposed_rows_separate_a_confounded_pair():
    design = confounded_design()
    t = truth(effects={"rolling_resistance": {"mu_r": 0.1}})
    meas = synthesize(toy_predict, t, design, noise_deg=0.5, seed=3)
    model = ModelFile.from_dict(MODEL)
    res = validate(toy_predict, model, MeasurementTable.from_frame(meas))
    d = res.diagnosis
    # on this design the two are one signature (cosine 1.00): the wrong one may rank first
    assert ("cohesion", "rolling_resistance") in pairs_to_separate(d) or \
        ("rolling_resistance", "cohesion") in pairs_to_separate(d)
    props = propose_tests(toy_predict, model, MeasurementTable.from_frame(meas),
                          res.calibration, d, n_best=2)
    # the two best are the off-diagonal conditions, each separating by > 4 sd:
    # round and coarse (1, 1.2 mm) and clumped and fine (4, 0.3 mm)
    cells = {(p.conditions["balls_per_clump"], p.conditions["d50_mm"]) for p in props}
    assert cells == {(1, 1.2), (4, 0.3)}
    assert all(p.gain > 16 for p in props)
    new = pd.DataFrame([{**design.iloc[0].to_dict(), **p.conditions} for p in props])
    more = pd.concat([meas, synthesize(toy_predict, t, new, noise_deg=0.5, seed=4)],
                     ignore_index=True)
    d2 = validate(toy_predict, model, MeasurementTable.from_frame(more)).diagnosis
    assert d2.verdict == "effect" and d2.best == "rolling_resistance"
    assert "cohesion" not in d2.confusable_with("rolling_resistance")


def test_a_design_that_separates_already_proposes_nothing():
    # the full factorial of test_workflow_toy.py varies shape and size independently: the
    # rolling-resistance truth is found with no confusable partner, so nothing is proposed
    # and no model run is spent
    from test_workflow_toy import run_case

    table, model, res = run_case(truth(effects={"rolling_resistance": {"mu_r": 0.1}}))
    assert res.diagnosis.best == "rolling_resistance"
    assert pairs_to_separate(res.diagnosis) == []

    def no_runs(configs, seeds):
        raise AssertionError("no run expected")

    assert propose_tests(no_runs, model, table, res.calibration, res.diagnosis) == []


def test_a_strength_outside_the_physical_range_is_run_at_its_bound():
    # on the DEM drum (benchmarks/nexttest_drum.py, truth cohesion) the linear fit put
    # surface energy at -0.00097 J/m^2 and every proposal run failed ("surface_energy must
    # be >= 0"); the candidate is run at its lower bound instead
    design = confounded_design()
    t = truth(effects={"rolling_resistance": {"mu_r": 0.1}})
    meas = synthesize(toy_predict, t, design, noise_deg=0.5, seed=3)
    model = ModelFile.from_dict(MODEL)
    table = MeasurementTable.from_frame(meas)
    res = validate(toy_predict, model, table)
    seen = []

    def recording(configs, seeds):
        seen.extend(configs)
        return toy_predict(configs, seeds)

    class Negative:
        @staticmethod
        def strengths():
            return {"rolling_resistance": 0.1, "cohesion": -0.3}

    props = propose_tests(recording, model, table, res.calibration, Negative(),
                          pairs=[("rolling_resistance", "cohesion")], n_best=2)
    gammas = [c["effects.cohesion.gamma"] for c in seen if "effects.cohesion.gamma" in c]
    assert gammas and all(g == 0.0 for g in gammas)  # MODEL: cohesion lower = 0.0
    assert props and all(p.pair == ("rolling_resistance", "cohesion") for p in props)
