import math

import numpy as np
import pandas as pd
import pytest

from labkit.validation.fit import Parameterization, calibrate, seed_se
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile


def linear_predict(configs, seeds):
    # angle = 20 + 10 mu + 3 h/100: exactly linear, no seed scatter
    return np.array([[20 + 10 * c["friction"] + 3 * c.get("drop_height_mm", 0) / 100
                      for _ in seeds] for c in configs])


def table(mu, h=(100, 200, 300, 100, 200, 300), sand=("A", "A", "A", "B", "B", "B")):
    mu = np.broadcast_to(np.asarray(mu, float), (len(h),))
    y = 20 + 10 * mu + 3 * np.asarray(h) / 100
    return MeasurementTable.from_frame(pd.DataFrame({"sand": list(sand),
                                                     "drop_height_mm": list(h),
                                                     "repose_deg": y}))


MODEL = {"seeds": [0], "conditions": {"columns": {"drop_height_mm": "drop_height_mm"}},
         "calibrate": [{"name": "friction", "start": 0.3, "step": 0.05, "lower": 0.0,
                        "upper": 2.0}]}


def test_linear_model_recovers_friction_in_one_step():
    t = table(0.74)
    cal = calibrate(linear_predict, ModelFile.from_dict(MODEL), t)
    # Levenberg-Marquardt damping (lambda 1e-3, then 1e-4...) leaves ~1e-3 of the first
    # step, removed by the next ones
    assert cal.theta[0] == pytest.approx(0.74, abs=1e-6)
    assert cal.residual == pytest.approx(np.zeros(6), abs=1e-5)
    # J = 10 deg per unit on each row, sigma 0.5: se = 0.5 / (10 sqrt 6)
    assert cal.jacobian[:, 0] == pytest.approx(np.full(6, 10.0))
    assert cal.se[0] == pytest.approx(0.5 / (10 * math.sqrt(6)), rel=1e-6)
    assert cal.iterations >= 1 and cal.converged


def test_per_sand_parameter_is_one_value_per_label():
    mu = np.array([0.5, 0.5, 0.5, 0.9, 0.9, 0.9])
    t = table(mu)
    m = ModelFile.from_dict({**MODEL, "calibrate": [{**MODEL["calibrate"][0], "per": "sand"}]})
    cal = calibrate(linear_predict, m, t)
    assert cal.labels == ("friction[A]", "friction[B]")
    assert cal.theta == pytest.approx([0.5, 0.9], abs=1e-6)
    assert cal.start_values() == {"friction": {"A": pytest.approx(0.5),
                                               "B": pytest.approx(0.9)}}


def test_bounds_hold():
    t = table(3.0)                         # needs friction 3 > upper bound 2
    cal = calibrate(linear_predict, ModelFile.from_dict(MODEL), t)
    assert cal.theta[0] == pytest.approx(2.0)
    assert any("bound" in w for w in cal.warnings)


def test_nonlinear_toy_converges(predict):
    # the conftest toy: 22 + 10 atan(mu) (1 + 0.05 (bpc - 1)) - 5 exp(-0.5/0.2) + scatter
    rows = pd.DataFrame({"balls_per_clump": [1, 4, 1, 4, 2, 3]})
    cfgs = [{"friction": 0.8, "balls_per_clump": b} for b in rows["balls_per_clump"]]
    y = predict(cfgs, [5, 6]).mean(axis=1)
    rows["repose_deg"] = y
    m = ModelFile.from_dict({"seeds": [5, 6],
                             "conditions": {"columns": {"balls_per_clump": "balls_per_clump"}},
                             "calibrate": [{"name": "friction", "start": 0.3, "step": 0.05,
                                            "lower": 0.0, "upper": 3.0}]})
    cal = calibrate(predict, m, MeasurementTable.from_frame(rows))
    # common seeds: the toy's scatter cancels, so the fit is exact up to the tolerance
    assert cal.theta[0] == pytest.approx(0.8, abs=5e-3)


def test_parameterization_masks_rows():
    t = table(0.5)
    m = ModelFile.from_dict({**MODEL, "calibrate": [{**MODEL["calibrate"][0], "per": "sand"}]})
    p = Parameterization.build(m, t)
    assert p.masks.tolist() == [[True] * 3 + [False] * 3, [False] * 3 + [True] * 3]
    cfgs = p.configs(np.array([0.1, 0.2]))
    assert [c["friction"] for c in cfgs] == [0.1] * 3 + [0.2] * 3


