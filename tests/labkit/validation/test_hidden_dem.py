"""Issue 8's hidden-effect checks on quick-preset DEM runs (marked slow: see below).

One 8-test design (labkit.validation.hidden.standard_design: shape, base plate, grain
size and humidity varied independently) serves every case. The base model's first
evaluation, its friction sensitivity and the candidates' signatures are taken at the
model's start values and kept in one run store for the module, so they are run once;
the truths use the model's seeds (common random numbers). For each hidden effect the
diagnosis must rank it first (or flag it confusable with the first), the re-calibrated
strength must be within 30 % of the truth and the RMSE after adding it at most 1.5 x the
noise; with no hidden effect it must say "no effect needed"; with an effect written and
registered only here (a humidity-gated liquid bridge, outside the candidates) it must say
"unexplained".

Why slow: at the quick preset a pile of 150 grains has a seed-to-seed spread of 3-6 deg
in the measured angle, and runs with different parameters do not stay correlated (the
pour is chaotic), so common random numbers do not cancel it. The criteria need the
model's per-row noise well below the effects (and the RMSE criterion below 0.75 deg),
i.e. many seeds per row: far beyond the ~5 min CI share. Run with
``pytest -m slow tests/labkit/validation/test_hidden_dem.py`` (hours on 2 cores with
SEEDS below) or ``python benchmarks/diagnose_hidden.py``.
"""

import math

import numpy as np
import pytest
from numba import njit

from labkit.validation.engine import DemPredictor
from labkit.validation.hidden import (
    HiddenCase,
    run_hidden,
    standard_cases,
    standard_design,
    standard_model,
    standard_truth,
)

pytestmark = pytest.mark.slow

SETUP = {"preset": "quick", "particle_count": 150}
SEEDS = tuple(range(1, 17))
NOISE = 0.5


@pytest.fixture(scope="module")
def dem_predict(tmp_path_factory):
    store = tmp_path_factory.mktemp("hidden_dem") / "runs.sqlite"
    return DemPredictor(store=str(store), workers=2, progress=False)


CASES = {c.name: c for c in standard_cases(SETUP, seeds=SEEDS, rolling=0.2, base_glass=0.1,
                                           cohesion=3e-3)}


@pytest.mark.parametrize("name", list(CASES))
def test_hidden_effect_is_diagnosed(dem_predict, name):
    model = standard_model(SETUP, seeds=SEEDS, probes={"cohesion": 1e-3})
    res = run_hidden(dem_predict, model, standard_design(), CASES[name], noise_deg=NOISE,
                     noise_seed=11, base_iter=1, after_iter=3)
    print(res.line())
    assert res.passed, res.line()


# --- an effect outside the registry's candidates, registered only in this test ----------
@njit(cache=False)
def _bridge_contact(p, h, k, hb, ov, nx, ny, vn, vt, wi, wj, ri, rj, reff, meff,
                    m_i, I_i, m_j, I_j, kn, fn, fs, mu, dt, is_wall):
    if is_wall == 1:
        return 0.0, 0.0, 0.0, 0.0
    return -p[0], 0.0, 0.0, 0.0


def _register_bridge():
    import dem
    from dem.effects import Effect

    if "test_liquid_bridge" in dem.available_effects():
        return

    @dem.register_effect
    class LiquidBridge(Effect):
        name = "test_liquid_bridge"
        doc = "constant grain-grain pull-off pull_off (N) while in contact (test only)"
        kind = "contact"
        kernel = _bridge_contact
        defaults = {"pull_off": None}

        def pack(self, sim):
            return np.array([float(self.params["pull_off"])])


def test_effect_outside_the_candidates_is_unexplained(dem_predict):
    _register_bridge()
    truth = standard_truth(SETUP, seeds=SEEDS, lookup={"humidity": {
        "humid": {"effects.test_liquid_bridge.pull_off": 4e-6}, "dry": {}}})
    case = HiddenCase("user liquid bridge", truth, "unexplained")
    in_process = DemPredictor(store=dem_predict.store, workers=1, progress=False)
    res = run_hidden(dem_predict, standard_model(SETUP, seeds=SEEDS), standard_design(),
                     case, noise_deg=NOISE, noise_seed=11, truth_predict=in_process)
    print(res.line())
    assert res.passed, res.line()
    assert res.follows == "humidity"
    assert math.isfinite(res.rmse_before)
