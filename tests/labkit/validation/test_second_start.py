"""A re-fit's second start (labkit/validation/workflow.py, ``second_start``) on an analytic
model whose angle stops following friction above about 1: the base model's fit, lacking
cohesion, pushes friction there, and a re-fit started from that point stalls far from the
truth, as the DEM drum's re-fits of cohesion did (randomized benchmark, seed 4 R15)."""

import math
import zlib

import numpy as np
import pandas as pd
import pytest

from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import ModelFile
from labkit.validation.synth import synthesize
from labkit.validation.workflow import add_effects, second_start, validate

COLUMNS = {"drop_height_mm": "drop_height_mm"}
MODEL = {"seeds": [1, 2], "setup": {"friction": 0.5}, "conditions": {"columns": COLUMNS},
         "calibrate": [{"name": "friction", "start": 0.4, "step": 0.05, "lower": 0.05,
                        "upper": 1.5}],
         "candidates": [{"name": "cohesion", "param": "cohesion", "probe": 0.2,
                         "lower": 0.0, "upper": 5.0}]}
CALLS = []


def flat_angle(cfg: dict, seed: int) -> float:
    """30 deg at friction 0.5, +8 tanh((mu - 0.5) / 0.25): flat above about 1, and falling
    beyond 1 (-4 (mu - 1)^2); cohesion adds 3 deg per unit per 100 mm of drop. The noise
    (sd 0.2) is drawn afresh at every parameter value, as a DEM run's trajectory changes
    with any parameter."""
    mu = cfg.get("friction", 0.5)
    g = cfg.get("cohesion", 0.0)
    d = cfg.get("drop_height_mm", 100.0)
    a = 30 + 8 * math.tanh((mu - 0.5) / 0.25) - 4 * max(0.0, mu - 1.0) ** 2 + 3 * g * d / 100
    key = f"{seed}|{d}|{mu:.6f}|{g:.6f}"
    return a + 0.2 * np.random.default_rng(zlib.crc32(key.encode())).standard_normal()


def flat_predict(configs, seeds):
    CALLS.extend(configs)
    return np.array([[flat_angle(c, s) for s in seeds] for c in configs])


def refit(cohesion: float, restart: bool):
    """The users' path of ``labkit validate --with cohesion``: the base model's fit and
    diagnosis, then the re-fit warm-started where they left every parameter."""
    design = pd.DataFrame([{"drop_height_mm": 25.0 * (1 + i)} for i in range(8)])
    truth = ModelFile.from_dict({"seeds": [1, 2], "setup": {"friction": 0.5,
                                                            "cohesion": cohesion},
                                 "conditions": {"columns": COLUMNS}})
    table = MeasurementTable.from_frame(synthesize(flat_predict, truth, design,
                                                   noise_deg=0.5, seed=3))
    model = ModelFile.from_dict(MODEL)
    base = validate(flat_predict, model, table)
    m2 = add_effects(model, ["cohesion"], base.diagnosis.strengths())
    starts = m2.start_values()
    warm = m2.with_start(base.calibration.warm_start_values())
    CALLS.clear()
    after = validate(flat_predict, warm, table, run_diagnosis=False,
                     restart=starts if restart else None)
    return base, after


def test_the_warm_refit_stalls_where_friction_stood_in_for_cohesion():
    # truth friction 0.5, cohesion 2.5: rows 30.2-32.2 deg higher by 1.9-15 deg. Friction
    # alone reaches 37.6 deg at most, so the base fit ends on the plateau (1.20). From
    # there the warm re-fit creeps (chi2 1770 -> 191 in its 6 steps, cohesion 0.90) and
    # says it stopped before converging
    base, after = refit(2.5, restart=False)
    assert base.calibration.params["friction"] > 1.0
    c = after.calibration
    assert not c.converged
    assert c.params["cohesion"] < 0.5 * 2.5
    assert any("no trial step lowered it" in w or "before converging" in w
               for w in c.warnings)