def test_step_into_a_region_without_an_angle_is_rejected_and_retried():
    # angle = 20 + 40 sqrt(mu), and no pile (ComputationError) below mu = 0.05. The data are
    # at mu = 0.16 (36 deg). From mu = 1 the Gauss-Newton step, (60 - 36) / 20 = 1.2 down,
    # clips to the bound 0 where there is no angle; halved (lambda = 1) it lands at 0.4, and
    # the following steps converge on 0.16
    from labkit.errors import ComputationError

    def predict(configs, seeds):
        if any(c["friction"] < 0.05 for c in configs):
            raise ComputationError("no pile")
        return np.array([[20 + 40 * math.sqrt(c["friction"]) for _ in seeds] for c in configs])

    t = MeasurementTable.from_frame(pd.DataFrame({"sand": ["A"] * 3, "repose_deg": [36.0] * 3}))
    m = ModelFile.from_dict({"seeds": [0], "calibrate": [
        {"name": "friction", "start": 1.0, "step": 0.05, "lower": 0.0, "upper": 2.0}]})
    cal = calibrate(predict, m, t, max_iter=10)
    assert cal.theta[0] == pytest.approx(0.16, abs=1e-3)
    assert any("rejected: no pile" in w for w in cal.warnings)


def noisy_predict(configs, seeds):
    # angle = 20 + 10 mu plus a scatter of sd 1 deg that changes with mu (no common random
    # numbers): a finite difference of 0.01 in mu (0.1 deg) is lost in it
    out = []
    for c in configs:
        row = []
        for s in seeds:
            rng = np.random.default_rng([int(s), int(round(c["friction"] * 1e6))])
            row.append(20 + 10 * c["friction"] + rng.standard_normal())
        out.append(row)
    return np.array(out)


def test_a_step_lost_in_the_scatter_is_widened():
    from labkit.validation.fit import DETECT_SE, MAX_WIDEN, _jacobian

    m = ModelFile.from_dict({**MODEL, "seeds": [1, 2, 3, 4],
                             "calibrate": [{"name": "friction", "start": 0.5, "step": 0.01,
                                            "lower": 0.0, "upper": 2.0}]})
    t = table(0.5)
    param = Parameterization.build(m, t)
    theta = param.start.copy()
    from labkit.validation.fit import evaluate

    runs0 = evaluate(noisy_predict, param, theta, (1, 2, 3, 4))
    _jacobian(noisy_predict, param, theta, runs0, (1, 2, 3, 4))
    # shift 10 h deg against se ~ sqrt(2) / sqrt(4) = 0.71 deg: h = 0.01 (0.1 deg) and
    # 0.02 fail 3 se; each failure doubles the step, at most MAX_WIDEN times
    assert MAX_WIDEN == 2 and DETECT_SE == 3.0
    assert param.step[0] == pytest.approx(0.04)


def test_exact_model_keeps_its_step():
    from labkit.validation.fit import _jacobian, evaluate

    m = ModelFile.from_dict({**MODEL, "seeds": [0, 1]})
    param = Parameterization.build(m, table(0.5))
    runs0 = evaluate(linear_predict, param, param.start, (0, 1))
    jac, _, _ = _jacobian(linear_predict, param, param.start.copy(), runs0, (0, 1))
    # no seed scatter: the shift's se is 0, any change is detectable
    assert param.step[0] == 0.05 and jac[:, 0] == pytest.approx(np.full(6, 10.0))


def test_a_parameter_stuck_on_its_bound_is_flagged_and_restarted():
    m = ModelFile.from_dict({**MODEL, "calibrate": [{"name": "friction", "start": 0.3,
                                                      "step": 0.05, "lower": 0.0,
                                                      "upper": 0.6}]})
    cal = calibrate(linear_predict, m, table(0.9))      # the data want mu = 0.9 > 0.6
    assert cal.theta[0] == pytest.approx(0.6)
    assert cal.at_bound().tolist() == [True]
    assert cal.warm_start_values() == {"friction": 0.3}
    assert cal.start_values() == {"friction": pytest.approx(0.6)}
    inside = calibrate(linear_predict, m, table(0.4))
    assert inside.at_bound().tolist() == [False]
    assert inside.warm_start_values() == {"friction": pytest.approx(0.4, abs=1e-6)}


