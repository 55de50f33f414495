"""The line search of a candidate's strength (labkit/validation/linesearch.py) on an
analytic drum whose bed slides down a slick wall: the base plate's friction barely matters
where it is probed (0.3) and acts steeply below 0.2, as the DEM drum's disk beds do."""

import math
import zlib

import numpy as np
import pandas as pd
import pytest

from labkit.validation import linesearch
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.synth import synthesize
from labkit.validation.workflow import validate

SLIDE_BELOW = 0.2       # base friction under which the bed slides
SLIDE_DEG = 100.0       # deg lost per unit of base friction below it


def slide_angle(cfg: dict, seed: int) -> float:
    mu = cfg.get("friction", 0.5)
    mu_b = cfg.get("base_friction", mu)          # off = friction: the grains' own
    gamma = cfg.get("cohesion", 0.0)
    drop = cfg.get("drop_height_mm", 100.0)
    a = (30 + 12 * (mu - 0.5) + 2 * (mu_b - mu) - SLIDE_DEG * max(0.0, SLIDE_BELOW - mu_b)
         + 3 * gamma * drop / 100 - cfg.get("extra_slide_deg", 0.0))
    key = f"{seed}|{cfg.get('base_material', '')}|{drop}"
    return a + 0.2 * np.random.default_rng(zlib.crc32(key.encode())).standard_normal()


CALLS = []


def slide_predict(configs, seeds):
    CALLS.extend(configs)
    return np.array([[slide_angle(c, s) for s in seeds] for c in configs])


COLUMNS = {"drop_height_mm": "drop_height_mm", "base_material": "base_material"}
MODEL = {"seeds": [1, 2], "setup": {"friction": 0.5}, "conditions": {"columns": COLUMNS},
         "calibrate": [{"name": "friction", "start": 0.4, "step": 0.05, "lower": 0.05,
                        "upper": 1.5}],
         "candidates": [
             {"name": "base_friction", "param": "base_friction", "off": "friction",
              "probe": 0.3, "per": "base_material", "lower": 0.0, "upper": 1.5},
             {"name": "cohesion", "param": "cohesion", "probe": 0.2, "lower": 0.0,
              "upper": 5.0}]}


def design():
    return pd.DataFrame([{"base_material": m, "drop_height_mm": 50.0 * (1 + i)}
                         for m in ("glass", "rubber", "steel") for i in range(4)])


def steel_truth(mu_b: float) -> ModelFile:
    lk = {"base_material": {"glass": {}, "rubber": {}, "steel": {"base_friction": mu_b}}}
    return ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.55},
                                "conditions": {"columns": COLUMNS, "lookup": lk}})


def run(truth, refine):
    meas = synthesize(slide_predict, truth, design(), noise_deg=0.5, seed=3)
    table = MeasurementTable.from_frame(meas)
    return validate(slide_predict, ModelFile.from_dict(MODEL), table, refine=refine)


def test_first_order_calls_a_sliding_plate_impossible():
    # steel at 0.05 lowers its rows by 100 x 0.15 + 2 x 0.5 = 16 deg; the probe's chord
    # (2 deg per unit of base friction) cannot reach that inside [0, 1.5] (the base
    # calibration lowered friction to absorb part of it, so the line asks for about -0.7)
    d = run(steel_truth(0.05), refine=False).diagnosis
    bf = d.result("base_friction")
    assert not bf.plausible and d.verdict != "effect"
    assert float(bf.strength[2]) < 0.0


def test_line_search_finds_the_plate_and_names_it():
    CALLS.clear()
    res = run(steel_truth(0.05), refine=True)
    d = res.diagnosis
    assert d.verdict in ("effect", "partly explained") and d.best == "base_friction"
    steel = float(d.result("base_friction").strength[2])
    assert steel == pytest.approx(0.05, abs=0.02)
    # the search runs only the rows of the levels it searches, at most REFINE_EVALS
    # batches of them in each of the two rounds
    searched = [c for c in CALLS if c.get("base_friction") not in (None, 0.3)]
    assert "steel" in {c["base_material"] for c in searched}
    assert len(searched) <= 2 * linesearch.REFINE_EVALS * len(design())
    assert "line search" in d.result("base_friction").note


def test_a_plate_searched_to_its_bound_stands_there():
    # the truth lies below what the model reaches at base friction 0 (the bed slides 20
    # deg at most): the search ends at the bound and the strength is held there
    lk = {"base_material": {"glass": {}, "rubber": {}, "steel": {"base_friction": 0.0,
                                                                  "extra_slide_deg": 4.0}}}
    truth = ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.55},
                                 "conditions": {"columns": COLUMNS, "lookup": lk}})
    d = run(truth, refine=True).diagnosis
    bf = d.result("base_friction")
    assert float(bf.strength[2]) == 0.0 and bf.plausible
    assert d.best == "base_friction"


def test_a_candidate_that_explains_little_is_not_searched():
    # no hidden effect: nothing beyond the first-order signatures is run
    truth = ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.55},
                                 "conditions": {"columns": COLUMNS}})
    meas = synthesize(slide_predict, truth, design(), noise_deg=0.5, seed=3)
    table = MeasurementTable.from_frame(meas)
    CALLS.clear()
    plain = validate(slide_predict, ModelFile.from_dict(MODEL), table, refine=False)
    n_plain = len(CALLS)
    CALLS.clear()
    again = validate(slide_predict, ModelFile.from_dict(MODEL), table, refine=True)
    assert len(CALLS) == n_plain
    assert max(c.explained for c in plain.diagnosis.ranking) < linesearch.REFINE_EXPLAINED
    assert again.diagnosis.verdict == plain.diagnosis.verdict
    assert all(math.isclose(a.strength[0], b.strength[0]) for a, b in
               zip(plain.diagnosis.ranking, again.diagnosis.ranking, strict=True))
    assert not any("line search" in c.note for c in again.diagnosis.ranking)


def test_a_flat_probe_explores_its_own_side_first():
    # nothing run so far moves the rows towards the target: the next point is the end of
    # the range on the probe's side of "off" (the candidate's declared direction)
    grid = np.linspace(0.0, 1.5, 801)
    t = np.full(3, -10.0)
    w = np.ones(3)
    points = [(0.3, np.zeros((3, 2)))]
    s = linesearch._next_point(points, np.full(3, 0.45), t, w, grid, 0.0, 1.5, -1.0)
    assert s == 0.0
    s = linesearch._next_point(points, np.full(3, 0.45), t, w, grid, 0.0, 1.5, +1.0)
    assert s == 1.5


def test_a_point_without_an_angle_is_retried_nearer_and_reported():
    # the model gives no angle at base friction 0 (say the pile spreads into a carpet):
    # the search retries halfway back and says which point it could not run
    from labkit.errors import ComputationError

    def no_angle_at_zero(configs, seeds):
        if any(c.get("base_friction", 1.0) < 0.02 for c in configs):
            raise ComputationError("no angle: too few profile points")
        return slide_predict(configs, seeds)

    meas = synthesize(slide_predict, steel_truth(0.05), design(), noise_deg=0.5, seed=3)
    res = validate(no_angle_at_zero, ModelFile.from_dict(MODEL),
                   MeasurementTable.from_frame(meas))
    bf = res.diagnosis.result("base_friction")
    assert "not run: rubber=0.2681, steel=0: no angle" in bf.note
    assert float(bf.strength[2]) >= 0.02
