"""The report page: tables from the task data, published values beside ours, failures shown,
and a real headless browser that loads it with no console errors and every figure drawn."""

import re
import shutil

import pytest

from labkit.study import Study, build_report

from .browser import find_chromium, load_page

REF_GS = "sand,specific_gravity\nSile,2.63\nCrushed,2.84\n"
REF_PFC = "grading,friction,sand,repose_deg\nuniform,0.5,Sile,29.5\nuniform,0.9,Sile,31\n"


def _run_doc():
    sieve = {"samples": [{"grading": "uniform", "sample": "Sile uniform", "d10_mm": 0.47,
                          "d30_mm": 0.61, "d50_mm": 0.74, "d60_mm": 0.82, "cu": 1.74,
                          "cc": 0.97, "fines_percent": 0.2, "uscs_symbol": "SP",
                          "uscs_name": "Poorly graded sand", "mass_balance_percent": 0.07,
                          "warnings": [],
                          "curve": {"size_mm": [1.18, 0.85, 0.6, 0.425, 0.3],
                                    "percent_finer": [100, 68, 32, 0.9, 0.2]}}]}
    gs = {"sample": "Sile", "gs_20c": 2.6312, "trials": 3, "spread_percent": 0.4,
          "accepted": True, "warnings": []}
    shape = {"ranges": [{"sieve_range": "No.16-No.40", "n": 30, "roundness_mean": 0.47,
                         "roundness_ci95": 0.03, "sphericity_mean": 0.66,
                         "sphericity_ci95": 0.02, "regularity_mean": 0.565, "warnings": []}],
             "grains": {"No.16-No.40": [[0.4, 0.6], [0.5, 0.7]]}}
    cal = {"parameter": "friction",
           "gradings": [{"grading": "uniform", "lab_deg": 31.0, "value": 0.87,
                         "uncertainty": 0.05,
                         "curve": [{"value": 0.5, "mean_deg": 28.0, "spread_deg": 0.6},
                                   {"value": 0.9, "mean_deg": 31.4, "spread_deg": 0.5}]}]}
    val = {"rows": [{"sand": "Sile", "grading": "uniform", "measured_deg": 31.0,
                     "measured_sd_deg": 0.5, "predicted_deg": 30.2, "spread_deg": 0.6,
                     "residual_deg": -0.8, "flag": False}],
           "rmse_deg": 0.8, "mae_deg": 0.8, "bias_deg": -0.8}
    diag = {"verdict": "no effect needed", "candidates": [
        {"effect": "rolling_resistance", "strength": 0.01, "low": -0.02, "high": 0.04,
         "explained_fraction": 0.1, "score": -1.5, "identifiability": 0.8,
         "confusable_with": ["friction"]}], "notes": ["one angle cannot fix two frictions"]}
    t = []
    for step, target, status, data, err in [
        ("sieve", "Sile", "done", sieve, None),
        ("sieve", "Crushed", "failed", None,
         "sieve.csv: row 4, column 'retained_g': expected a number >= 0, got '-3'"),
        ("gs", "Sile", "cached", gs, None),
        ("gs", "Crushed", "done", dict(gs, sample="Crushed", gs_20c=2.8401), None),
        ("shape", "Sile", "done", shape, None),
        ("shape", "Crushed", "not given", None, None),
        ("calibrate", "Sile", "done", cal, None),
        ("calibrate", "Crushed", "skipped", None, "needs sieve, which failed"),
        ("validate", "study", "done", val, None),
        ("diagnose", "study", "done", diag, None),
    ]:
        t.append({"step": step, "target": target, "status": status, "data": data,
                  "error": err, "seconds": 1.0, "key": None})
    return {"tasks": t, "preset": "quick", "seconds": 12.0}


@pytest.fixture
def study(tmp_path):
    root = tmp_path / "study"
    (root / "ref").mkdir(parents=True)
    (root / "ref/specific_gravity.csv").write_text(REF_GS)
    (root / "ref/repose_pfc2d_clumps.csv").write_text(REF_PFC)
    return Study.from_dict({"study": {"name": "Report <test>", "reference": "ref"},
                            "sand": [{"name": "Sile"}, {"name": "Crushed"}]}, root=root)