def test_a_probe_lost_in_the_scatter_is_moved_further_from_off():
    from labkit.validation.diagnose import measure_signatures

    def predict(configs, seeds):
        # 20 + 10 mu + 30 k, with a scatter of sd 1 deg drawn anew for every (mu, k)
        out = []
        for c in configs:
            k = c.get("effects.x.k", 0.0)
            key = [int(round(c["friction"] * 1e6)), int(round(k * 1e6))]
            out.append([20 + 10 * c["friction"] + 30 * k
                        + np.random.default_rng([int(s), *key]).standard_normal()
                        for s in seeds])
        return np.array(out)

    m = ModelFile.from_dict({**MODEL, "seeds": [1, 2, 3, 4], "candidates": [
        {"name": "x", "param": "effects.x.k", "off": 0.0, "probe": 0.01, "lower": 0.0,
         "upper": 1.0}]})
    t = table(0.5)
    cal = calibrate(predict, m, t, max_iter=1)
    (sig,) = measure_signatures(predict, m, t, cal)
    # 30 x 0.01 = 0.3 deg, then 0.6 deg, against 3 x 0.71 deg: doubled twice, to 0.04
    assert sig.probe == pytest.approx(0.04)
    # the signature is still per unit of strength: 30 deg per unit, within its scatter
    assert float(np.mean(sig.matrix)) == pytest.approx(30.0, abs=3 * 0.71 / 0.04)


def saturating_predict(configs, seeds):
    # angle = 20 + 16 (1 - exp(-mu / 0.25)): steep near 0, flat beyond 0.6, no seed scatter
    return np.array([[20 + 16 * (1 - math.exp(-c["friction"] / 0.25)) for _ in seeds]
                     for c in configs])


def test_line_search_carries_a_short_first_order_step_on_a_flattening_response(
        monkeypatch):
    # truth mu = 0.6: 20 + 16 (1 - e^-2.4) = 34.548 deg on every row; from 0.05 the slope
    # is 16/0.25 e^-0.2 = 52 deg per unit, so the first Gauss-Newton step (about 0.2) falls
    # far short; the line search goes on along it
    y = 20 + 16 * (1 - math.exp(-0.6 / 0.25))
    t = MeasurementTable.from_frame(pd.DataFrame({"sand": ["A"] * 4, "repose_deg": [y] * 4}))
    m = ModelFile.from_dict({"seeds": [0], "calibrate": [
        {"name": "friction", "start": 0.05, "step": 0.02, "lower": 0.0, "upper": 2.0}]})
    cal = calibrate(saturating_predict, m, t, max_iter=3)
    assert cal.theta[0] == pytest.approx(0.6, abs=0.006)       # measured 0.5952
    assert cal.chi2_path[1] < 60                                # 57.9 after step 1
    # the same three steps without the line search end short, at 0.5749 (chi2 224.6 after
    # the first step)
    import labkit.validation.fit as fit

    monkeypatch.setattr(fit, "LINE_SEARCH_MAX", 1.0)
    short = calibrate(saturating_predict, m, t, max_iter=3)
    assert short.theta[0] == pytest.approx(0.5749, abs=1e-3)
    assert short.chi2_path[1] > 200


def test_a_fit_that_cannot_step_while_a_gain_is_expected_is_not_converged():
    # every trial point is worse than the start by construction (the predictor adds 50 deg
    # away from the start and its finite-difference point), though the slope at the start
    # promises a large gain
    def spiky(configs, seeds):
        return np.array([[20 + 10 * c["friction"] + (0 if abs(c["friction"] - 0.3) < 1e-9
                                                     or abs(c["friction"] - 0.35) < 1e-9
                                                     else 50.0) for _ in seeds]
                         for c in configs])
    t = table(0.74)
    cal = calibrate(spiky, ModelFile.from_dict(MODEL), t, max_iter=3)
    assert not cal.converged
    assert any("no trial step lowered it" in w for w in cal.warnings)
    # and it does not also claim to have run out of steps
    assert not any("steps before converging" in w for w in cal.warnings)


