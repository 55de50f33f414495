"""Figures of a clump library: each template's outline with its disks, and fidelity against N.

Matplotlib with the Agg backend; callers save with :func:`labkit.fileio.save_figure`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["template_figure", "fidelity_figure"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def template_figure(fits, title: str = ""):
    """One panel per template: grain outline (black), member disks (coloured), figures.

    Parameters
    ----------
    fits : list of labkit.clumps.build.TemplateFit
    title : str

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _pyplot()
    from matplotlib.patches import Circle

    n = max(len(fits), 1)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.4 * rows), squeeze=False)
    cmap = plt.get_cmap("tab20")
    for ax in axes.ravel():
        ax.set_axis_off()
    for ax, fit in zip(axes.ravel(), fits, strict=False):
        t = fit.template
        ol = np.vstack([fit.outline, fit.outline[:1]])
        for k, (x, y, r) in enumerate(t.disks):
            ax.add_patch(Circle((x, y), r, facecolor=cmap(k % 20), edgecolor="0.25",
                                alpha=0.45, lw=0.6))
            ax.plot([x], [y], "+", color="0.25", ms=3)
        ax.plot(ol[:, 0], ol[:, 1], "k-", lw=1.2)
        f, s = t.fidelity, t.source
        ax.set_title(f"{t.name}\nN={t.n_balls}  IoU={f.get('iou', float('nan')):.3f}  "
                     f"w={t.weight:.2f}", fontsize=8)
        ax.text(0.02, 0.02,
                f"grain R={s.get('roundness', float('nan')):.2f} S="
                f"{s.get('sphericity', float('nan')):.2f}\n"
                f"clump R={f.get('roundness', float('nan')):.2f} S="
                f"{f.get('sphericity', float('nan')):.2f}",
                transform=ax.transAxes, fontsize=7, va="bottom")
        ax.set_aspect("equal")
        lim = 1.05 * max(np.abs(ol).max(), np.max(np.abs(t.disks[:, :2]) + t.disks[:, 2:]))
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def fidelity_figure(fits, title: str = ""):
    """IoU, roundness and sphericity of each template's clump against the number of disks N,
    with the grain's own R and S dashed.

    Parameters
    ----------
    fits : list of labkit.clumps.build.TemplateFit
        Each with a ``curve`` of ``{"n_balls", "iou", "roundness", "sphericity"}``.
    """
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.4))
    cmap = plt.get_cmap("tab10")
    for k, fit in enumerate(fits):
        c = fit.curve
        if not c:
            continue
        n = [p["n_balls"] for p in c]
        color = cmap(k % 10)
        label = fit.template.name
        axes[0].plot(n, [p["iou"] for p in c], "o-", color=color, label=label)
        for ax, key in ((axes[1], "roundness"), (axes[2], "sphericity")):
            ax.plot(n, [p[key] for p in c], "o-", color=color)
            target = fit.template.source.get(key)
            if target is not None and np.isfinite(target):
                ax.axhline(target, color=color, ls="--", lw=0.8)
    for ax, name in zip(axes, ("area IoU", "clump roundness R", "clump sphericity S"),
                        strict=True):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("disks per clump N")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[1].set_title("dashed: the grain's own value", fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
