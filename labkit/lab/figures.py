"""Figures of the lab tests (matplotlib, Agg backend, PNG).

Public API
----------
- :func:`plot_gradation` -- gradation curves of several samples overlaid: percent finer against
  log size, D10, D30 and D60 marked. Returns the figure; save it with
  :func:`labkit.fileio.save_figure`.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

__all__ = ["plot_gradation"]

_MARKS = (("d10_mm", 10, "v"), ("d30_mm", 30, "s"), ("d60_mm", 60, "^"))


def plot_gradation(results, title: str = "Gradation"):
    """Gradation curves (percent finer vs. sieve opening, log scale), D10/D30/D60 marked.

    Parameters
    ----------
    results : sequence of SieveResult
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    for i, r in enumerate(results):
        color = f"C{i % 10}"
        g = r.gradation
        label = f"{r.sample} ({r.uscs.symbol or '?'})"
        ax.plot(g.sizes_mm, g.percent_finer, "o-", color=color, ms=4, lw=1.5, label=label)
        for attr, p, marker in _MARKS:
            d = getattr(r, attr)
            if d is not None:
                ax.plot([d], [p], marker, color=color, ms=7, mfc="white", mew=1.5)
    for p in (10, 30, 60):
        ax.axhline(p, color="0.8", lw=0.6, zorder=0)
    ax.set_xscale("log")
    # Label the sieves actually used (plain mm), not powers of ten.
    sizes = sorted({s for r in results for s in r.gradation.sizes_mm})
    if sizes:
        from matplotlib.ticker import NullFormatter, NullLocator

        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(sizes)
        ax.set_xticklabels([f"{s:g}" for s in sizes], rotation=45, fontsize=8)
    ax.set_xlabel("sieve opening (mm)")
    ax.set_ylabel("percent finer by mass (%)")
    ax.set_ylim(0, 100)
    ax.invert_xaxis()
    ax.grid(True, which="both", color="0.92", lw=0.5)
    ax.set_title(title + "  (open markers: D10 v, D30 s, D60 ^)", fontsize=10)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return fig