def test_a_joint_step_that_fails_on_one_level_still_moves_the_other(monkeypatch):
    # sand A is linear (truth 0.74); sand B (rows 400-600 mm, truth 0.31) gives +50 deg at
    # every point but its start 0.3 and finite-difference point 0.35, so every joint step,
    # which moves B towards 0.31, fails there. Sand A's own step, run on its rows alone, is
    # taken instead, and B stays at its start: its 0.1 deg residual on 3 rows is worth
    # 3 x (0.1 / 0.5)^2 = 0.12 of chi-square, less than the one unit a step must promise
    def half_spiky(configs, seeds):
        out = []
        for c in configs:
            mu, h = c["friction"], c["drop_height_mm"]
            a = 20 + 10 * mu + 3 * h / 100
            if h >= 400 and min(abs(mu - 0.3), abs(mu - 0.35)) > 1e-9:
                a += 50.0
            out.append([a for _ in seeds])
        return np.array(out)

    h = (100, 200, 300, 400, 500, 600)
    t = table(np.array([0.74, 0.74, 0.74, 0.31, 0.31, 0.31]), h=h)
    m = ModelFile.from_dict({**MODEL, "calibrate": [{**MODEL["calibrate"][0], "per": "sand"}]})
    cal = calibrate(half_spiky, m, t, max_iter=6)
    assert cal.labels == ("friction[A]", "friction[B]")
    assert cal.theta[0] == pytest.approx(0.74, abs=1e-3)
    assert cal.theta[1] == pytest.approx(0.3)
    assert cal.chi2 == pytest.approx(0.12, abs=1e-3)
    assert cal.converged
    # without the single-parameter step, only the finite-difference points are left to
    # fall back on (sand A's at 0.35 is lower), and without those too the fit does not
    # leave the start
    import labkit.validation.fit as fit

    monkeypatch.setattr(fit, "_coordinate_step", lambda *a, **k: (None, 0))
    fd_only = calibrate(half_spiky, m, t, max_iter=6)
    assert fd_only.theta[0] > 0.3 + 0.049
    monkeypatch.setattr(fit, "_best_fd_point", lambda *a, **k: None)
    stuck = calibrate(half_spiky, m, t, max_iter=6)
    assert stuck.theta[0] == pytest.approx(0.3) and not stuck.converged


def test_a_short_step_that_still_gains_does_not_end_the_fit(monkeypatch):
    # angle = 20 + 400 x + 400000 x^2 with x = mu - 0.3 (a steep, bending response), truth
    # x = 0.004 (28 deg). The forward difference over the 0.05 step reads
    # (400 x 0.05 + 400000 x 0.0025) / 0.05 = 20400 deg per unit from the start, so the
    # first step is 8 / 20400 = 0.0004 (0.0016 after the line search): shorter than
    # tol x step = 0.0025, yet it removed 370 units of chi-square and more are left
    def steep(configs, seeds):
        return np.array([[20 + 400 * (c["friction"] - 0.3) + 4e5 * (c["friction"] - 0.3)**2
                          for _ in seeds] for c in configs])
    t = MeasurementTable.from_frame(pd.DataFrame({"sand": ["A"] * 4, "repose_deg": [28.0] * 4}))
    m = ModelFile.from_dict({"seeds": [0], "calibrate": [
        {"name": "friction", "start": 0.3, "step": 0.05, "lower": 0.0, "upper": 2.0}]})
    cal = calibrate(steep, m, t, max_iter=12)
    assert cal.theta[0] == pytest.approx(0.304, abs=1e-4)        # measured 0.303985
    assert cal.chi2 < 2.0
    import labkit.validation.fit as fit

    # ending at the first short step, as before: 0.30157, chi2 653
    monkeypatch.setattr(fit, "SMALL_STEP_GAIN", math.inf)
    short = calibrate(steep, m, t, max_iter=12)
    assert short.theta[0] == pytest.approx(0.30157, abs=1e-4) and short.chi2 > 600


