"""The Krumbein-Sloss roundness/sphericity chart (as reproduced by Cho, Dodds & Santamarina
2006): nearest cell and the chart figure.

The chart is a 5 x 4 grid: roundness 0.1, 0.3, 0.5, 0.7, 0.9 across, sphericity 0.3, 0.5,
0.7, 0.9 down. Its sphericity was defined in three dimensions (Krumbein & Sloss 1963), the
measured S here is the 2-D ratio r_inscribed / r_circumscribed of the photographed outline,
so S and the chart reading differ systematically; the nearest cell is reported because labs
compare with chart readings.

References
----------
.. [1] Cho, G.-C., Dodds, J. & Santamarina, J. C. (2006). Particle shape effects on packing
   density, stiffness, and strength. J. Geotech. Geoenviron. Eng. 132(5), 591-602.
   doi:10.1061/(ASCE)1090-0241(2006)132:5(591)
.. [2] Krumbein, W. C. & Sloss, L. L. (1963). Stratigraphy and Sedimentation, 2nd ed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["CHART_ROUNDNESS", "CHART_SPHERICITY", "chart_cell", "chart_figure"]

#: Roundness of the chart's columns.
CHART_ROUNDNESS = (0.1, 0.3, 0.5, 0.7, 0.9)
#: Sphericity of the chart's rows.
CHART_SPHERICITY = (0.3, 0.5, 0.7, 0.9)


def _nearest(value: float, levels) -> float:
    if not np.isfinite(value):
        return float("nan")
    lv = np.asarray(levels)
    return float(lv[int(np.argmin(np.abs(lv - value)))])


def chart_cell(roundness: float, sphericity: float) -> tuple[float, float]:
    """Nearest chart cell ``(chart_roundness, chart_sphericity)``.

    Ties go to the lower cell (0.4 -> 0.3). NaN stays NaN.

    Examples
    --------
    >>> chart_cell(0.46, 0.81)
    (0.5, 0.9)
    >>> chart_cell(0.05, 0.2)
    (0.1, 0.3)
    """
    return _nearest(roundness, CHART_ROUNDNESS), _nearest(sphericity, CHART_SPHERICITY)


def chart_figure(roundness, sphericity, title: str = ""):
    """The chart's 5 x 4 grid, each cell drawn with an analytic grain of that cell's R and S
    (:func:`labkit.shape.synth.grain_outline_for`), the sample's grains as dots and their
    mean as a cross. Returns a matplotlib Figure (Agg)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from labkit.shape.synth import grain_outline_for

    fig, ax = plt.subplots(figsize=(7.5, 6.2))
    for r in CHART_ROUNDNESS:
        for s in CHART_SPHERICITY:
            g = grain_outline_for(r, s)
            xy = g.outline / g.circumscribed_radius * 0.085
            ax.fill(r + xy[:, 0], s + xy[:, 1], color="0.85", ec="0.55", lw=0.6, zorder=1)
    for v in np.arange(0.0, 1.01, 0.2):
        ax.axvline(v, color="0.7", lw=0.5, zorder=0)
    for v in np.arange(0.2, 1.01, 0.2):
        ax.axhline(v, color="0.7", lw=0.5, zorder=0)
    R = np.asarray(roundness, float)
    S = np.asarray(sphericity, float)
    ok = np.isfinite(R) & np.isfinite(S)
    ax.scatter(R[ok], S[ok], s=14, color="tab:blue", alpha=0.7, zorder=3,
               label=f"grains (n = {int(ok.sum())})")
    if ok.any():
        ax.plot(R[ok].mean(), S[ok].mean(), "x", color="tab:red", ms=12, mew=2.5, zorder=4,
                label=f"mean R = {R[ok].mean():.2f}, S = {S[ok].mean():.2f}")
    ax.set_xlim(0.0, 1.0)
    ax.set_ylim(0.2, 1.0)
    ax.set_xticks(CHART_ROUNDNESS)
    ax.set_yticks(CHART_SPHERICITY)
    ax.set_xlabel("roundness R (Wadell, 2-D)")
    ax.set_ylabel("sphericity S = r_inscribed / r_circumscribed (2-D)")
    ax.set_title(title or "Krumbein-Sloss chart (Cho et al. 2006)")
    ax.legend(loc="lower right", fontsize=8)
    ax.set_aspect("equal")
    return fig