def test_page_holds_the_tables_and_the_failures(study, tmp_path):
    page = build_report(_run_doc(), study, tmp_path / "out").read_text()
    # the name is escaped, the page self-contained (no http, no script)
    assert "Report &lt;test&gt;" in page
    assert "http://" not in page and "https://" not in page and "<script" not in page
    # the failure with its one-line reason, and the skipped task downstream of it
    assert "2 task(s) did not complete" in page
    assert "expected a number &gt;= 0, got &#x27;-3&#x27;" in page
    assert "needs sieve, which failed" in page
    # Table 3.4: ours 2.631 beside the thesis's 2.63, difference 2.6312 - 2.63 = 0.001
    assert re.search(r"<td>2\.631</td>.*?<td>2\.63</td><td>0\.001</td>", page)
    # Crushed: 2.8401 - 2.84 = 0.000
    assert re.search(r"<td>2\.840</td>.*?<td>2\.84</td><td>0\.000</td>", page)
    # gradation row and the USCS class
    assert "<td>1.74</td><td>0.97</td>" in page and "<td>SP</td>" in page
    # Table 4.2 heading with the sample's R and its CI
    assert "No.16-No.40 (thesis Table 4.2)" in page and "0.47 &plusmn; 0.03" in page
    # Table 7.2: our point with the PFC2D value beside it (0.5 -> 29.5)
    assert "28.0 &plusmn; 0.6 <span class=\"note\">(PFC2D 29.5)</span>" in page
    assert "(thesis Table 8.2)" in page
    assert "RMSE 0.80 deg" in page and "no effect needed" in page
    n_img = page.count("<img ")
    # figures: G_s bars, gradation, shape chart, friction curve, parity
    assert n_img == 5
    assert page.count('src="data:image/png;base64,') == n_img


