"""The validation workflow on real (quick-preset, small) DEM runs, through the CLI.

This checks the wiring to labkit.simulate within the CI budget (about 20 short pours):
synth -> validate -> diagnose on the DEM, and that the run store is what makes a second
analysis of the same design free. The hidden-effect criteria of issue 8 need far more
DEM seeds than CI allows at the current seed-to-seed spread (see test_hidden_dem.py,
marked slow, and benchmarks/diagnose_hidden.py).
"""

import json

import pandas as pd
import pytest

from labkit.cli import main

MODEL = """seeds = [1]

[setup]
preset = "quick"
particle_count = 120

[conditions.columns]
sand = "sand"

[[calibrate]]
name = "friction"
start = 0.5
step = 0.1
lower = 0.05
upper = 1.5

[[candidates]]
name = "rolling_resistance"
param = "effects.rolling_resistance.mu_r"
off = 0.0
probe = 0.1
lower = 0.0
upper = 1.0
"""

# the truth is the model at its start values: with the same seeds every truth run is a
# run the model needs anyway (common random numbers), so synth costs nothing extra
TRUTH = """seeds = [1]

[setup]
preset = "quick"
particle_count = 120
friction = 0.5

[conditions.columns]
sand = "sand"
"""


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    d = tmp_path_factory.mktemp("dem_workflow")
    (d / "model.toml").write_text(MODEL)
    (d / "truth.toml").write_text(TRUTH)
    pd.DataFrame({"sand": ["Sile", "Silivri", "Meric"]}).to_csv(d / "design.csv", index=False)
    return d


def test_synth_validate_diagnose_on_the_dem(workdir, capsys):
    d = workdir
    store = str(d / "runs.sqlite")
    assert main(["synth", "measurements", "--truth", str(d / "truth.toml"), "--design",
                 str(d / "design.csv"), "--noise", "0", "--out", str(d / "meas.csv"),
                 "--store", store, "--workers", "2"]) == 0
    meas = pd.read_csv(d / "meas.csv")
    assert list(meas.columns) == ["sand", "repose_deg", "repose_sd_deg"]
    assert meas["repose_deg"].between(5, 60).all()
    capsys.readouterr()
    assert main(["validate", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--out", str(d / "out"), "--store", store, "--workers", "2",
                 "--max-iter", "1", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # 3 start runs = the truth's (reused), 3 friction-sensitivity runs, at most 3 x 3 step
    # tries, 3 rolling-resistance signature runs
    assert doc["runs_cached"] >= 3
    assert 6 <= doc["runs_new"] <= 15
    assert len(doc["diagnosis"]["ranking"]) == 1
    r = doc["diagnosis"]["ranking"][0]
    assert r["effect"] == "rolling_resistance" and r["identifiability"] >= 0
    for name in ("report.html", "parity.png", "residuals.png", "rmse_by_step.png",
                 "predictions.csv", "validation_diagnosis.csv", "history.json"):
        assert (d / "out" / name).stat().st_size > 0
    pred = pd.read_csv(d / "out" / "predictions.csv")
    # residual = measured - predicted, as written
    assert (pred["residual_deg"] - (pred["measured_deg"] - pred["predicted_deg"])).abs().max() \
        < 1e-9
    # the same analysis again: every run comes from the store
    capsys.readouterr()
    assert main(["diagnose", str(d / "meas.csv"), "--model", str(d / "model.toml"),
                 "--out", str(d / "out2"), "--store", store, "--workers", "2",
                 "--max-iter", "1", "--json"]) == 0
    doc2 = json.loads(capsys.readouterr().out)
    assert doc2["verdict"] in ("no effect needed", "effect", "unexplained")
    assert doc2["runs_new"] == 0 and doc2["runs_cached"] >= 9
