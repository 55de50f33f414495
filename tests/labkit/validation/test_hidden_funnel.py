"""Issue 15's hidden-effect check on the funnel test (the lab's own test) in CI.

The same check as ``test_hidden_dem.py`` (synthesise a table from a truth, calibrate the
base model, diagnose), but the virtual test is ``hidden.FUNNEL_SETUP``: the standard
funnel preset's 500-grain pour, settled to rest. A funnel heap's angle scatters by
1.2-2.9 deg from seed to seed (2.0 pooled, ``FUNNEL_SETUP``), so the cases with a hidden
effect need about 27 seeds a row over the 8-row design to meet the RMSE criterion (hours
of runs; ``benchmarks/diagnose_hidden.py --test funnel``, ``benchmarks/README.md``).
What CI affords is the case without a hidden effect on the design's four disk rows
(``hidden.disk_rows``: base plate, grain size and humidity still vary independently;
disks are the cheaper shape) with two seeds a row: the truth's friction is 0.5, the
model starts at 0.4, so the diagnosis must re-calibrate friction and then find nothing
left beyond the noise ("no effect needed"). The base calibration takes as many
Gauss-Newton steps as ``labkit diagnose`` (``MAX_ITER``): with one step, on another
machine's realisation of the same seeds (2026-12-18), friction stopped short (RMSE 2.39
deg, chi-square 72 on 3 dof) and the verdict was "unexplained"; with up to six it reached
RMSE 0.58 deg and "no effect needed".

It fails when the calibration does not reach the truth's friction (from 0.4 to 0.5 the
disks' angle rises by 2.6-2.9 deg, measured on 8 seeds; left there, against the 2-seed
weights of about 1.1 deg a row, that is a chi-square near 20 on 4 rows, p < 0.01), when a
candidate's signature or the funnel's seed scatter makes the diagnosis name an effect that
is not there, or when a funnel run gives no angle.

Cost: 44 funnel runs of disks with one base step (the slowest at the low base friction of
the base_friction probe, where the pile spreads), 412 s on one core with the two workers
sharing it (2026-12-17, ``benchmarks/README.md``); with up to six steps, this file's two
tests 218 s with two workers on two idle cores (2026-12-18). The candidates start at the
probes the noise rule widens the standard model's to at two seeds
(``hidden.FUNNEL_PROBES_2SEEDS``):
the same verdict and figures, 52 new runs and 195 s against 226 s (2026-12-24, idle).
"""

import math

import pytest

from labkit.validation.engine import DemPredictor
from labkit.validation.hidden import (
    FUNNEL_PROBES_2SEEDS,
    FUNNEL_SETUP,
    STANDARD_MODEL,
    STANDARD_TRUTH,
    disk_rows,
    run_hidden,
    standard_cases,
    standard_model,
)
from labkit.validation.workflow import MAX_ITER

SEEDS = (1, 2)
NOISE = 0.5


@pytest.fixture(scope="module")
def dem_predict(tmp_path_factory):
    store = tmp_path_factory.mktemp("hidden_funnel") / "runs.sqlite"
    return DemPredictor(store=str(store), workers=2, progress=False)


def test_funnel_no_hidden_effect_needs_none(dem_predict):
    cases = {c.name: c for c in standard_cases(FUNNEL_SETUP, seeds=SEEDS, **STANDARD_TRUTH)}
    model = standard_model(FUNNEL_SETUP, seeds=SEEDS,
                           friction_start=STANDARD_MODEL["friction_start"],
                           probes=FUNNEL_PROBES_2SEEDS)
    res = run_hidden(dem_predict, model, disk_rows(), cases["no hidden effect"],
                     noise_deg=NOISE, noise_seed=11, base_iter=MAX_ITER)
    print(res.line())
    print(res.message)
    assert res.passed, res.line()
    # the funnel's own scatter was measured, not assumed: two seeds a row give a pooled sd
    assert res.model_sd_deg is not None and math.isfinite(res.model_sd_deg)
    assert dem_predict.runs_new > 0


def test_disk_rows_keep_the_factors_independent():
    d = disk_rows()
    assert len(d) == 4 and set(d["balls_per_clump"]) == {1}
    # plate x size is a full factorial on the disks, and humidity is balanced within each
    # plate and each size (so neither can stand in for it)
    assert len(d.groupby(["base_material", "sieve_range"])) == 4
    for col in ("base_material", "sieve_range"):
        assert (d.groupby(col)["humidity"].nunique() == 2).all()