def test_summary_opens_the_page_with_the_loop_and_unidentifiable_values(study, tmp_path):
    doc = _run_doc()
    by = {(t["step"], t["target"]): t for t in doc["tasks"]}
    cal = by[("calibrate", "Sile")]["data"]
    # a second grading whose friction the lab angle cannot pin: 0.65 +/- 0.4 on [0.3, 1.0]
    # has the 95 % interval 0.65 -/+ 0.784, wider than the whole range
    cal["gradings"][0]["bracket"] = [0.3, 1.0]
    cal["gradings"].append({"grading": "well", "lab_deg": 32.0, "value": 0.65,
                            "uncertainty": 0.4, "bracket": [0.3, 1.0], "curve": []})
    base = {"label": "base", "effects": [], "rmse_deg": 0.8, "bias_deg": -0.8, "chi2": 2.6,
            "dof": 0, "parameters": {"friction[Sile]": 0.87},
            "parameter_se": {"friction[Sile]": 0.05},
            "parameter_bounds": {"friction[Sile]": [0.3, 1.0]},
            "verdict": "effect: rolling_resistance ...", "runs": 4}
    after = {**base, "label": "+rolling_resistance", "effects": ["rolling_resistance"],
             "rmse_deg": 0.3, "bias_deg": 0.1,
             "parameters": {"friction[Sile]": 0.62, "effects.rolling_resistance.mu_r": 0.1},
             "parameter_se": {"friction[Sile]": 0.02, "effects.rolling_resistance.mu_r": 2.0},
             "parameter_bounds": {"friction[Sile]": [0.3, 1.0],
                                  "effects.rolling_resistance.mu_r": [0.0, 1.0]},
             "verdict": "no effect needed: fits within the noise", "runs": 9,
             "compared": {"message": "re-fitted with each: ...", "best": "rolling_resistance",
                          "tied": ["rolling_resistance", "cohesion"],
                          "alternatives": [
                              {"effect": "rolling_resistance", "delta_bic": 0.0, "chi2": 1.2,
                               "dof": 0, "rmse_deg": 0.3, "strength": "mu_r = 0.1"},
                              {"effect": "cohesion", "delta_bic": 1.4, "chi2": 2.6, "dof": 0,
                               "rmse_deg": 0.5, "strength": "gamma = 0.01"}]}}
    row = by[("validate", "study")]["data"]["rows"][0]
    loop = {"history": [base, after], "added": ["rolling_resistance"],
            "stopped": "the diagnosis names no effect to add (no effect needed)",
            "rows_before": [row], "final": after,
            "rows_after": [{**row, "predicted_deg": 30.9, "residual_deg": 0.1, "z": 0.2}]}
    doc["tasks"].append({"step": "effect", "target": "study", "status": "done", "data": loop,
                         "error": None, "seconds": 1.0, "key": None})
    page = build_report(doc, study, tmp_path / "out").read_text()
    # the conclusions come first, before the run status
    assert page.index('id="summary"') < page.index('id="status"')
    assert "Preset quick" in page  # the quick preset's angles are flagged as not quotable
    # 0.87 +/- 1.96 x 0.05 = [0.772, 0.968]; the well grading's interval spans [0.3, 1]
    assert "0.870 [0.772, 0.968]" in page
    assert "not identifiable in [0.3, 1]" in page
    # the row: lab 31.0, friction alone 30.2 (residual -0.8), after 30.9 (residual 0.1)
    assert ("<td>30.2</td><td>-0.8</td><td>rolling_resistance</td><td>30.9</td>"
            "<td>0.1</td><td>agrees within the uncertainty</td>") in page
    # RMSE 0.8 -> 0.3 and the strength whose interval covers [0, 1] is not a number
    assert "RMSE 0.30 deg" in page
    assert "effects.rolling_resistance.mu_r = not identifiable in [0, 1]" in page
    # the comparison the loop ran before the step: said in the summary, tabled in its section
    assert ("Before step +rolling_resistance, the candidates were re-fitted alone and "
            "compared: rolling_resistance fits best, not told apart from cohesion") in page
    assert "cohesion</td><td>1.4</td><td>2.6 / 0</td><td>0.50</td>" in page
    assert "Stopped: the diagnosis names no effect to add (no effect needed)." in page


def test_study_without_results_still_writes_a_page(study, tmp_path):
    doc = {"tasks": [{"step": "sieve", "target": "Sile", "status": "failed", "data": None,
                      "error": "boom", "seconds": 0.1, "key": None}]}
    page = build_report(doc, study, tmp_path / "out").read_text()
    assert "1 task(s) did not complete" in page and "<img" not in page


@pytest.mark.skipif(find_chromium() is None,
                    reason="chromium is not installed (Debian: apt-get install chromium)")
def test_page_in_a_headless_browser(study, tmp_path):
    out = tmp_path / "out"
    path = build_report(_run_doc(), study, out)
    seen = load_page(path, out / "report_screenshot.png")
    assert seen["console_errors"] == []
    assert seen["exceptions"] == []
    assert seen["title"] == "Report <test>"
    assert len(seen["images"]) == 5
    assert all(i["complete"] and i["natural_width"] > 0 for i in seen["images"]), seen["images"]
    shot = seen["screenshot"].read_bytes()
    assert shot[:8] == b"\x89PNG\r\n\x1a\n" and len(shot) > 10_000


def test_browser_client_sees_a_broken_figure_and_a_console_error(tmp_path):
    """The check above could pass on a client that sees nothing; show it sees failures."""
    if shutil.which("chromium") is None and find_chromium() is None:
        pytest.skip("chromium is not installed (Debian: apt-get install chromium)")
    page = tmp_path / "bad.html"
    page.write_text('<html><body><img src="missing.png"><script>console.error("x1")</script>'
                    "</body></html>")
    seen = load_page(page, tmp_path / "bad.png")
    assert "x1" in seen["console_errors"]
    assert any("missing.png" in e for e in seen["console_errors"])
    assert seen["images"][0]["natural_width"] == 0
