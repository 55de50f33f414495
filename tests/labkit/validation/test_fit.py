import math

import numpy as np
import pandas as pd
import pytest

from labkit.validation.fit import Parameterization, calibrate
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
