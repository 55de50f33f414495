"""The DEM predictor's bookkeeping, with labkit.simulate.runner.run_many replaced by a fake
(the real engine is exercised in test_dem_workflow.py)."""

from types import SimpleNamespace

import pytest

import labkit.simulate.runner as runner
from labkit.errors import ComputationError
from labkit.validation.engine import RETRY_SEED_STEP, DemPredictor


def fake_run_many(bad_seeds, no_angle_seeds=()):
    store = {}

    def run_many(configs, seeds, scheduler=None, store_=None, progress=True, workers=None,
                 **kw):
        out, failed = [], []
        for c in configs:
            for s in seeds:
                key = (c.friction, s)
                if s in bad_seeds:
                    failed.append(key)
                    continue
                cached = key in store
                store[key] = 20 + 10 * c.friction + 0.001 * s
                if s in no_angle_seeds:
                    out.append(SimpleNamespace(mean_deg=float("nan"), cached=cached,
                                               warnings=("no angle: left flank too short",)))
                    continue
                out.append(SimpleNamespace(mean_deg=store[key], cached=cached, warnings=()))
        if failed:
            raise ComputationError(f"{len(failed)} run(s) failed")
        return out

    return lambda configs, seeds, scheduler=None, store=None, progress=True, workers=None, \
        **kw: run_many(configs, seeds, scheduler, store, progress, workers)


def test_angles_shape_and_counts(monkeypatch):
    monkeypatch.setattr(runner, "run_many", fake_run_many(set()))
    p = DemPredictor(store="unused.sqlite", workers=1, progress=False)
    a = p([{"friction": 0.5}, {"friction": 0.7}], [1, 2])
    assert a.shape == (2, 2)
    assert a[1, 0] == pytest.approx(27.001)
    assert (p.runs_new, p.runs_cached) == (4, 0)
    p([{"friction": 0.5}], [1])
    assert p.runs_cached == 1


def test_failed_run_is_replaced_and_recorded(monkeypatch):
    monkeypatch.setattr(runner, "run_many", fake_run_many({2}))
    p = DemPredictor(store="unused.sqlite", workers=1, progress=False)
    a = p([{"friction": 0.5}], [1, 2])
    # seed 2 failed: replaced by seed 2 + RETRY_SEED_STEP
    assert a[0, 1] == pytest.approx(25 + 0.001 * (2 + RETRY_SEED_STEP))
    assert len(p.substitutions) == 1 and "seed 2 ->" in p.substitutions[0]


def test_run_without_an_angle_is_replaced_and_recorded(monkeypatch):
    # seed 1 finishes but its pile has no measurable flank: replaced by 1 + RETRY_SEED_STEP,
    # whose angle is 20 + 10 * 0.5 + 0.001 * (1 + RETRY_SEED_STEP)
    monkeypatch.setattr(runner, "run_many", fake_run_many(set(), no_angle_seeds={1}))
    p = DemPredictor(store=None, workers=1, progress=False)
    a = p([{"friction": 0.5}], [1, 2])
    assert a[0, 0] == pytest.approx(25 + 0.001 * (1 + RETRY_SEED_STEP))
    assert a[0, 1] == pytest.approx(25.002)
    assert len(p.substitutions) == 1 and "left flank too short" in p.substitutions[0]


def test_no_store_means_no_retry(monkeypatch):
    monkeypatch.setattr(runner, "run_many", fake_run_many({2}))
    with pytest.raises(ComputationError):
        DemPredictor(store=None, workers=1, progress=False)([{"friction": 0.5}], [2])


def test_integer_fields_are_cleaned(monkeypatch):
    seen = []

    def rm(configs, seeds, **kw):
        seen.extend(configs)
        return [SimpleNamespace(mean_deg=30.0, cached=False, warnings=())
                for _ in configs for _ in seeds]

    monkeypatch.setattr(runner, "run_many", rm)
    DemPredictor(progress=False)([{"balls_per_clump": 4.0,
                                   "effects.rolling_resistance.mu_r": 0}], [1])
    assert seen[0].balls_per_clump == 4
    assert seen[0].get("effects.rolling_resistance.mu_r") == 0.0


def test_identical_rows_are_simulated_once(monkeypatch):
    # rows 1 and 3 are the same configuration (e.g. rows that differ only in a humidity
    # column the model ignores): 2 distinct configurations x 2 seeds = 4 runs, not 6
    monkeypatch.setattr(runner, "run_many", fake_run_many(set()))
    p = DemPredictor(store="unused.sqlite", workers=1, progress=False)
    a = p([{"friction": 0.5}, {"friction": 0.7}, {"friction": 0.5}], [1, 2])
    assert (p.runs_new, p.runs_cached, p.rows_shared) == (4, 0, 1)
    assert a.shape == (3, 2)
    assert a[2].tolist() == a[0].tolist() == pytest.approx([25.001, 25.002])
    assert a[1, 0] == pytest.approx(27.001)
