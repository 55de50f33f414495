"""The whole chain on a trimmed study generated here (one sand, few grains, quick DEM), the
CLI, resume from the cache, failure isolation, and the report in a headless browser.

Expected values come from how the data were constructed (samples/study/make_study.py): the
pycnometer trials average to thesis Table 3.4, the grain photos hold grains of known R and S
(truth CSVs), the pile photos have known flank angles (truth.csv).
"""

import importlib.util
import json
import tomllib
from pathlib import Path

import pandas as pd
import pytest

from labkit.cli import main
from labkit.simulate.config import mass_median_mm
from labkit.simulate.sample import density_from_gs
from labkit.study import load_study, run_study
from labkit.study.steps import default_steps

from .browser import find_chromium, load_page

ROOT = Path(__file__).resolve().parents[3]
SAMPLE = ROOT / "samples" / "study"


def _make_study():
    spec = importlib.util.spec_from_file_location("make_study", SAMPLE / "make_study.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def make_study():
    return _make_study()


def _trimmed(make_study, root, sands, grains=12, piles=True):
    # one pile photo per grading and one clump template keep the CI time down
    make_study.build(root, sands=sands, grains_main=grains, grains_other=0, piles=piles,
                     reference=SAMPLE / "reference", piles_per_grading=1, templates=1)
    return load_study(root)


def _tasks(out):
    doc = json.loads((out / "study_run.json").read_text())
    return {(t["step"], t["target"]): t for t in doc["tasks"]}


def test_lab_steps_on_two_sands_with_one_broken_sheet(make_study, tmp_path):
    """No DEM: sieve, G_s, shape, repose photos and clumps; Meric's pycnometer rows are
    broken, so its G_s fails and is reported while everything else completes."""
    study = _trimmed(make_study, tmp_path / "study", ("Sile", "Meric"), grains=6)
    pyc = tmp_path / "study/sheets/Meric_pycnometer.csv"
    text = pyc.read_text().replace("Meric,1,", "Meric,1,-", 1)  # negative dry soil mass
    pyc.write_text(text)
    out = tmp_path / "out"
    res = run_study(study, out, steps=default_steps()[:5], log=None)
    t = _tasks(out)
    assert t[("gs", "Meric")]["status"] == "failed"
    assert "dry_soil_g" in t[("gs", "Meric")]["error"]
    assert not res.complete
    for step in ("sieve", "shape", "repose", "clumps"):
        assert t[(step, "Meric")]["status"] == "done", (step, t[(step, "Meric")])
    # Sile: G_s of the constructed trials reproduces thesis Table 3.4 (2.63) to 2 decimals
    assert round(t[("gs", "Sile")]["data"]["gs_20c"], 2) == 2.63
    # the uniform sample: all between No.16 and No.40 -> Cu ~ 1.7 < 6: SP (ASTM D2487)
    uni = next(s for s in t[("sieve", "Sile")]["data"]["samples"] if s["grading"] == "uniform")
    assert uni["uscs_symbol"] == "SP" and uni["cu"] < 6
    # shape: the mean of the measured R and S against the truth of the drawn grains
    truth = pd.read_csv(tmp_path / "study/grains/Sile/truth_No.16-No.40.csv")
    rng = t[("shape", "Sile")]["data"]["ranges"][0]
    assert rng["n"] == len(truth) == 6
    assert abs(rng["roundness_mean"] - truth["roundness"].mean()) < 0.06
    assert abs(rng["sphericity_mean"] - truth["sphericity"].mean()) < 0.02
    assert rng["warnings"] == ["6 grains < 30 (thesis sec. 4.3)"]
    # repose photos: per grading, the mean of the photos' truth (left + right) / 2
    ptruth = pd.read_csv(tmp_path / "study/piles/Sile/truth.csv")
    for g in t[("repose", "Sile")]["data"]["gradings"]:
        q = ptruth[ptruth["grading"] == g["grading"]]
        assert abs(g["mean_deg"] - ((q["left_deg"] + q["right_deg"]) / 2).mean()) < 0.8
    assert t[("clumps", "Sile")]["data"]["balls"] == 4
    page = res.report.read_text()
    assert "gs / Meric</b> (failed)" in page and "dry_soil_g" in page
    # fixing the sheet: the rerun computes Meric's G_s only, everything else is reused
    pyc.write_text(text.replace("Meric,1,-", "Meric,1,", 1))
    lines = []
    res = run_study(study, out, steps=default_steps()[:5], log=lines.append)
    assert res.complete
    computed = [ln for ln in lines if "reused" not in ln]
    assert len(computed) == 1 and computed[0].startswith("[4/10] gs Meric: done in")
    assert round(_tasks(out)[("gs", "Meric")]["data"]["gs_20c"], 2) == 2.58


@pytest.mark.skipif(importlib.util.find_spec("labkit.simulate") is None,
                    reason="labkit.simulate (the DEM repose test) is not installed")
def test_whole_chain_cli_resume_and_browser(make_study, tmp_path):
    """One sand, both gradings, the quick preset: every step completes, the CLI rerun
    reuses everything, and the page loads in chromium with every figure drawn."""
    study_dir = tmp_path / "study"
    _trimmed(make_study, study_dir, ("Crushed",), grains=12)
    # the uniform grading only (half the DEM runs); the lab's "well" row is then left out
    toml = study_dir / "study.toml"
    toml.write_text(toml.read_text().replace(', well = "Crushed well"', ""))
    out = tmp_path / "out"
    code = main(["study", str(study_dir), "--preset", "quick", "--out", str(out)])
    t = _tasks(out)
    bad = {k: v["error"] for k, v in t.items() if v["status"] not in ("done", "cached")}
    assert not bad, bad
    # exit 1 only for a part that failed inside a task (here: a pour the DEM could not
    # finish), and then the page says which
    report = out / "report.html"
    assert code in (0, 1)
    assert (code == 1) == ("with these parts failed" in report.read_text())
    cal = t[("calibrate", "Crushed")]["data"]
    poured = [g for g in cal["gradings"] if g["curve"]]
    assert poured, cal
    for g in poured:
        assert g["lab_deg"] == 36.5  # thesis Table 5.1: Crushed uniform
        # the sweep: the calibration bounds and their midpoint (a pour the DEM could not
        # finish is left out of the curve and named in the note)
        values = [p["value"] for p in g["curve"]]
        assert set(values) <= {0.3, 0.65, 1.0}
        assert len(values) == 3 or "failed" in g["note"]
        assert all(0 < p["mean_deg"] < 60 for p in g["curve"])
    assert [g["grading"] for g in cal["gradings"]] == ["uniform"]
    val = t[("validate", "study")]["data"]
    rows = {(r["sand"], r["grading"]): r for r in val["rows"]}
    assert set(rows) == {("Crushed", "uniform")}
    assert val["notes"] == ["left out (no DEM pour or calibration): Crushed well"]
    # RMSE over the rows, by hand: sqrt(mean((measured - predicted)^2))
    res = [r["measured_deg"] - r["predicted_deg"] for r in rows.values()]
    assert val["rmse_deg"] == pytest.approx((sum(x * x for x in res) / len(res)) ** 0.5)
    diag = t[("diagnose", "study")]["data"]
    assert diag["verdict"]
    # the cohesion candidate is sized by the study's own grains (one sample here):
    # gamma(Bo) = Bo rho g r^2 / 1.5, r = D50 (sieve opening read as a radius), rho = G_s
    # rho_w; probe at Bo 3, upper bound at Bo 30 (labkit.study.model_steps)
    with open(out / "steps" / "diagnose" / "study" / "model.toml", "rb") as fh:
        mdl = tomllib.load(fh)
    smp = mdl["conditions"]["lookup"]["sample"]["Crushed uniform"]
    assert smp["size_convention"] == "radius"
    r = 1e-3 * mass_median_mm(smp["gradation"])
    g1 = density_from_gs(smp["specific_gravity"]) * 9.81 * r * r / 1.5
    coh = next(c for c in mdl["candidates"] if c["name"] == "cohesion")
    assert coh["probe"] == pytest.approx(3 * g1, rel=2e-3)
    assert coh["upper"] == pytest.approx(30 * g1, rel=2e-3)
    # the effect loop starts from the same base fit and stops for the reason it gives: an
    # effect is added only when the diagnosis names one (then the step after it is there)
    eff = t[("effect", "study")]["data"]
    assert eff["history"][0]["label"] == "base"
    assert eff["history"][0]["rmse_deg"] == pytest.approx(val["rmse_deg"])
    assert len(eff["history"]) == 1 + len(eff["added"])
    # or, where the diagnosis's ranking is no evidence (or its first candidate confusable),
    # when the re-fits compared before the step found one that earns its parameters
    compared = eff["history"][1].get("compared") if eff["added"] else None
    assert (diag["best"] is None and compared is None) == (eff["added"] == [])
    if eff["stopped"].startswith("the re-fits compared"):
        assert eff["stopped_comparison"]["alternatives"]     # shown in the report
    if compared:
        assert compared["best"] == eff["added"][0]
        assert {a["effect"] for a in compared["alternatives"]} >= set(eff["added"][:1])
    assert eff["stopped"]
    assert 'id="summary"' in report.read_text()
    # resume: a second run through the CLI computes nothing
    again = main(["study", str(study_dir), "--out", str(out), "--json"])
    assert again == code
    assert {v["status"] for v in _tasks(out).values()} == {"cached"}
    if find_chromium() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    seen = load_page(report, out / "report_screenshot.png")
    assert seen["console_errors"] == [] and seen["exceptions"] == []
    assert len(seen["images"]) >= 6
    assert all(i["complete"] and i["natural_width"] > 0 for i in seen["images"])
