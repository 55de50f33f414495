"""Which physical effect is the model missing? Linear diagnosis of calibrated residuals.

Given the residuals of a calibrated model (measured - predicted, deg), the rows'
uncertainties, the sensitivities of the predictions to the calibrated parameters
(Jacobian ``J``) and, for each candidate effect, its *signature* ``S`` (how each row's
predicted angle moves per unit of the effect's strength), :func:`diagnose` says which
candidate explains the residual, how strongly, and whether the tests can tell it from
the others. The linear algebra needs no DEM: :func:`measure_signatures` is the only
function here that runs the model.

Notes
-----
Everything is whitened by the rows' total uncertainty ``sigma_i`` (``r~ = r/sigma``,
``J~ = J/sigma``, ``S~ = S/sigma``). With ``Q`` an orthonormal basis of the columns of
``J~`` and ``P = I - Q Q^T``, the part of a signature that re-calibrating the existing
parameters cannot absorb is ``A = P S~``, and of the residual ``r_perp = P r~``. For each
candidate (``k`` strength values):

* strength: ``beta = argmin ||r_perp - A beta||`` (least squares), covariance
  ``(A^T A)^-1 max(1, chi2_c/dof)``; interval ``beta +- t(0.975, dof) se``;
* explained fraction ``1 - chi2_c / ||r_perp||^2`` with ``chi2_c = ||r_perp - A beta||^2``;
* whether what is left is noise: the p-value of the residual left after the candidate,
  ``sigma (r_perp - A beta)``, against the rows' variance plus the seed noise of the fitted
  contribution, ``sigma_i^2 + sum_k beta_k^2 se_ik^2`` (the signature's standard error
  ``se`` propagated; a signature measured with few seeds on a scattering test would
  otherwise leave its own noise in the "unexplained" residual);
* ``delta-BIC = chi2_c - chi2_0 + k ln n`` (Schwarz 1978), chi2 in noise units, so a
  candidate must buy more than ``ln n`` per parameter to rank; below
  :data:`DELTA_BIC_STRONG` the evidence is "strong" (Kass & Raftery 1995);
* identifiability ``||P S~||_F / ||S~||_F`` (1: untouched by the projection, 0: these tests
  cannot tell it from a change of the calibrated parameters);
* a candidate whose strength interval lies wholly outside its physical bounds
  (``lower``, ``upper``) is implausible and ranked after the plausible ones;
* whether it acts at all: the Wald test of ``beta = 0`` (every level "off"),
  ``W = beta^T cov^-1 beta`` against ``F(k, dof)`` at 5 %; for one level this is its 95 %
  interval holding "off", for several it tests the levels jointly (their intervals may each
  hold "off" where they share a direction the calibrated parameters nearly absorb); a
  candidate not shown to act is not named;
* a lower-ranked candidate ``b`` is confusable with ``a`` when ``b``'s projected
  signatures can reproduce what ``a`` fitted: the cosine between ``A_a beta_a`` and the
  span of ``A_b`` exceeds :data:`CONFUSABLE_COS`;
* a level whose column a line search ran up to a bound of the candidate's range
  (:mod:`labkit.validation.linesearch`) and whose fit would go on past it is held at that
  bound, the candidate's other levels fitted with it fixed; such a level is left out of
  the span that makes the candidate confusable with another.

The verdict is "no effect needed" when the calibrated model is consistent with the noise
(chi-square p-value >= :data:`P_CONSISTENT`) and no candidate reaches
:data:`DELTA_BIC_STRONG`; "effect" when the best candidate reaches it and leaves a residual
consistent with the noise or explains at least :data:`EXPLAINED_ENOUGH` of it; "partly
explained" when it explains at least :data:`EXPLAINED_PART` and what it leaves is above the
noise (the effect to add next; the message says what the rest follows); "unexplained"
otherwise, naming the condition the residual still follows most, said to follow it only when
that association is significant (p < :data:`P_FOLLOWS`).

References
----------
Schwarz, G. (1978) Estimating the dimension of a model. Ann. Stat. 6(2), 461-464,
doi:10.1214/aos/1176344136.
Kass, R. E., Raftery, A. E. (1995) Bayes factors. J. Am. Stat. Assoc. 90(430), 773-795,
doi:10.1080/01621459.1995.10476572.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy import linalg, stats

from labkit.errors import InputError
from labkit.validation.fit import (
    MAX_WIDEN,
    Calibration,
    Predictor,
    evaluate,
    seed_se,
    shift_detectable,
    shift_se,
)
from labkit.validation.measurements import MeasurementTable
from labkit.validation.modelfile import Candidate, ModelFile

__all__ = ["Signature", "CandidateResult", "Confusion", "Diagnosis", "diagnose",
           "measure_signatures", "off_values", "covariate_association", "DELTA_BIC_STRONG",
           "CONFUSABLE_COS", "P_CONSISTENT", "EXPLAINED_ENOUGH", "EXPLAINED_PART",
           "P_FOLLOWS", "IDENTIFIABLE_MIN", "EXTRAPOLATION_RATIO", "loo_residuals",
           "cross_validated_explained", "DEFAULT_SEPARATORS", "detection_limit"]

#: delta-BIC at or below which a candidate is strong evidence (Kass & Raftery 1995: 6-10).
DELTA_BIC_STRONG = -6.0
#: Cosine of the smallest principal angle above which two candidates are confusable.
CONFUSABLE_COS = 0.9
#: Chi-square p-value at or above which residuals are consistent with the noise.
P_CONSISTENT = 0.01
#: Below this p-value (and above P_CONSISTENT) "no effect needed" says the fit is narrow.
P_MARGINAL = 0.05
#: Fraction of the remaining residual a candidate must explain to be named when the
#: residual left after it is still above the noise.
EXPLAINED_ENOUGH = 0.75
#: Fraction of the remaining residual the best candidate must explain to be named as
#: "partly explained" (the next effect to add, with more left above the noise).
EXPLAINED_PART = 0.5
#: p-value below which the residual is said to follow a recorded condition.
P_FOLLOWS = 0.05
#: An "unexplained" verdict says the calibration is not at its minimum when its calibrated
#: parameters' linearisation would leave less than this share of its chi-square (and a
#: residual consistent with the noise): the candidates' ranking then rests on that
#: linearisation alone.
UNREACHED_SHARE = 0.1
#: Identifiability below which a candidate is reported as invisible to these tests.
IDENTIFIABLE_MIN = 0.15
#: A level's strength further from "off" than this many offsets of the point its column
#: was run at (the probe, or a line search's point) is a straight-line extrapolation.
EXTRAPOLATION_RATIO = 2.0

#: Conditions that set each known effect apart from its look-alikes (where it acts).
DEFAULT_SEPARATORS = {
    "rolling_resistance": ("balls_per_clump", "sphericity", "roundness"),
    "base_friction": ("base_material", "sample_mass_g"),
    "cohesion": ("d50_mm", "grading", "moisture"),
    "friction": ("base_material", "balls_per_clump"),
    "balls_per_clump": ("roundness", "balls_per_clump"),
}


@dataclass(frozen=True)
class Signature:
    """d(predicted angle)/d(strength) of one candidate, deg per unit, per row.

    ``matrix`` is (rows x k): one column per label of the candidate's ``per`` column,
    one column for a global candidate. ``se`` is the standard error from the seeds.
    """

    name: str
    param: str
    off: float
    probe: float
    levels: tuple
    matrix: np.ndarray
    se: np.ndarray
    separate_by: tuple = ()
    lower: float = -math.inf
    upper: float = math.inf
    note: str = ""
    #: per level, the strength a line search ran this column's chord at (NaN: the probe's
    #: first-order column; empty: none searched), :mod:`labkit.validation.linesearch`
    searched: tuple = ()

    @property
    def noise_ratio(self) -> float:
        """||se|| / ||signature|| (0: exact; near 1: the probe is lost in seed noise)."""
        s = float(np.linalg.norm(self.matrix))
        return float(np.linalg.norm(self.se)) / s if s > 0 else math.inf

    def references(self) -> np.ndarray:
        """Per level, the strength its column was run at: a line search's point, or the
        probe."""
        k = len(self.levels)
        at = np.asarray(self.searched, float) if len(self.searched) == k else np.full(k, np.nan)
        return np.where(np.isfinite(at), at, float(self.probe))

    def extrapolated(self, strength: np.ndarray, off=None) -> np.ndarray:
        """Per level, whether ``strength`` is a straight-line extrapolation: outside the
        bounds, or further from "off" (``off``, default :attr:`off`; one value per level
        or one for all) than :data:`EXTRAPOLATION_RATIO` offsets of the point its column
        was run at."""
        off = np.broadcast_to(np.asarray(self.off if off is None else off, float),
                              (len(self.levels),))
        strength = np.asarray(strength, float)
        d_ref = self.references() - off
        outside = (strength < self.lower) | (strength > self.upper)
        far = np.abs(strength - off) > EXTRAPOLATION_RATIO * np.abs(d_ref)
        return (d_ref != 0) & (outside | far)


@dataclass(frozen=True)
class CandidateResult:
    """The diagnosis of one candidate (strengths in the parameter's own units)."""

    name: str
    param: str
    levels: tuple
    strength: np.ndarray        # off + beta, per level
    strength_lo: np.ndarray
    strength_hi: np.ndarray
    beta_se: np.ndarray
    explained: float
    delta_bic: float
    chi2_after: float
    p_after: float
    identifiability: float
    noise_ratio: float
    rank: int = 0
    note: str = ""
    plausible: bool = True
    cv_explained: float = math.nan
    significant: bool = True
    #: p-value of the joint Wald test that the effect does not act (every level "off")
    p_act: float = math.nan
    #: where a re-fit starts each level (:meth:`Diagnosis.strengths`)
    start: np.ndarray | None = None

    def as_row(self) -> dict:
        one = len(self.levels) == 1
        fmt = (lambda a: float(a[0])) if one else (
            lambda a: ";".join(f"{lv}={v:.4g}" for lv, v in zip(self.levels, a, strict=True)))
        return {"rank": self.rank, "effect": self.name, "param": self.param,
                "strength": fmt(self.strength), "strength_lo": fmt(self.strength_lo),
                "strength_hi": fmt(self.strength_hi), "explained": self.explained,
                "delta_bic": self.delta_bic, "identifiability": self.identifiability,
                "signature_noise_ratio": self.noise_ratio, "plausible": self.plausible,
                "cv_explained": self.cv_explained, "note": self.note}


@dataclass(frozen=True)
class Confusion:
    """Two candidates these tests cannot tell apart, and what would."""

    a: str
    b: str
    cosine: float
    separate_by: tuple

    def advice(self) -> str:
        # the re-fits tell more than the straight lines: on the randomized drum benchmark
        # (seeds 9-10) the comparison's best was the truth in 8 of 8 cases, three of them
        # where the verdict had named the partner (benchmarks/README.md, session 25)
        refit = f"; labkit validate --compare {self.a},{self.b} re-fits each and ranks them"
        if self.separate_by:
            return (f"{self.a} and {self.b} move the angles alike here (cos {self.cosine:.2f});"
                    f" tests varying {', '.join(self.separate_by)} would separate them"
                    + refit)
        return (f"{self.a} and {self.b} move the angles alike here (cos {self.cosine:.2f}); "
                "no condition known to separate them" + refit)


@dataclass(frozen=True)
class Diagnosis:
    """Ranked candidates and the verdict.

    ``verdict`` is ``"effect"`` (``best`` names it), ``"no effect needed"`` or
    ``"unexplained"`` (``follows`` names the condition the residual still follows).
    """

    verdict: str
    best: str | None
    ranking: tuple[CandidateResult, ...]
    confusions: tuple[Confusion, ...]
    chi2: float
    dof: int
    p_value: float
    follows: dict | None
    message: str
    association: tuple = field(default=())
    #: with "unexplained": per-level candidates whose levels are the column the residual
    #: follows (their straight-line signature missed a response far from linear): the
    #: ones to add and re-fit to see
    suggested: tuple = field(default=())
    #: with "unexplained": the calibrated parameters' own linearisation would absorb nearly
    #: all the calibration left (it stopped short: a bound, a flat response), so the
    #: ranking is not evidence; re-fit with each candidate
    #: (:func:`labkit.validation.compare.compare_effects`) decides
    unreached: bool = False
    #: calibrated values left on a bound with the residual pushing them further (set by
    #: :func:`labkit.validation.workflow.validate`, which says so in ``message``)
    bound: tuple = ()

    def table(self) -> pd.DataFrame:
        return pd.DataFrame([c.as_row() for c in self.ranking])

    def confusable_with(self, name: str) -> list[str]:
        return [c.b if c.a == name else c.a for c in self.confusions if name in (c.a, c.b)]

    def result(self, name: str) -> CandidateResult:
        for c in self.ranking:
            if c.name == name:
                return c
        raise KeyError(name)

    def strengths(self) -> dict:
        """Where a re-fit starts every candidate (``ModelFile.with_effect``): name -> value,
        or name -> {level: value} for a per-level candidate.

        The fitted strength, except on a level where it is a straight-line extrapolation
        beyond :data:`EXTRAPOLATION_RATIO` offsets of the point its column was run at, or
        outside the bounds: there the better of "off" and that point for the level's rows
        (a per-plate friction the linear fit trades against the calibrated friction would
        otherwise start a re-fit on a slipping bed)."""
        out: dict = {}
        for c in self.ranking:
            v = c.strength if c.start is None else c.start
            if c.levels == (None,):
                out[c.name] = float(v[0])
            else:
                out[c.name] = {str(lv): float(x) for lv, x in zip(c.levels, v, strict=True)}
        return out

    def to_dict(self) -> dict:
        return {"verdict": self.verdict, "best": self.best, "message": self.message,
                "chi2": self.chi2, "dof": self.dof, "p_value": self.p_value,
                "follows": self.follows, "suggested": list(self.suggested),
                "unreached": self.unreached, "bound": list(self.bound),
                "ranking": [c.as_row() for c in self.ranking],
                "confusable": [{"a": c.a, "b": c.b, "cosine": c.cosine,
                                "separate_by": list(c.separate_by), "advice": c.advice()}
                               for c in self.confusions],
                "association": list(self.association)}


def _orth(m: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    if m.size == 0 or m.shape[1] == 0:
        return np.zeros((m.shape[0], 0))
    u, s, _ = np.linalg.svd(m, full_matrices=False)
    if s.size == 0 or s[0] == 0:
        return np.zeros((m.shape[0], 0))
    return u[:, s > tol * s[0]]


def covariate_association(residual: np.ndarray, covariates: pd.DataFrame,
                          cov: np.ndarray | None = None) -> list[dict]:
    """How strongly the residual follows each condition column, strongest first.

    Numeric columns with more than two values: a straight line in the column (strength
    Pearson's correlation); labels or two-valued columns: one mean per level (strength the
    correlation ratio eta). Constant columns are skipped. The p-value is the F test of
    the column's model against a constant, by generalised least squares on ``cov`` (the
    residuals' covariance, deg^2): with independent rows of equal variance (``cov`` None)
    it is Pearson's t test and the one-way ANOVA. Rows that share a configuration share
    the model's seed error (:meth:`labkit.validation.fit.Calibration.residual_cov`); an
    ordinary test reads that shared error as the column's effect wherever the column is
    what sets the configuration (13 drum rows on two configurations: p 0.002 on the
    column that set them, with the model's seed means moving 0.85 deg sd between fits).

    >>> r = np.array([-1.0, -0.5, 0.5, 1.0])
    >>> out = covariate_association(r, pd.DataFrame({"h": [1, 2, 3, 4], "c": list("abab")}))
    >>> out[0]["covariate"], round(out[0]["strength"], 3)
    ('h', 0.99)
    """
    out = []
    r = np.asarray(residual, float)
    n = r.size
    white = None
    if cov is not None:
        white = _whitener(np.asarray(cov, float))
    for col in covariates.columns:
        x = covariates[col]
        if x.nunique() < 2:
            continue
        numeric = pd.api.types.is_numeric_dtype(x) and x.nunique() > 2
        if numeric:
            xv = x.to_numpy(float)
            if np.std(r) == 0:
                continue
            rho = float(np.corrcoef(xv, r)[0, 1])
            design = np.column_stack([np.ones(n), xv])
            out.append({"covariate": col, "test": "pearson", "strength": abs(rho),
                        "signed": rho, "p_value": _f_test_p(r, design, white)})
        else:
            labels = x.astype(str).to_numpy()
            levels = sorted(set(labels))
            if n <= len(levels):
                continue
            ss_tot = float(np.sum((r - r.mean()) ** 2))
            ss_between = float(sum((labels == g).sum() * (r[labels == g].mean() - r.mean()) ** 2
                                   for g in levels))
            eta = math.sqrt(ss_between / ss_tot) if ss_tot > 0 else 0.0
            design = (labels[:, None] == np.array(levels)[None, :]).astype(float)
            out.append({"covariate": col, "test": "anova", "strength": eta,
                        "signed": eta, "p_value": _f_test_p(r, design, white)})
    out.sort(key=lambda d: (d["p_value"], -d["strength"]))
    return out


def _whitener(cov: np.ndarray):
    """A map ``a -> W a`` with ``W cov W^T = I``: the Cholesky factor's inverse, or, for a
    covariance only semi-definite (rows of one configuration whose measurement sd is 0
    share all their error), the projection onto its range scaled by its eigenvalues, so
    that the rows it returns are as many as the independent draws."""
    try:
        chol = np.linalg.cholesky(cov)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(0.5 * (cov + cov.T))
        keep = w > 1e-12 * max(float(w.max()), 1e-300)
        m = (v[:, keep] / np.sqrt(w[keep])).T
        return lambda a: m @ a
    return lambda a: linalg.solve_triangular(chol, a, lower=True)


def _f_test_p(r: np.ndarray, design: np.ndarray, white) -> float:
    """p-value of the F test of ``r ~ design`` against ``r ~ 1``, both fitted after
    whitening by ``white`` (None: the rows as they are)."""
    one = np.ones((design.shape[0], 1))
    if white is not None:
        r, design, one = white(r), white(design), white(one)
    # after whitening: as many rows as independent draws
    n, k = design.shape

    def rss(x):
        beta = np.linalg.lstsq(x, r, rcond=None)[0]
        return float(np.sum((r - x @ beta) ** 2))

    rss0, rss1 = rss(one), rss(design)
    if n - k <= 0 or rss0 <= 0:
        return 1.0
    if rss1 <= 1e-12 * rss0:
        return 0.0
    f = ((rss0 - rss1) / (k - 1)) / (rss1 / (n - k))
    return float(stats.f.sf(f, k - 1, n - k))


def loo_residuals(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leave-one-out residuals of the least-squares fit ``y ~ x`` (closed form: the fitted
    residual over ``1 - h_ii``, ``h`` the hat matrix's diagonal), and which rows a fit on
    the others can predict at all (``h_ii < 1``).

    >>> x = np.ones((4, 1)); y = np.array([1.0, 2.0, 3.0, 6.0])
    >>> e, ok = loo_residuals(x, y)   # row 4 held out: mean of 1, 2, 3 is 2, so 6 - 2 = 4;
    >>> e.round(6).tolist(), ok.tolist()   # row 1: 1 - mean(2, 3, 6) = -2.667
    ([-2.666667, -1.333333, 0.0, 4.0], [True, True, True, True])
    """
    y = np.asarray(y, float)
    q = _orth(np.asarray(x, float).reshape(y.size, -1))
    h = np.sum(q**2, axis=1) if q.shape[1] else np.zeros(y.size)
    e = y - q @ (q.T @ y) if q.shape[1] else y.copy()
    ok = h < 1.0 - 1e-8
    out = np.full(y.size, np.nan)
    out[ok] = e[ok] / (1.0 - h[ok])
    return out, ok


def cross_validated_explained(rw, jw, aw) -> float:
    """Fraction of the cross-validated prediction error (noise units) that adding the
    signature columns ``aw`` to the calibrated parameters' ``jw`` removes: above 0 when the
    candidate predicts rows it was not fitted on better than the parameters alone, at or
    below 0 when it only fits the rows it saw. NaN when its columns leave no row to spare.

    Generalised cross-validation (Golub, Heath & Wahba 1979, Technometrics 21(2) 215-223,
    doi:10.1080/00401706.1979.10489751): each model's residual sum of squares over
    ``(1 - p/n)^2``, ``p`` the rank of its columns. It is leave-one-out's error with every
    row's leverage replaced by the mean, ``p/n``. Plain leave-one-out divides a row's
    residual by ``1 - h_ii``: a row alone at its level of a per-level candidate (``h_ii``
    0.9995 in a drum case of 8 rows and three plates) got a held-out error of 383 noise
    units and made a candidate that explained 85 % of the residual (the truth, re-fitted
    within 2 %) read -32,406 %.

    >>> x = np.arange(8.0); one = np.ones((8, 1))
    >>> round(cross_validated_explained(x - x.mean(), one, x[:, None]), 6)   # exact tilt
    1.0
    """
    rw = np.asarray(rw, float)
    n = rw.size
    jw = np.asarray(jw, float).reshape(n, -1)

    def gcv(cols):
        q = _orth(cols)
        p = q.shape[1]
        if p >= n:
            return math.nan
        e = rw - q @ (q.T @ rw)
        return float(e @ e) / (1.0 - p / n) ** 2

    g0 = gcv(jw)
    g1 = gcv(np.hstack([jw, aw]))
    if not (math.isfinite(g0) and math.isfinite(g1)) or g0 <= 0:
        return math.nan
    return 1.0 - g1 / g0


def diagnose(residual, sigma, jacobian, signatures: Sequence[Signature],
             covariates: pd.DataFrame | None = None, *,
             separators: dict | None = None,
             residual_cov: np.ndarray | None = None) -> Diagnosis:
    """Rank candidate effects by how well their projected signatures explain the residual.

    Parameters
    ----------
    residual : (n,) array
        Measured minus predicted angle of the calibrated model, deg.
    sigma : (n,) array
        Total standard uncertainty of each residual, deg.
    jacobian : (n, p) array
        Sensitivities of the predictions to the calibrated parameters, deg per unit.
    signatures : sequence of Signature
        The candidates.
    covariates : DataFrame, optional
        Condition columns (for "unexplained" and for the separating conditions).
    separators : dict, optional
        Effect name -> conditions that set it apart (defaults: :data:`DEFAULT_SEPARATORS`
        plus each signature's ``separate_by``).
    residual_cov : (n, n) array, optional
        Covariance of the residuals, deg^2, for the tests against the condition columns
        (:func:`covariate_association`): rows sharing a configuration share the model's
        seed error (:meth:`labkit.validation.fit.Calibration.residual_cov`). Default:
        independent rows of equal variance (the ordinary tests).

    Returns
    -------
    Diagnosis

    Examples
    --------
    Residual made of 2 units of a signature that friction (a constant shift) cannot absorb:

    >>> x = np.array([-1.5, -0.5, 0.5, 1.5])
    >>> sig = Signature("tilt", "t", 0.0, 1.0, (None,), x[:, None], np.zeros((4, 1)))
    >>> d = diagnose(2 * x, np.ones(4), np.ones((4, 1)), [sig])
    >>> d.verdict, d.best, round(float(d.ranking[0].strength[0]), 6)
    ('effect', 'tilt', 2.0)
    """
    r = np.asarray(residual, float)
    sig = np.asarray(sigma, float)
    n = r.size
    jac = np.asarray(jacobian, float).reshape(n, -1)
    q = _orth(jac / sig[:, None])
    p = q.shape[1]

    def proj(m):
        return m - q @ (q.T @ m)

    rw = r / sig
    r_perp = proj(rw)
    # what the calibrated parameters' own linear re-fit would leave
    rp2 = float(r_perp @ r_perp)
    chi2_0 = float(rw @ rw)
    dof0 = max(n - p, 1)
    p0 = float(stats.chi2.sf(chi2_0, dof0))
    seps = dict(DEFAULT_SEPARATORS)
    if separators:
        seps.update(separators)
    results = []
    projected = {}
    held = {}
    for s in signatures:
        sw = np.asarray(s.matrix, float).reshape(n, -1) / sig[:, None]
        a = proj(sw)
        k = a.shape[1]
        norm_raw = float(np.linalg.norm(sw))
        ident = float(np.linalg.norm(a)) / norm_raw if norm_raw > 0 else 0.0
        projected[s.name] = a
        if s.separate_by:
            seps[s.name] = tuple(s.separate_by)
        used = np.any(np.abs(a) > 1e-12 * max(norm_raw, 1e-300), axis=0)
        held[s.name] = np.zeros(k, bool)
        beta = np.zeros(k)
        cov = np.full((k, k), np.inf)
        if used.any() and ident > 1e-9:
            au = a[:, used]
            bu, *_ = np.linalg.lstsq(au, r_perp, rcond=1e-10)
            beta[used] = bu
            at_end = held[s.name] = _searched_to_bound(s, beta, used)
            if at_end.any():
                # a level searched up to a bound of its range that would go on past it
                # stands at that bound (the best point run), the others are fitted
                beta[at_end] = np.where(s.off + beta[at_end] < s.lower, s.lower,
                                        s.upper) - s.off
                rest = used & ~at_end
                if rest.any():
                    br, *_ = np.linalg.lstsq(a[:, rest], r_perp - a[:, at_end] @ beta[at_end],
                                             rcond=1e-10)
                    beta[rest] = br
            res = r_perp - a @ beta
            chi2_c = float(res @ res)
            dof_c = n - p - int(used.sum())
            scale = max(1.0, chi2_c / dof_c) if dof_c > 0 else 1.0
            cu = np.linalg.pinv(au.T @ au) * scale
            cov = np.full((k, k), np.inf)
            cov[np.ix_(used, used)] = cu
        else:
            chi2_c = float(r_perp @ r_perp)
            dof_c = n - p
        se = np.sqrt(np.clip(np.diag(cov), 0, None))
        tq = float(stats.t.ppf(0.975, max(dof_c, 1)))
        explained = 1.0 - chi2_c / rp2 if rp2 > 0 else 0.0
        kk = int(used.sum())
        # against what the calibrated parameters' own linearisation leaves (rp2), not the
        # calibration's chi2: where the calibration stopped short of its linear minimum,
        # the part it did not reach would otherwise be credited to every candidate alike
        # (the sample study's base step: chi2 7158, rp2 76, delta-BIC -7131 for cohesion
        # and -7112 for the next two)
        dbic = chi2_c - rp2 + kk * math.log(n)
        # the fitted contribution A beta carries the signature's seed noise (beta x se):
        # the residual it leaves is tested against that and the rows' uncertainty
        se_sig = np.asarray(s.se, float).reshape(n, -1)
        left = (r_perp - a @ beta) * sig
        var_c = sig**2 + (se_sig**2) @ (beta**2)
        chi2_noise = float(np.sum(left**2 / var_c))
        p_after = float(stats.chi2.sf(chi2_noise, max(dof_c, 1)))
        strength = s.off + beta
        start = _start(s, strength, r, sig, n)
        lo_i, hi_i = strength - tq * se, strength + tq * se
        plausible = bool(np.all((hi_i >= s.lower) & (lo_i <= s.upper)))
        # whether the effect acts at all: the Wald test of its fitted levels against "off",
        # jointly (F with kk and dof_c degrees of freedom on the Birge-scaled covariance).
        # For one level it is the 95 % interval holding "off". For several, the joint test
        # is the one that holds its 5 %: each level's interval may hold "off" while
        # together they exclude it (seed 8 R12 of the randomized benchmark, a slippery
        # steel plate: 83 % explained, delta-BIC -1751, cross-validated 78 %, yet every
        # per-plate interval, widened 6.8x by what the linear signature leaves, held the
        # calibrated friction), and one of many levels outside its interval is no
        # evidence by itself
        p_act = _wald_p(beta[used], cov[np.ix_(used, used)], max(dof_c, 1)) \
            if used.any() and ident > 1e-9 else 1.0
        significant = p_act < 0.05
        note = ""
        if plausible and not significant:
            note = _unshown_text(k, p_act) + ": not shown to act"
        if not plausible:
            note = (f"fitted strength outside its physical range [{s.lower:g}, {s.upper:g}]: "
                    "not this effect")
        elif ident < IDENTIFIABLE_MIN:
            note = ("invisible to these tests: the calibrated parameters absorb its signature"
                    + _vary(seps.get(s.name, ()), covariates))
        elif s.noise_ratio > 0.5:
            note = "signature noisy (raise probe strength or seeds)"
        if s.note:
            note = "; ".join(x for x in (note, s.note) if x)
        cv = cross_validated_explained(rw, jac / sig[:, None], sw[:, used]) \
            if used.any() and ident > 1e-9 else math.nan
        results.append(CandidateResult(
            name=s.name, param=s.param, levels=tuple(s.levels), strength=strength,
            strength_lo=lo_i, strength_hi=hi_i, beta_se=se, plausible=plausible,
            explained=float(explained), delta_bic=float(dbic), chi2_after=chi2_c,
            p_after=p_after, identifiability=ident, noise_ratio=float(s.noise_ratio),
            note=note, cv_explained=float(cv), significant=significant, p_act=p_act,
            start=start))
    results.sort(key=lambda c: (not c.plausible or c.identifiability < IDENTIFIABLE_MIN,
                                c.delta_bic))
    results = [CandidateResult(**{**c.__dict__, "rank": i + 1}) for i, c in enumerate(results)]
    confusions = []
    names = [c.name for c in results if c.identifiability >= IDENTIFIABLE_MIN and c.plausible]
    offs = {sg.name: sg.off for sg in signatures}
    by_name = {c.name: c for c in results}
    for i, a in enumerate(names):
        fitted = projected[a] @ np.nan_to_num(by_name[a].strength - offs[a])
        nf = float(np.linalg.norm(fitted))
        if nf == 0:
            continue
        for b in names[i + 1:]:
            # a level held at its bound cannot reproduce another candidate's fit
            qb = _orth(projected[b][:, ~held[b]])
            if qb.shape[1] == 0:
                continue
            cos = float(np.linalg.norm(qb.T @ fitted)) / nf
            if cos >= CONFUSABLE_COS:
                sa, sb = set(seps.get(a, ())), set(seps.get(b, ()))
                cand = sorted(sa ^ sb) or sorted(sa | sb)
                confusions.append(Confusion(a=a, b=b, cosine=cos,
                                            separate_by=_prefer_unvaried(cand, covariates)))
    assoc_base = covariate_association(r, covariates, residual_cov) \
        if covariates is not None else []
    best = results[0] if results else None
    strong = best is not None and best.identifiability >= IDENTIFIABLE_MIN and \
        best.plausible and best.delta_bic <= DELTA_BIC_STRONG
    # a candidate that fits the rows it saw but predicts none it did not see fits noise;
    # one whose interval holds its "off" value is not shown to act at all
    overfit = strong and math.isfinite(best.cv_explained) and best.cv_explained <= 0
    unshown = strong and not best.significant
    strong = strong and not overfit and not unshown
    follows = None
    suggested: list = []
    unreached = False

    def left_after(c):
        # the residual (noise units, projected) that candidate c leaves at its strength
        return r_perp - projected[c.name] @ (c.strength - _off(signatures, c.name))

    if p0 >= P_CONSISTENT and not strong:
        verdict, name = "no effect needed", None
        msg = (f"no effect needed: the calibrated model fits within the noise "
               f"(chi2 {chi2_0:.1f} on {dof0} dof, p = {p0:.2f})"
               # between the 1 % the verdict uses and the usual 5 % a reader expects, the
               # fit is within the noise only narrowly (a 12-row drum case with cohesion
               # hidden, absorbed by friction, read p = 0.04: benchmarks/README.md)
               + (f"; narrowly (p < {P_MARGINAL:g}): more rows or seeds would tell"
                  if p0 < P_MARGINAL else "")
               + (f"; best candidate {best.name} delta-BIC {best.delta_bic:+.1f}, "
                  f"{_cv_text(best)}" if best else ""))
        msg += "; " + _detection_text(sig, dof0)
        # within the noise, yet the residual may line up with a recorded column: the test
        # is shown either way (Bonferroni over the columns, as after a named effect); the
        # verdict stands, as a fit within the noise has nothing left to attribute
        msg += _columns_text(assoc_base, "the residual")[1]
    elif strong and (best.p_after >= P_CONSISTENT or best.explained >= EXPLAINED_PART):
        lv = _strength_text(best)
        name = best.name
        remains = best.p_after < P_CONSISTENT
        if remains and best.explained < EXPLAINED_ENOUGH:
            verdict = "partly explained"
            msg = (f"partly explained: {best.name} ({best.param} = {lv}) explains "
                   f"{100 * best.explained:.0f} % of the residual the calibration leaves "
                   f"(delta-BIC {best.delta_bic:+.1f})")
        else:
            verdict = "effect"
            msg = (f"missing effect: {best.name} ({best.param} = {lv}), explains "
                   f"{100 * best.explained:.0f} % of the residual the calibration leaves, "
                   f"delta-BIC {best.delta_bic:+.1f}")
        conf = [c for c in confusions if best.name in (c.a, c.b)]
        msg += "; " + _cv_text(best)
        if conf:
            msg += "; " + "; ".join(c.advice() for c in conf)
        if remains:
            # what the named effect leaves is still above the noise: say what it follows,
            # so the next effect is found one step at a time
            assoc = covariate_association(left_after(best) * sig, covariates, residual_cov) \
                if covariates is not None else []
            follows = assoc[0] if assoc else None
            msg += (f"; something else remains (p = {best.p_after:.2g} after it)"
                    + (", " + _follows_text(follows, "following") if follows else "")
                    + ": add it and diagnose again")
        elif covariates is not None:
            # within the noise after it, yet what it leaves may still line up with a
            # recorded column (the effect standing in for something along that column): the
            # test is shown either way. Said to follow only when significant over all the
            # columns tested (Bonferroni): on the toy world about one correct "effect"
            # verdict in four left a column at p < 0.05 by chance with ~6 columns tested
            follows, text = _columns_text(
                covariate_association(left_after(best) * sig, covariates, residual_cov),
                "what it leaves")
            msg += text
            if follows:
                msg += (f": it may stand in for something that acts along "
                        f"{follows['covariate']}")
    else:
        verdict, name = "unexplained", None
        after = r_perp if best is None or not strong else left_after(best)
        assoc = covariate_association(after * sig, covariates, residual_cov) \
            if covariates is not None else []
        follows = assoc[0] if assoc else None
        msg = (f"unexplained: the residual is above the noise (chi2 {chi2_0:.1f} on {dof0} "
               f"dof, p = {p0:.2g}) and no candidate explains it")
        if best is not None:
            msg += (f" (best: {best.name}, {100 * best.explained:.0f} % explained, "
                    f"delta-BIC {best.delta_bic:+.1f}; {_cv_text(best)}"
                    + (": it fits only the rows it was fitted on" if overfit else "")
                    + (": " + _unshown_text(len(best.levels), best.p_act) if unshown
                       and not overfit else "") + ")")
        if p > 0 and rp2 < UNREACHED_SHARE * chi2_0 and \
                stats.chi2.sf(rp2, dof0) >= P_CONSISTENT:
            unreached = True
            # the calibrated parameters' own linearisation claims nearly all of what the
            # calibration left: the calibration is not at its minimum (a response gone
            # flat or a bound: seed 9 R13 of the randomized drum benchmark, friction on
            # 1.5, chi2 666 of which the linearisation "absorbs" 662), and the candidates,
            # measured against what that linearisation leaves, cannot be ranked
            msg += (f"; but the calibrated parameters' own sensitivities would absorb "
                    f"{chi2_0 - rp2:.1f} of that chi2, which the calibration did not reach "
                    f"(a response gone flat, or a parameter on its bound): the candidates "
                    f"are measured against that linear estimate, so their ranking is not "
                    f"evidence here; re-fit with each candidate added and compare the fits "
                    f"(labkit validate --compare "
                    f"{','.join(c.name for c in results)})")
        if follows:
            msg += "; " + _follows_text(follows, "it still follows")
            suggested = _acting_along(results, follows, covariates)
            for c in suggested:
                why = (f"its straight-line signature explains "
                       f"{100 * max(c.explained, 0.0):.0f} %" if c.plausible else
                       "its straight-line strengths fall outside the physical range")
                msg += (f"; {c.name} acts per {follows['covariate']}, which the residual "
                        f"follows, though {why} (a response far from linear there): add it "
                        f"and re-fit to see whether it does")
    return Diagnosis(verdict=verdict, best=name, ranking=tuple(results),
                     confusions=tuple(confusions), chi2=chi2_0, dof=dof0, p_value=p0,
                     follows=follows, message=msg, association=tuple(assoc_base),
                     suggested=tuple(c.name for c in suggested), unreached=unreached)


def detection_limit(sigma, dof: int) -> float:
    """RMS over the rows (deg) of the smallest missing effect these tests show half the
    time: an effect ``e`` the calibration does not absorb raises the residual's chi-square
    by about ``sum((e / sigma)^2)``, and the verdict "no effect needed" holds while the
    chi-square stays below its 1 - :data:`P_CONSISTENT` quantile, so half the draws of an
    effect with ``sum((e / sigma)^2) = chi2_crit - dof`` pass unseen.

    ``sigma`` is each row's total uncertainty (measurement and the model's seed scatter).
    On the randomized drum benchmark at two seeds a row, cohesion at 3.6-3.8 noise sd
    beyond a common shift passed as "no effect needed" (benchmarks/README.md, session 27):
    the rows' uncertainty there is the model's seed scatter as much as the measurements'.

    Examples
    --------
    >>> # 12 rows of 1 deg, 11 dof: chi2 quantile 24.7, so sqrt(13.7 / 12) deg
    >>> round(detection_limit(np.ones(12), 11), 2)
    1.07
    """
    sig = np.asarray(sigma, float)
    crit = float(stats.chi2.ppf(1.0 - P_CONSISTENT, max(dof, 1)))
    lam = max(crit - max(dof, 1), 0.0)
    return float(np.sqrt(np.mean(sig**2)) * math.sqrt(lam / sig.size))


def _detection_text(sigma, dof: int) -> str:
    sig = np.asarray(sigma, float)
    return (f"an effect the calibration does not absorb would show half the time from about "
            f"{detection_limit(sig, dof):.2g} deg RMS over the rows (rows' uncertainty "
            f"{float(np.sqrt(np.mean(sig**2))):.2g} deg, the model's seed scatter included: "
            "more seeds lower it)")


def _acting_along(results, follows, covariates) -> list:
    """Plausible per-level candidates whose levels are the labels of the column the
    residual follows significantly.

    Why: a per-plate friction that makes a bed slip moves its rows' angles far from
    linearly, so its probe's straight line can explain little of what it would explain
    re-fitted (seed 9 R5 of the randomized drum benchmark: a slippery plate, 18 sd; the
    linear fit explained 16 %, the residual followed base_material at p = 1e-10). Such a
    candidate is suggested even where its straight-line strengths leave the physical range:
    that extrapolation is what fails there (seed 14 R8: a rubber plate at 0.149 under grain
    friction calibrated onto its bound 1.5; the linear plate frictions read 1.49 / 0.157 /
    1.86, steel beyond 1.5, while the re-fit with the effect found the rubber plate at 0.150
    and the residual followed base_material at p = 1e-8)."""
    if not follows or follows["p_value"] >= P_FOLLOWS or covariates is None:
        return []
    col = follows["covariate"]
    if col not in covariates.columns:
        return []
    labels = {str(v) for v in covariates[col].unique()}
    return [c for c in results if c.levels != (None,)
            and {str(lv) for lv in c.levels} == labels]


def _unshown_text(levels: int, p_act: float) -> str:
    if levels == 1:
        return "its interval holds the value without the effect"
    return (f"its levels together do not differ from the value without the effect (F test "
            f"p = {p_act:.2g})")


def _wald_p(beta: np.ndarray, cov: np.ndarray, dof: int) -> float:
    """p-value of the Wald test that every entry of ``beta`` is 0, with covariance ``cov``
    estimated on ``dof`` degrees of freedom (F with ``len(beta)`` and ``dof``).

    Examples
    --------
    One level: the two-sided t test, beta / se = 2.0 on 6 dof

    >>> round(_wald_p(np.array([2.0]), np.array([[1.0]]), 6), 4)
    0.0924
    """
    k = beta.size
    if k == 0 or not np.all(np.isfinite(cov)):
        return 1.0
    w = float(beta @ np.linalg.pinv(cov) @ beta)
    return float(stats.f.sf(w / k, k, dof))


def _start(s: Signature, strength: np.ndarray, r: np.ndarray, sig: np.ndarray,
           n: int) -> np.ndarray:
    """Per level, where a re-fit starts (:meth:`Diagnosis.strengths`)."""
    mat = np.asarray(s.matrix, float).reshape(n, -1)
    out = np.array(strength, float)
    refs = s.references()
    for k in np.flatnonzero(s.extrapolated(out)):
        ref = refs[k]
        rows = np.abs(mat[:, k]) > 0
        at_ref = mat[rows, k] * (ref - s.off)
        w = 1.0 / sig[rows] ** 2
        better_ref = np.sum(w * (r[rows] - at_ref) ** 2) < np.sum(w * r[rows] ** 2)
        out[k] = ref if better_ref else s.off
    return np.clip(out, s.lower, s.upper)


def _searched_to_bound(s: Signature, beta: np.ndarray, used: np.ndarray) -> np.ndarray:
    """Levels whose chord a line search ran at a bound of the candidate's range and whose
    fitted strength lies beyond that bound."""
    k = beta.size
    if len(s.searched) != k:
        return np.zeros(k, bool)
    at = np.asarray(s.searched, float)
    strength = s.off + beta
    tol = 1e-9 * max(1.0, abs(s.lower) if math.isfinite(s.lower) else 1.0,
                     abs(s.upper) if math.isfinite(s.upper) else 1.0)
    low = np.isfinite(at) & (np.abs(at - s.lower) <= tol) & (strength < s.lower)
    high = np.isfinite(at) & (np.abs(at - s.upper) <= tol) & (strength > s.upper)
    return used & (low | high)


def _off(signatures, name):
    for s in signatures:
        if s.name == name:
            return s.off
    return 0.0


def _follows_text(a: dict, verb: str) -> str:
    """The strongest association of what is left, said as significant only when it is
    (p < P_FOLLOWS)."""
    stat = f"{a['test']} {a['signed']:+.2f}, p = {a['p_value']:.2g}"
    if a["p_value"] < P_FOLLOWS:
        return f"{verb} {a['covariate']} ({stat})"
    return (f"it follows no recorded column significantly (strongest: {a['covariate']}, "
            f"{stat})")


def _columns_text(assoc: list, what: str) -> tuple[dict | None, str]:
    """The covariate test of a residual within the noise: the strongest association, said
    to follow only when significant over all the columns tested (Bonferroni; on the toy
    world about one correct verdict in four left a column at p < 0.05 by chance with ~6
    columns tested). Returns (the association it follows or None, the text to append)."""
    if not assoc:
        return None, ""
    a = assoc[0]
    p_all = min(1.0, a["p_value"] * len(assoc))
    stat = f"{a['test']} {a['signed']:+.2f}, p = {a['p_value']:.2g}"
    if p_all < P_FOLLOWS:
        return a, (f"; {what} still follows {a['covariate']} ({stat}; {p_all:.2g} over "
                   f"the {len(assoc)} columns tested)")
    return None, (f"; {what} follows no recorded column (strongest: {a['covariate']}, "
                  f"{stat}, {p_all:.2g} over the {len(assoc)} columns tested)")


def _cv_text(c: CandidateResult) -> str:
    if not math.isfinite(c.cv_explained):
        return "no row can be held out for cross-validation"
    return (f"cross-validated {100 * c.cv_explained:.0f} % of the held-out rows' error "
            "removed")


def _strength_text(c: CandidateResult) -> str:
    parts = []
    starts = c.strength if c.start is None else c.start
    for lv, v, lo, hi, st in zip(c.levels, c.strength, c.strength_lo, c.strength_hi, starts,
                                 strict=True):
        txt = f"{v:.3g} [{lo:.3g}, {hi:.3g}]"
        if not math.isclose(st, v, rel_tol=1e-6, abs_tol=1e-12):
            # a straight-line extrapolation or a value outside the range (a negative
            # friction): say where the re-fit starts instead, so the number is not taken
            # for the effect's strength
            txt += f" (linear estimate; the re-fit starts at {st:.3g})"
        parts.append(txt if lv is None else f"{lv}: {txt}")
    return "; ".join(parts)


def _prefer_unvaried(cands, covariates) -> tuple:
    """Separating conditions, those the current design does not vary first."""
    if covariates is None:
        return tuple(cands)
    def varied(c):
        return c in covariates.columns and covariates[c].nunique() > 1
    return tuple(sorted(cands, key=lambda c: (varied(c), c)))


def _vary(conds, covariates) -> str:
    conds = _prefer_unvaried(list(conds), covariates)
    return f"; vary {', '.join(conds)} to see it" if conds else ""


def off_values(c: Candidate, param, theta: np.ndarray, model: ModelFile) -> np.ndarray:
    """Each row's value of candidate ``c``'s parameter without the effect, at ``theta``: its
    ``off`` number, or the value of the parameter ``off`` names."""
    cfgs = param.configs(theta)
    if not isinstance(c.off, str):
        return np.full(len(cfgs), float(c.off))
    try:
        return np.array([float(cfg[c.off]) for cfg in cfgs])
    except KeyError:
        raise InputError(f"candidate '{c.name}': off = '{c.off}' is not a parameter set in "
                         "the model", file=model.source, field="candidates.off") from None


def measure_signatures(predict: Predictor, model: ModelFile, table: MeasurementTable,
                       calibration: Calibration, *,
                       seeds: Sequence[int] | None = None,
                       candidates: Sequence[Candidate] | None = None,
                       theta: np.ndarray | None = None) -> list[Signature]:
    """Run each candidate switched on at its probe strength.

    A probe whose change of the rows' mean angles is lost in the seed scatter
    (:func:`labkit.validation.fit.shift_detectable`) is moved twice as far from the
    candidate's "off" value and run again, at most ``MAX_WIDEN`` times and within its
    bounds (only when "off" is one number for all rows); ``Signature.probe`` is the probe
    used.

    One batch of ``rows x seeds`` runs per candidate (all labels of a per-column candidate
    at once, as they act on disjoint rows), at the calibrated point or at ``theta`` (for
    example the calibration's start, shared by analyses of different data on one
    design). The "off" side is the model at the same point with the same seeds (common
    random numbers); the candidate's ``off`` value must be equivalent to its absence.
    """
    param = calibration.param
    seeds = tuple(calibration.seeds if seeds is None else seeds)
    theta = calibration.theta if theta is None else np.asarray(theta, float)
    if tuple(seeds) != tuple(calibration.seeds) or not np.array_equal(theta,
                                                                       calibration.theta):
        off_runs = evaluate(predict, param, theta, seeds)
    else:
        off_runs = calibration.runs
    noise_se = float(calibration.model_se[0]) if len(calibration.model_se) else 0.0
    out = []
    for c in (model.candidates if candidates is None else candidates):
        probe = c.probe
        for widen in range(MAX_WIDEN + 1):
            cfgs = param.configs(theta)
            for cfg in cfgs:
                cfg.update(c.enable)
                cfg[c.param] = probe
            on = np.asarray(predict(cfgs, list(seeds)), float)
            off_v = off_values(c, param, theta, model)
            # a probe whose change is lost in the seed scatter gives a random signature:
            # move it twice as far from "off" (within the bounds) and run again
            wider = np.clip(off_v + 2.0 * (probe - off_v), c.lower, c.upper)
            diff = on - off_runs
            if (widen == MAX_WIDEN or np.ptp(wider) > 0 or float(wider[0]) == probe
                    or shift_detectable(diff.mean(axis=1), shift_se(diff, noise_se))):
                break
            probe = float(wider[0])
        off_i = off_values(c, param, theta, model)
        if np.any(off_i == probe):
            raise InputError(f"candidate '{c.name}': probe {probe} equals its off value",
                             file=model.source, field="candidates.probe")
        d = (on - off_runs) / (probe - off_i)[:, None]
        mean = d.mean(axis=1)
        se = seed_se(d)
        if c.per is None:
            levels = (None,)
            mat, sem = mean[:, None], se[:, None]
        else:
            if c.per not in table.frame.columns:
                raise InputError(f"candidate '{c.name}' acts per '{c.per}' but the "
                                 "measurements have no such column", file=table.source,
                                 field=c.per)
            labs = table.frame[c.per].astype(str).tolist()
            levels = tuple(sorted(set(labs)))
            mat = np.zeros((len(mean), len(levels)))
            sem = np.zeros_like(mat)
            for k, lv in enumerate(levels):
                m = np.array([x == lv for x in labs])
                mat[m, k] = mean[m]
                sem[m, k] = se[m]
        out.append(Signature(name=c.name, param=c.param, off=float(np.mean(off_i)),
                             probe=probe,
                             levels=levels, matrix=mat, se=sem, separate_by=c.separate_by,
                             lower=c.lower, upper=c.upper))
    return out