def _bump_predict(configs, seeds):
    # angle = 40 - 20 (mu - 0.55)^2 + 0.5 deg of seed scatter: the response turns over at
    # 0.55, so from 0.4 the differences to 0.5 and 0.6 (+0.4 deg) are lost in the scatter
    # and the step is widened to 0.8, whose secant (-0.8 deg over 0.4) points downhill
    out = []
    for c in configs:
        mu = c["friction"]
        row = []
        for s in seeds:
            rng = np.random.default_rng([int(s), int(round(mu * 1e6))])
            row.append(40 - 20 * (mu - 0.55) ** 2 + 0.5 * rng.standard_normal())
        out.append(row)
    return np.array(out)


def test_a_fit_whose_every_trial_fails_moves_to_a_better_point_it_already_ran():
    # measured 40 deg everywhere (the truth 0.55); start 0.4. Every Gauss-Newton and
    # coordinate trial goes below 0.4 and up in chi-square; before this fallback the fit
    # stopped at its start (chi2 16.3, "expects 16.3 less"). The finite-difference point
    # at 0.6 was run on the way and lies far lower
    t = MeasurementTable.from_frame(pd.DataFrame({"sand": list("AAABBB"),
                                                  "repose_deg": [40.0] * 6}))
    m = ModelFile.from_dict({"seeds": [1, 2], "calibrate": [
        {"name": "friction", "start": 0.4, "step": 0.1, "lower": 0.05, "upper": 1.5}]})
    cal = calibrate(_bump_predict, m, t, max_iter=6)
    assert cal.chi2_path[0] == pytest.approx(16.34, abs=0.01)
    assert cal.theta[0] == pytest.approx(0.6)
    assert cal.chi2 < 1.0
    assert any("moved to the finite-difference point friction=0.6" in w
               for w in cal.warnings)


def test_seed_se_is_each_rows_seed_sd_over_root_seeds():
    # row 0: 30, 31, 32 -> sd 1 (ddof 1), se 1 / sqrt 3; row 1: no scatter
    se = seed_se(np.array([[30.0, 31.0, 32.0], [25.0, 25.0, 25.0]]))
    assert se == pytest.approx([1 / math.sqrt(3), 0.0])
    # one seed: no spread to measure, zeros rather than NaN
    assert seed_se(np.array([[30.0], [31.0]])) == pytest.approx([0.0, 0.0])


def test_seed_pool_counts_each_distinct_row_once():
    from labkit.validation.fit import SeedPool

    pool = SeedPool()
    pool.add(np.array([[30.0, 31.0], [30.0, 31.0], [29.0, 32.0]]))
    # distinct rows (30, 31) and (29, 32): SS 0.5 + 4.5 = 5.0 on 1 + 1 dof
    assert (pool.ss, pool.dof) == (pytest.approx(5.0), 2)
    assert pool.sd == pytest.approx(math.sqrt(2.5))
    pool.add(np.array([[29.0, 32.0], [28.0, 28.0]]))     # one row seen, one new (SS 0)
    assert pool.sd == pytest.approx(math.sqrt(5.0 / 3))
    assert SeedPool().sd is None


def test_weights_pool_the_seed_scatter_of_every_run_the_fit_made():
    # a chaotic model: its two seeds scatter afresh (sd 1 deg) at every friction, so the
    # final point's own spread is one noisy draw; the rows' model se must be the scatter
    # pooled over every distinct row the predictor returned during the fit, over sqrt(2)
    from labkit.validation.fit import SeedPool

    made = []

    def chaotic(configs, seeds):
        out = []
        for c in configs:
            rng = np.random.default_rng(abs(hash(round(c["friction"], 12))) % 2**32)
            base = 20 + 10 * c["friction"] + 3 * c.get("drop_height_mm", 0) / 100
            out.append([base + rng.standard_normal() for _ in seeds])
        out = np.array(out)
        made.append(out)
        return out

    m = ModelFile.from_dict({**MODEL, "seeds": [0, 1]})
    cal = calibrate(chaotic, m, table(0.74))
    pool = SeedPool()
    for runs in made:
        pool.add(runs)
    assert pool.dof > 2                       # more than the final point's 6 rows / 3 configs
    assert cal.model_se == pytest.approx(np.full(6, pool.sd / math.sqrt(2)), rel=1e-9)
    final = SeedPool()
    final.add(cal.runs)
    assert final.dof == 3                     # drop heights 100/200/300: three configurations
