"""The diagnosis's linear algebra on exactly known signatures (no DEM)."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from labkit.validation.diagnose import (
    CONFUSABLE_COS,
    Signature,
    covariate_association,
    diagnose,
)

N = 8
X = np.arange(1.0, N + 1)          # a condition, e.g. drop height in some unit
ONE = np.ones(N)                   # a calibrated parameter that shifts every row alike


def sig(name, col, off=0.0, lower=-math.inf, upper=math.inf, se=None):
    col = np.asarray(col, float).reshape(N, -1)
    return Signature(name, f"p.{name}", off, off + 1.0, (None,) if col.shape[1] == 1 else
                     tuple(range(col.shape[1])), col,
                     np.zeros_like(col) if se is None else se, (), lower, upper)


def test_strength_identifiability_and_fraction_are_exact():
    # residual = 2 * (x - mean x): what a calibrated offset leaves of 2x
    r = 2.0 * (X - X.mean())
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("tilt", X), sig("shift", ONE)])
    top = d.ranking[0]
    assert top.name == "tilt"
    assert top.strength[0] == pytest.approx(2.0, abs=1e-12)
    # ||P x||^2 = sum (x - 4.5)^2 = 42; ||x||^2 = 204
    assert top.identifiability == pytest.approx(math.sqrt(42 / 204), rel=1e-12)
    assert top.explained == pytest.approx(1.0, abs=1e-12)
    # chi2_0 = sum (r/0.5)^2 = 16 * 42 = 672; after 0; one parameter: 0 - 672 + ln 8
    assert top.delta_bic == pytest.approx(-672 + math.log(8), rel=1e-12)
    shift = d.result("shift")
    assert shift.identifiability == pytest.approx(0.0, abs=1e-12)
    assert "invisible" in shift.note
    assert d.verdict == "effect" and d.best == "tilt"


def test_offset_of_candidate_is_added_to_strength():
    r = 0.3 * (X - X.mean())
    d = diagnose(r, np.ones(N), ONE[:, None], [sig("base", X, off=0.5)])
    assert d.ranking[0].strength[0] == pytest.approx(0.5 + 0.3, abs=1e-12)


def test_interval_scales_with_noise():
    # A = P x / sigma; var(beta) = 1 / ||A||^2 = sigma^2 / 42 when chi2 after <= dof
    r = 1.0 * (X - X.mean())
    s = 0.5
    d = diagnose(r, np.full(N, s), ONE[:, None], [sig("tilt", X)])
    se = d.ranking[0].beta_se[0]
    assert se == pytest.approx(s / math.sqrt(42), rel=1e-12)


def test_nearly_parallel_candidates_are_confusable():
    r = 1.5 * (X - X.mean())
    other = X + 0.05 * np.sin(7 * X)
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("a", X), sig("b", other)])
    assert d.confusions, "two almost parallel signatures must be flagged"
    c = d.confusions[0]
    assert {c.a, c.b} == {"a", "b"} and c.cosine >= CONFUSABLE_COS
    assert d.verdict == "effect"
    assert "b" in d.confusable_with(d.best) or "a" in d.confusable_with(d.best)


def test_orthogonal_candidates_are_not_confusable():
    quad = (X - X.mean()) ** 2
    r = 1.0 * (X - X.mean())
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("lin", X), sig("quad", quad)])
    assert not d.confusions
    assert d.best == "lin"


def test_noise_only_residual_needs_no_effect():
    rng = np.random.default_rng(1)
    r = rng.normal(0, 0.5, N)
    r -= r.mean()                               # what calibrating an offset leaves
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)])
    assert d.p_value > 0.01
    assert d.verdict == "no effect needed" and d.best is None


def test_no_effect_needed_says_when_the_fit_is_only_narrowly_within_the_noise():
    # residuals of +-s on 8 rows, sigma 0.5, one calibrated offset (7 dof): chi2 = 8 s^2 /
    # 0.25. s = 0.53 gives chi2 8.99 (p = 0.25); s = 0.77 gives chi2 18.97, p = 0.0083 is
    # below the verdict's 1 %, so s = 0.72: chi2 16.59, p = 0.020 (scipy), between 1 and 5 %
    alt = np.array([1, -1] * (N // 2), float)
    for s, narrow in ((0.53, False), (0.72, True)):
        r = s * alt
        d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)])
        chi2 = float(np.sum((r / 0.5) ** 2))
        assert d.p_value == pytest.approx(stats.chi2.sf(chi2, N - 1))
        assert d.verdict == "no effect needed"
        assert ("narrowly (p < 0.05)" in d.message) == narrow, d.message


def test_residual_no_candidate_explains_is_unexplained_and_names_the_condition():
    h = np.array([100, 100, 200, 200, 300, 300, 200, 200], float)
    r = 0.02 * (h - h.mean())                    # follows h, +-2 deg
    lab = np.array(list("abababab"))             # both labels have mean h = 200
    cov = pd.DataFrame({"drop_height_mm": h, "base_material": lab})
    # a candidate acting by base material only: orthogonal to h
    cand = (lab == "a").astype(float)
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("base", cand)], cov)
    assert d.verdict == "unexplained"
    assert d.follows["covariate"] == "drop_height_mm"
    assert d.follows["signed"] == pytest.approx(1.0, abs=1e-9)


def test_signature_noise_is_counted_in_what_is_left():
    # residual = 0.5 x (tilt, 42 in chi2 after the offset) + a bend orthogonal to 1 and x
    # (20 in chi2): the tilt explains 42 / 62 = 68 % (>= EXPLAINED_PART 0.5, < 0.75), and
    # what it leaves (chi2 20 on 8 - 1 - 1 = 6 dof, p = 0.003) is above the noise, so it is
    # "partly explained": the tilt is the effect to add, and something else remains ...
    xc = X - X.mean()
    bend = xc**2 - (xc**2).mean()
    bend -= (bend @ xc) / (xc @ xc) * xc
    bend *= math.sqrt(20) * 0.5 / np.linalg.norm(bend)
    r = 0.5 * xc + bend
    sigma = np.full(N, 0.5)
    d = diagnose(r, sigma, ONE[:, None], [sig("tilt", X)])
    top = d.ranking[0]
    assert top.explained == pytest.approx(42 / 62, rel=1e-9)
    assert top.p_after == pytest.approx(stats.chi2.sf(20, 6), rel=1e-9)
    assert d.verdict == "partly explained" and d.best == "tilt"
    assert "something else remains (p = 0.0028 after it)" in d.message
    # ... unless the tilt's signature was measured with a standard error of 1 deg per unit:
    # its fitted contribution 0.5 x then carries 0.5 deg of seed noise, the rows' variance
    # is 0.25 + 0.25 and what is left is chi2 20 x 0.25 / 0.5 = 10 (p = 0.12)
    d = diagnose(r, sigma, ONE[:, None], [sig("tilt", X, se=np.ones((N, 1)))])
    top = d.ranking[0]
    assert top.strength[0] == pytest.approx(0.5, rel=1e-9)
    assert top.p_after == pytest.approx(stats.chi2.sf(10, 6), rel=1e-9)
    assert d.verdict == "effect" and d.best == "tilt"


def test_effect_that_leaves_something_says_what_the_rest_follows():
    # residual = 1.0 x tilt (chi2 4 x 42 = 168 after the offset) + the bend of the test above
    # (chi2 20), the bend carried by a recorded column: the tilt explains 168 / 188 = 89 %
    # (>= EXPLAINED_ENOUGH), so it is the effect; what it leaves (p = 0.003) follows "bend"
    xc = X - X.mean()
    bend = xc**2 - (xc**2).mean()
    bend -= (bend @ xc) / (xc @ xc) * xc
    bend *= math.sqrt(20) * 0.5 / np.linalg.norm(bend)
    cov = pd.DataFrame({"bend": bend, "noise_col": [1.0, 3, 2, 5, 4, 3, 1, 2]})
    d = diagnose(xc + bend, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)], cov)
    assert d.ranking[0].explained == pytest.approx(168 / 188, rel=1e-9)
    assert d.verdict == "effect" and d.best == "tilt"
    assert "something else remains (p = 0.0028 after it), following bend (pearson +1.00" \
        in d.message


def test_an_effect_within_the_noise_still_shows_what_it_leaves_along_the_columns():
    # the tilt (chi2 168) plus a bend worth chi2 8: what the tilt leaves (chi2 8 on 6 dof,
    # p = 0.24) is within the noise, so the verdict is "effect"; the bend is a recorded
    # column, so the residual left follows it exactly (pearson +1), p far below 0.05 / 2
    # (two columns tested): it may stand in for something along it
    xc = X - X.mean()
    bend = xc**2 - (xc**2).mean()
    bend -= (bend @ xc) / (xc @ xc) * xc
    bend *= math.sqrt(8) * 0.5 / np.linalg.norm(bend)
    noise_col = [2.0, 1, 4, 3, 2, 4, 1, 3]          # pearson -0.29 with the bend, p = 0.48
    cov = pd.DataFrame({"bend": bend, "noise_col": noise_col})
    d = diagnose(xc + bend, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)], cov)
    assert d.ranking[0].p_after == pytest.approx(stats.chi2.sf(8, 6), rel=1e-9)
    assert d.verdict == "effect" and d.best == "tilt"
    assert d.follows["covariate"] == "bend"
    assert "what it leaves still follows bend (pearson +1.00, p = " in d.message
    assert "over the 2 columns tested): it may stand in for something that acts along " \
        "bend" in d.message
    # without that column the test is still shown, and names nothing
    d = diagnose(xc + bend, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)],
                 cov[["noise_col"]])
    a = covariate_association(bend / 0.5 * 0.5, cov[["noise_col"]])[0]
    assert d.verdict == "effect" and d.follows is None
    assert (f"what it leaves follows no recorded column (strongest: noise_col, pearson "
            f"{a['signed']:+.2f}, p = {a['p_value']:.2g}, {a['p_value']:.2g} over the 1 "
            "columns tested)") in d.message


def test_implausible_strength_is_not_named():
    r = 5.0 * (X - X.mean())                     # needs strength 5 from a [0, 1] effect
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("tilt", X, lower=0.0, upper=1.0)])
    assert not d.ranking[0].plausible
    assert d.verdict == "unexplained"


def test_per_label_candidate_fits_one_strength_per_label():
    lab = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    s = np.zeros((N, 2))
    s[lab == 0, 0] = X[lab == 0]
    s[lab == 1, 1] = X[lab == 1]
    beta = np.array([0.4, -0.2])
    r = s @ beta
    r = r - r.mean()                              # the offset the calibration took
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [sig("base", s)])
    assert d.ranking[0].strength == pytest.approx(beta, abs=1e-9)


def test_covariate_association_anova_and_constant_columns():
    r = np.array([1.0, 1.0, -1.0, -1.0])
    out = covariate_association(r, pd.DataFrame({"m": ["x", "x", "y", "y"],
                                                 "c": [5, 5, 5, 5]}))
    assert [o["covariate"] for o in out] == ["m"]
    assert out[0]["strength"] == pytest.approx(1.0)


def test_covariate_association_without_a_covariance_is_pearson_and_anova():
    # the F tests of a line / one mean per level against a constant are the t test of
    # Pearson's r and the one-way ANOVA when the rows are independent with equal variance
    rng = np.random.default_rng(3)
    r = rng.normal(size=N)
    h = rng.normal(size=N)
    lab = np.array(list("aabbbccc"))
    out = {o["covariate"]: o for o in covariate_association(
        r, pd.DataFrame({"h": h, "m": lab}))}
    assert out["h"]["p_value"] == pytest.approx(stats.pearsonr(h, r)[1], rel=1e-9)
    assert out["m"]["p_value"] == pytest.approx(
        stats.f_oneway(*(r[lab == g] for g in "abc"))[1], rel=1e-9)


def test_a_covariance_only_semi_definite_still_gives_a_test():
    # three configurations of two rows each whose measurement sd is 0: each pair shares
    # all its error (0.5 * 0.5 everywhere in its block), a singular covariance of rank 3.
    # The test runs on the 3 independent draws, so a column with one level per
    # configuration has 3 - 3 = 0 dof left: untestable, p = 1 (the ordinary ANOVA, on 6
    # rows, would fit them exactly and read p = 0)
    cov = np.kron(np.eye(3), np.full((2, 2), 0.25))
    r = np.array([1.0, 1.0, -1.0, -1.0, 0.5, 0.5])
    cols = pd.DataFrame({"config": list("aabbcc"), "h": [1.0, 1, 2, 2, 3, 3]})
    out = {d["covariate"]: d for d in covariate_association(r, cols, cov)}
    assert out["config"]["p_value"] == 1.0
    assert covariate_association(r, cols[["config"]])[0]["p_value"] == 0.0
    # a line in h (2 parameters) keeps 1 dof: the three draws' means 1, -1, 0.5 against
    # h 1, 2, 3: slope -0.25, residuals 0.5833, -1.1667, 0.5833 (RSS 2.0417), against
    # RSS 2.1667 about their mean 0.1667 (F does not depend on the common variance):
    # F = (2.1667 - 2.0417) / (2.0417 / 1) = 0.0612
    assert out["h"]["p_value"] == pytest.approx(float(stats.f.sf(0.125 / 2.0417, 1, 1)),
                                                rel=1e-3)


def test_rows_sharing_a_configuration_share_the_models_seed_error():
    # two configurations of 4 rows each (the column "d50" sets them); measurement sd
    # s = 0.5, the model's seed-mean error m = 0.8 deg shared by the rows of a
    # configuration. Group means differ by d = 1.0 with within-group SS 2 * 0.125 = 0.25.
    # Generalised least squares with C = s^2 I + m^2 Z Z^T: group means are the plain
    # means (Z is in the design's column space), the contrast's variance 2 (s^2/4 + m^2)
    # = 1.405, so F = (1.0^2 / 1.405) / (0.25 / 0.25 / 6) = 4.270 on (1, 6), p = 0.084;
    # the ordinary ANOVA reads F = (8 * 0.5^2) / (0.25 / 6) = 48.0, p = 0.00045
    s, m = 0.5, 0.8
    r = np.array([0.5, 0.5, 0.75, 0.25, -0.5, -0.5, -0.25, -0.75])
    g = np.repeat([0, 1], 4)
    cov = s**2 * np.eye(N) + m**2 * (g[:, None] == g[None, :])
    cols = pd.DataFrame({"d50": np.where(g == 0, "fine", "coarse")})
    f_gls = (1.0**2 / (2 * (s**2 / 4 + m**2))) / (0.25 / s**2 / 6)
    assert f_gls == pytest.approx(4.270, abs=1e-3)
    gls = covariate_association(r, cols, cov)[0]
    assert gls["p_value"] == pytest.approx(stats.f.sf(f_gls, 1, 6), rel=1e-9)
    assert gls["p_value"] == pytest.approx(0.084, abs=1e-3)
    plain = covariate_association(r, cols)[0]
    assert plain["p_value"] == pytest.approx(stats.f.sf(48.0, 1, 6), rel=1e-9)
    assert plain["p_value"] < 0.001
    assert gls["strength"] == plain["strength"]


def test_a_per_level_candidate_that_only_fits_noise_is_not_named():
    # residual: noise of sd 2 deg against a stated 0.5 (rng seed 4); a candidate with one
    # strength per pair of rows fits 66 % of it with delta-BIC -63.8 (strong, and >= the
    # 50 % of "partly explained"), yet each pair's partner predicts the held-out row worse
    # than the calibrated offset alone: cross-validated explained -0.03 <= 0 (every row's
    # leverage is 0.5 here, so generalised and leave-one-out cross-validation agree)
    lab = np.repeat(np.arange(4), 2)
    m = np.zeros((N, 4))
    m[np.arange(N), lab] = 1.0
    pairs = Signature("pairs", "p.pairs", 0.0, 1.0, tuple(range(4)), m, np.zeros_like(m),
                      (), -math.inf, math.inf)
    r = np.random.default_rng(4).normal(0, 2.0, N)
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [pairs])
    top = d.ranking[0]
    assert top.delta_bic < -6 and top.explained > 0.5
    assert top.cv_explained == pytest.approx(-0.03, abs=0.005)
    assert d.verdict == "unexplained" and d.best is None
    assert "it fits only the rows it was fitted on" in d.message


def test_cross_validated_fraction_of_an_exact_tilt():
    from labkit.validation.diagnose import cross_validated_explained

    # residual exactly along the tilt: a fit on any 7 rows predicts the 8th exactly, so
    # the held-out error falls to 0 (fraction 1); against the offset alone it is not 0
    xc = X - X.mean()
    assert cross_validated_explained(xc, ONE[:, None], X[:, None]) == pytest.approx(1.0)


def test_an_effect_whose_interval_holds_its_off_value_is_not_named():
    # tilt worth chi2 10 plus a bend worth chi2 12 (6 dof after the offset and the tilt):
    # delta-BIC = -10 + ln 8 = -7.9 (strong) and what is left is consistent (p = 0.06), but
    # the Birge ratio 12 / 6 = 2 widens the tilt's se by sqrt 2: beta / se = sqrt(10 / 2)
    # = 2.24 < t(0.975, 6) = 2.45, so its 95 % interval holds 0, the value without it
    xc = X - X.mean()
    bend = xc**2 - (xc**2).mean()
    bend -= (bend @ xc) / (xc @ xc) * xc
    bend *= math.sqrt(12) * 0.5 / np.linalg.norm(bend)
    tilt = xc * math.sqrt(10) * 0.5 / np.linalg.norm(xc)
    d = diagnose(tilt + bend, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)])
    top = d.ranking[0]
    assert top.delta_bic == pytest.approx(-10 + math.log(8), rel=1e-9)
    assert top.p_after == pytest.approx(stats.chi2.sf(12, 6), rel=1e-9)
    assert top.strength_lo[0] < 0 < top.strength_hi[0] and not top.significant
    assert d.verdict == "unexplained" and d.best is None
    assert "its interval holds the value without the effect" in d.message


def _two_plates(wave):
    # two plates (rows 1-4, 5-8); the calibrated parameter is nearly a common shift, so the
    # plates' sum is almost absorbed and each plate's own interval is wide, while their
    # difference is sharp. Residual: plate a +1, plate b -1 deg, plus ``wave`` deg (RMS
    # over the rows x sqrt 8 = 0.9 wave) of a pattern no column follows
    a = (X <= 4).astype(float)
    u = ONE + 0.05 * (X - X.mean())
    m = np.column_stack([a, 1 - a])
    plates = Signature("plates", "p.plates", 0.0, 1.0, ("a", "b"), m, np.zeros_like(m),
                       (), -math.inf, math.inf)
    w = np.cos(np.pi * X / 2.0 + 0.3)
    q, _ = np.linalg.qr(np.column_stack([u, m]))
    w -= q @ (q.T @ w)
    w *= 0.9 / np.linalg.norm(w)
    return diagnose(2 * a - 1 + wave * w, np.full(N, 0.5), u[:, None], [plates])


def test_levels_that_differ_jointly_are_named_though_each_interval_holds_off():
    # wave 1: in noise units the candidate leaves chi2 (0.9 / 0.5)^2 = 3.24 on 8 - 1 - 2 =
    # 5 dof (Birge ratio 1) of 34.92 the calibration left, so the Wald statistic is the
    # explained 34.92 - 3.24 = 31.68 and F = 31.68 / 2 on (2, 5) dof: p = 0.0069. Each
    # plate alone: 1 +/- 2.57 x 2.857 and -1 +/- 2.57 x 3.487, both holding 0
    d = _two_plates(1.0)
    top = d.ranking[0]
    assert np.all(top.strength_lo < 0) and np.all(top.strength_hi > 0)
    assert top.strength == pytest.approx([1.0, -1.0], abs=1e-9)
    assert top.significant
    assert d.verdict == "effect" and d.best == "plates"
    assert stats.f.sf(31.68 / 2, 2, 5) == pytest.approx(0.0069, abs=5e-5)


def test_levels_that_do_not_differ_jointly_are_not_named():
    # wave 3: the candidate leaves 9 x 3.24 = 29.16 on 5 dof (Birge ratio 5.83); the Wald
    # statistic is (60.84 - 29.16) / 5.832 = 5.43, F = 2.72 on (2, 5) dof: p = 0.16
    d = _two_plates(3.0)
    assert not d.ranking[0].significant
    assert d.verdict == "unexplained" and d.best is None
    assert "its levels together do not differ from the value without the effect " \
        "(F test p = 0.16)" in d.message


def test_a_row_alone_at_its_level_does_not_sink_the_cross_validation():
    # a drum case of the randomized benchmark (seed 4, R7, 2026-12-18): 8 rows, grain
    # friction calibrated (jw), a base-plate friction per plate (aw: a disk row feels its
    # plate 66.5 deg per unit, a clump row 1.68), the truth a slipperier rubber plate. The
    # residual, in noise units:
    rw = np.array([-0.3759, -20.463, -7.8184, 2.3247, -0.2465, 3.0116, -0.4555, 1.7474])
    jw = np.array([4.3892, 4.3892, 8.6751, 8.6751, 4.3892, 8.6751, 4.3892, 8.6751])[:, None]
    d, c = 66.4978, 1.6788
    aw = np.array([[0, 0, d], [0, d, 0], [0, c, 0], [0, 0, c],
                   [d, 0, 0], [c, 0, 0], [0, 0, d], [c, 0, 0]])
    from labkit.validation.diagnose import cross_validated_explained, loo_residuals

    # each plate's two rows: the disk row alone sets its strength (leverage 0.9995), so
    # leave-one-out divides its residual by 1 - 0.9995 and reads -32,408 %
    e0, ok0 = loo_residuals(jw, rw)
    e1, ok1 = loo_residuals(np.hstack([jw, aw]), rw)
    ok = ok0 & ok1
    assert 1 - np.sum(e1[ok] ** 2) / np.sum(e0[ok] ** 2) == pytest.approx(-324.08, abs=0.01)
    # generalised cross-validation: residual sums of squares 470.86 (rank 1) and 70.895
    # (rank 4) over (1 - p/8)^2: 1 - (70.895 / 0.25) / (470.86 / 0.765625) = 0.5389
    assert cross_validated_explained(rw, jw, aw) == pytest.approx(0.5389, abs=1e-4)


def test_a_re_fit_starts_an_extrapolated_level_where_a_run_supports_it():
    # two levels probed at 1 (off 0): level 0 fitted at 0.4 (inside the probe), level 1 at
    # 3 (three probe offsets out, a straight-line extrapolation no run confirmed). The
    # re-fit starts level 0 at 0.4 and level 1 at the better of off and the probe for its
    # rows: the probe moves them by +X, towards their residual of +3 X, so the probe
    lab = np.array([0, 0, 0, 0, 1, 1, 1, 1])
    s = np.zeros((N, 2))
    s[lab == 0, 0] = X[lab == 0]
    s[lab == 1, 1] = X[lab == 1]
    r = s @ np.array([0.4, 3.0])
    d = diagnose(r, np.full(N, 0.5), np.zeros((N, 0)), [sig("base", s)])
    assert d.ranking[0].strength == pytest.approx([0.4, 3.0], abs=1e-9)
    assert d.strengths()["base"] == {"0": pytest.approx(0.4), "1": pytest.approx(1.0)}
    # at -3 the probe moves the rows away from their residual (-3 X): off is the start
    d2 = diagnose(s @ np.array([0.4, -3.0]), np.full(N, 0.5), np.zeros((N, 0)),
                  [sig("base", s)])
    assert d2.strengths()["base"] == {"0": pytest.approx(0.4), "1": pytest.approx(0.0)}


def test_unexplained_names_a_per_level_candidate_acting_along_the_column_it_follows():
    # plates a / b alternate; the residual is +1 deg on every a row and -1 on every b row,
    # but the candidate's (linear) signature moves only the first row of each plate, as a
    # slipping bed's would at a probe too small: it explains 2 of 8 rows, chi2 32 -> 24,
    # delta-BIC -8 + 2 ln 8 = -3.8 (not strong): "unexplained". The residual follows the
    # plates exactly (ANOVA), and the candidate's levels are the plates: it is suggested
    lab = np.array(list("abababab"))
    m = np.zeros((N, 2))
    m[0, 0] = m[1, 1] = 1.0
    plates = Signature("plates", "p.plates", 0.0, 1.0, ("a", "b"), m, np.zeros_like(m))
    r = np.where(lab == "a", 1.0, -1.0)
    cov = pd.DataFrame({"base_material": lab, "humidity": [30.0, 50, 40, 60, 35, 55, 45, 20]})
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [plates], cov)
    top = d.ranking[0]
    assert top.explained == pytest.approx(0.25, abs=1e-9)
    assert top.delta_bic == pytest.approx(-8 + 2 * math.log(8), rel=1e-9)
    assert d.verdict == "unexplained" and d.follows["covariate"] == "base_material"
    assert d.suggested == ("plates",)
    assert "plates acts per base_material, which the residual follows, though its " \
        "straight-line signature explains 25 %" in d.message
    # a residual along humidity instead suggests nothing
    d = diagnose(0.1 * (cov["humidity"].to_numpy() - 42), np.full(N, 0.5), ONE[:, None],
                 [plates], cov)
    assert d.verdict == "unexplained" and d.suggested == ()


def test_a_per_level_candidate_is_suggested_where_its_straight_line_leaves_the_range():
    # plates a / b with friction-like bounds [0, 1.5] and "off" 0.5, each plate's column
    # moving its own rows by 1 deg per unit: the straight line fits the +1 / -1 residual
    # exactly at plate a 0.5 + 1 = 1.5 and plate b 0.5 - 1 = -0.5, below 0, so the
    # candidate is implausible (not the missing effect), yet the residual follows the
    # plates and trying it is what can tell (seed 14 R8 of the randomized drum benchmark:
    # a rubber plate at 0.149, its linear strength -2.1)
    lab = np.array(list("abababab"))
    m = np.stack([lab == "a", lab == "b"], axis=1).astype(float)
    plates = Signature("plates", "p.plates", 0.5, 1.0, ("a", "b"), m, np.zeros_like(m),
                       lower=0.0, upper=1.5)
    r = np.where(lab == "a", 1.0, -1.0)
    d = diagnose(r, np.full(N, 0.5), ONE[:, None], [plates],
                 pd.DataFrame({"base_material": lab}))
    top = d.ranking[0]
    assert top.strength.tolist() == pytest.approx([1.5, -0.5])
    assert not top.plausible
    assert d.verdict == "unexplained" and d.suggested == ("plates",)
    assert "its straight-line strengths fall outside the physical range" in d.message


#: a small alternating wobble (sum 0, sum of squares 0.18)
WOBBLE = 0.15 * np.array([1, -1, 1, -1, 1, -1, 1, -1])


def _stopped_short():
    """Every row 5 deg off along the calibrated parameter's own column, plus the wobble;
    one candidate, a tilt."""
    return diagnose(5.0 + WOBBLE, np.full(N, 0.5), ONE[:, None], [sig("tilt", X)])


def test_unexplained_says_when_the_calibration_left_what_its_own_sensitivity_absorbs():
    # a calibration stopped short (seed 9 R13 of the randomized drum benchmark: friction on
    # its bound): every row 5 deg off along the calibrated parameter's own column, plus a
    # small wobble. chi2_0 = sum ((5 + w) / 0.5)^2 = 800 + 4 sum w^2 = 800.72 (sum w = 0);
    # projected off ONE, 4 sum w^2 = 0.72 is left: 0.09 % of chi2_0, within the noise
    d = _stopped_short()
    assert d.chi2 == pytest.approx(800.72, rel=1e-12)
    assert d.verdict == "unexplained"
    assert "would absorb 800.0 of that chi2" in d.message
    assert "ranking is not evidence here" in d.message
    assert d.unreached and d.to_dict()["unreached"] is True
    # the same 5 deg along a column the parameter does not have (a tilt it cannot absorb)
    # is what the candidates are for: no such warning
    d2 = diagnose(5.0 * (X - X.mean()) / 2.29 + WOBBLE, np.full(N, 0.5), ONE[:, None], [])
    assert d2.verdict == "unexplained"
    assert "would absorb" not in d2.message and not d2.unreached


def test_delta_bic_does_not_credit_a_candidate_with_what_the_calibration_did_not_reach():
    # the residual of the test above: 800 of its 800.72 chi-square lie along the calibrated
    # parameter's own column. A tilt fitted on the 0.72 left is scored against those 0.72
    # (its chi2 after, minus 0.72, plus ln 8 for its one parameter), not against 800.72,
    # which would have given it delta-BIC -798.0 (strong evidence for nothing)
    d = _stopped_short()
    top = d.ranking[0]
    assert top.delta_bic == pytest.approx(top.chi2_after - 0.72 + math.log(8), abs=1e-9)
    assert top.delta_bic > -6 and d.verdict == "unexplained"
