"""Calibration algorithm on responses with known roots; sweep tables against the thesis."""

import math

import numpy as np
import pandas as pd
import pytest

from labkit.simulate import (
    ReposeConfig,
    ReposeRun,
    calibrate,
    calibration_ridge,
    grid,
    summary_frame,
    thesis_table,
    write_sweep_outputs,
)


def test_calibrate_linear_response_exact():
    # theta = 25 + 12 mu; lab 34.5 deg -> mu = 9.5 / 12 = 0.791667
    c = calibrate(lambda mu: [25 + 12 * mu] * 3, 34.5, (0.3, 1.0), measurement_sd_deg=0.6)
    assert c.status == "converged"
    assert c.value == pytest.approx(9.5 / 12, abs=1e-9)
    assert c.sigma == pytest.approx(0.6 / 12)        # no seed spread: measurement only
    assert c.runs == 9                               # bracket ends + one secant step, 3 seeds


def test_calibrate_saturating_response_few_evals():
    # theta = 20 + 18 tanh(2 mu); lab 34 deg -> mu = atanh(14/18) / 2 = 0.5199
    root = math.atanh(14 / 18) / 2
    c = calibrate(lambda mu: [20 + 18 * math.tanh(2 * mu)], 34.0, (0.2, 1.2), tol_deg=0.05,
                  max_evals=8)
    assert abs(c.value - root) < 0.01
    assert len(c.evaluations) <= 8


def test_calibrate_noise_gives_uncertainty_from_seeds_and_measurement():
    rng = np.random.default_rng(0)
    sd = 1.5

    def noisy(mu):
        return list(25 + 12 * mu + rng.normal(0, sd, 5))

    c = calibrate(noisy, 34.5, (0.3, 1.0), measurement_sd_deg=0.5, max_evals=5)
    # sigma_theta = sqrt(s^2 / 5 + 0.5^2) with s ~ 1.5 -> about 0.83 deg; / 12 deg per unit
    assert 0.5 < c.sigma_theta_deg < 1.2
    assert c.sigma == pytest.approx(c.sigma_theta_deg / abs(c.slope_deg_per_unit))
    assert abs(c.value - 9.5 / 12) < 3 * c.sigma


def test_calibrate_not_bracketed_says_so():
    c = calibrate(lambda mu: [20 + 5 * mu], 40.0, (0.2, 1.0))
    assert c.status == "not_bracketed" and math.isnan(c.value)
    assert "not between" in c.statement and c.runs == 2


def test_ridge_sliding_rolling_trade_off():
    # theta = 20 + 15 mu + 60 mu_r: at mu_r = 0, 0.05, 0.1 the lab 32 deg needs
    # mu = 12/15 = 0.8, 9/15 = 0.6, 6/15 = 0.4
    r = calibration_ridge(lambda a, b: [20 + 15 * a + 60 * b] * 3, 32.0, "friction",
                          (0.1, 1.0), "effects.rolling_resistance.mu_r", [0.0, 0.05, 0.1])
    assert r.table["friction"].round(6).tolist() == [0.8, 0.6, 0.4]
    assert r.trade_off and "cannot fix two parameters" in r.statement
    flat = calibration_ridge(lambda a, b: [20 + 15 * a] * 3, 32.0, "friction", (0.1, 1.0),
                             "effects.rolling_resistance.mu_r", [0.0, 0.1])
    assert not flat.trade_off


def _run(cfg, seed, mean):
    return ReposeRun(config=cfg, seed=seed, key=f"{cfg.hash()}-{seed}", config_hash=cfg.hash(),
                     mean_deg=mean, left_deg=mean - 1, right_deg=mean + 1, mean_se_deg=0.3,
                     height_mm=20, base_width_mm=70, particles=190, particles_total=200,
                     disks=800, lost=0, left_in_funnel=0, taps=0, settled=True, jammed=False,
                     steps=1000, dt_s=1e-5, simulated_s=0.5, fill_s=0.03, pour_s=0.1,
                     settle_s=0.4, wall_s=1.0, steps_per_s=1000.0, ke_final_j=1e-9,
                     pe_released_j=1e-4, code_version="test")


def test_sweep_tables_put_pfc2d_beside_ours(tmp_path):
    cfgs = grid(sands=["Sile", "Silivri"], gradings=["uniform"], frictions=[0.5, 0.8])
    assert len(cfgs) == 4
    runs = []
    for k, c in enumerate(cfgs):
        runs += [_run(c, 0, 30.0 + k), _run(c, 1, 32.0 + k)]
    summ = summary_frame(runs)
    row = summ[(summ.sand == "Silivri") & (summ.friction == 0.8)].iloc[0]
    # ours = mean(33, 35) = 34; PFC2D Table 7.2 (Silivri, 0.8) = 31 -> difference 3
    assert row.mean_deg == 34.0 and row.pfc2d_deg == 31.0 and row.diff_deg == 3.0
    assert row.spread_deg == pytest.approx(math.sqrt(2.0))   # sd of (33, 35)
    assert row.lab_deg == 31.5                                # Table 5.1
    table = thesis_table(summ, "uniform")
    assert list(table["friction"]) == ["0.5", "0.8", "experimental"]
    assert table.loc[0, "Sile_pfc2d_deg"] == 29.5 and table.loc[0, "Sile_ours_deg"] == 31.0
    assert table.loc[2, "Sile_ours_deg"] == 31.0              # lab row: Sile uniform 31
    paths = write_sweep_outputs(runs, tmp_path)
    assert (tmp_path / "table_7_2_uniform.csv").exists()
    assert (tmp_path / "fig_7_9_uniform.png").stat().st_size > 1000
    assert len(pd.read_csv(paths["runs"])) == 8


def test_grid_over_effect_parameter_labels_it():
    base = ReposeConfig(sand="Meric")
    cfgs = grid(base, frictions=[0.6], params={"effects.rolling_resistance.mu_r": [0.0, 0.2]})
    runs = [_run(c, 0, 30.0 + 5 * k) for k, c in enumerate(cfgs)]
    summ = summary_frame(runs)
    assert summ["effects.rolling_resistance.mu_r"].tolist() == [0.0, 0.2]


def test_ridge_out_of_reach_second_value_is_a_trade_off():
    # theta = 20 + 15 mu + 200 mu_r: at mu_r = 0.1 the angle is >= 43 deg for every mu >= 0.1,
    # above the lab 32 deg, while mu_r = 0 calibrates mu = 0.8
    r = calibration_ridge(lambda a, b: [20 + 15 * a + 200 * b] * 3, 32.0, "friction",
                          (0.1, 1.0), "mu_r", [0.0, 0.1])
    assert r.table["status"].tolist() == ["converged", "not_bracketed"]
    assert r.trade_off and "above 32.0 deg" in r.statement
