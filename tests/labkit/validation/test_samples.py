"""The shipped validation samples load, agree with their design, and say nothing of the
truth (running them on the DEM is the benchmarks' job: ~100 pours each)."""

from pathlib import Path

import pandas as pd

from labkit.validation import read_measurements, read_model
from labkit.validation.fit import Parameterization

ROOT = Path(__file__).resolve().parents[3] / "samples"


def test_hidden_sample_is_consistent_and_keeps_its_secret():
    table = read_measurements(ROOT / "hidden" / "measurements.csv")
    model = read_model(ROOT / "hidden" / "model.toml")
    design = pd.read_csv(ROOT / "hidden" / "design.csv")
    # positive-number columns are read as floats: compare values, not dtypes
    pd.testing.assert_frame_equal(table.conditions().reset_index(drop=True),
                                  design.drop(columns="test_id").reset_index(drop=True),
                                  check_dtype=False)
    assert set(table.frame.columns) == set(design.columns) | {"repose_deg", "repose_sd_deg"}
    assert {c.name for c in model.candidates} >= {"rolling_resistance", "base_friction",
                                                   "cohesion"}
    assert not model.effects  # the base model has no effect switched on
    text = "".join(p.read_text() for p in (ROOT / "hidden").iterdir())
    assert "truth" not in text.lower()
    # every row turns into a configuration (lookups complete)
    assert len(Parameterization.build(model, table).configs(model_start(model))) == 8


def model_start(model):
    import numpy as np

    return np.array([p.start for p in model.calibrate], float)


def test_thesis_sample_matches_the_reference_angles():
    table = read_measurements(ROOT / "thesis" / "measurements.csv")
    ref = pd.read_csv(Path(__file__).resolve().parents[4] / "shared" / "reference" /
                      "repose_lab.csv") if (Path(__file__).resolve().parents[4] / "shared" /
                                            "reference" / "repose_lab.csv").is_file() else None
    # Table 5.1: Sile uniform 31.0, Silivri well 35.0 (and the defaults: sd 0.5 deg)
    f = table.frame.set_index("test_id")
    assert f.loc["Sile-uniform", "repose_deg"] == 31.0
    assert f.loc["Silivri-well", "repose_deg"] == 35.0
    assert (table.sigma == 0.5).all()
    if ref is not None:
        assert sorted(table.y) == sorted(ref["repose_deg"])
    model = read_model(ROOT / "thesis" / "model.toml")
    assert [p.name for p in model.calibrate] == ["friction"] and model.calibrate[0].per is None