def test_a_second_start_from_the_model_files_values_reaches_the_truth():
    _, warm_only = refit(2.5, restart=False)
    n_warm = len(CALLS)
    _, after = refit(2.5, restart=True)
    c = after.calibration
    assert c.params["cohesion"] == pytest.approx(2.5, rel=0.1)
    assert c.params["friction"] == pytest.approx(0.5, abs=0.03)
    assert c.chi2 < 0.1 * warm_only.calibration.chi2
    note = c.warnings[-1]
    assert note.startswith("the fit from friction=1.1") and note.endswith(": kept")
    assert "second fit from friction=0.4" in note
    # both fits' runs are counted: the second start adds to the first, it does not hide it
    assert c.n_runs == len(CALLS) * 2 and len(CALLS) > n_warm


def test_no_second_start_when_the_fit_converges():
    # cohesion 1.5: the base fit stops at friction 0.67, below the plateau, and the warm
    # re-fit converges on its own: nothing more is run
    _, plain = refit(1.5, restart=False)
    n_plain = len(CALLS)
    _, after = refit(1.5, restart=True)
    assert plain.calibration.converged
    assert len(CALLS) == n_plain
    assert after.calibration.params == plain.calibration.params
    assert not any("second fit" in w for w in after.calibration.warnings)


def test_a_restart_equal_to_the_start_changes_nothing():
    base, after = refit(2.5, restart=False)
    model = add_effects(ModelFile.from_dict(MODEL), ["cohesion"], {"cohesion": 1.0})
    cal = after.calibration
    same = second_start(flat_predict, model, after.table, cal, model.start_values())
    assert same is cal


def test_a_second_fit_that_only_scatters_more_is_not_kept(monkeypatch):
    # the second fit's rows lie as far off, but its runs scatter ten times as much: its
    # chi-square is 100 times smaller, its -2 log-likelihood larger by n ln 100 - 0.99 chi2
    # (8 rows: 36.8 - 0.99 chi2, positive for the stalled fit's chi2 below 37)
    from dataclasses import replace

    import labkit.validation.workflow as wf

    _, after = refit(2.5, restart=False)
    cal = replace(after.calibration, chi2=20.0)
    noisy = replace(cal, chi2=cal.chi2 / 100.0, sigma_total=cal.sigma_total * 10.0)
    monkeypatch.setattr(wf, "calibrate", lambda *a, **k: noisy)
    model = add_effects(ModelFile.from_dict(MODEL), ["cohesion"], {"cohesion": 1.0})
    kept = second_start(flat_predict, model.with_start({"friction": 1.1}), after.table, cal,
                        model.start_values())
    assert kept.chi2 == 20.0
    assert kept.warnings[-1].endswith(": not kept")
    gap = 8 * math.log(100.0) - 0.99 * 20.0
    assert f"{gap:+.1f} against the first" in kept.warnings[-1]


def test_the_command_line_summary_says_which_fit_was_kept():
    import io

    from labkit.cli.validate import print_summary

    _, after = refit(2.5, restart=True)
    buf = io.StringIO()
    print_summary(after, [], {}, stream=buf)
    lines = [ln for ln in buf.getvalue().splitlines() if ln.startswith("  fit: ")]
    assert lines and lines[-1].endswith(": kept")
    assert "second fit from friction=0.4" in lines[-1]


def test_no_second_fit_when_the_first_is_already_within_the_noise(monkeypatch):
    # the stalled fit (8 rows, 2 parameters: 6 dof) given chi2 6.0 (= dof) is left alone;
    # at 6.1 the second fit runs. The gate's case: the CI's base-plate re-fit stopped after
    # its 5 steps at chi2 1.8 on 5 dof, and its second fit (as many runs again) ended at 1.6
    from dataclasses import replace

    import labkit.validation.workflow as wf

    _, after = refit(2.5, restart=False)
    cal = after.calibration
    assert not cal.converged and cal.dof == 6
    calls = []
    monkeypatch.setattr(wf, "calibrate", lambda *a, **k: calls.append(1) or cal)
    model = add_effects(ModelFile.from_dict(MODEL), ["cohesion"], {"cohesion": 1.0})
    warm = model.with_start({"friction": 1.1})
    within = second_start(flat_predict, warm, after.table, replace(cal, chi2=6.0),
                          model.start_values())
    assert calls == [] and within.chi2 == 6.0
    assert within.warnings[-1] == ("chi2 6.0 on 6 dof is already within the noise, so no "
                                   "second fit was run")
    second_start(flat_predict, warm, after.table, replace(cal, chi2=6.1), model.start_values())
    assert calls == [1]
