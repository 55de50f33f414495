"""Annotated figures of a repose measurement: model piles drawn from their disks, and
photos with the profile, the band and the fitted lines drawn on them."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import EllipseCollection  # noqa: E402

from labkit.fileio import save_figure  # noqa: E402
from labkit.repose.result import ReposeResult  # noqa: E402

__all__ = ["plot_model_pile", "plot_photo", "draw_measurement", "plot_drum_run"]


def _line_points(fit, y_lo, y_hi):
    """End points of a fitted line between two heights (x from y)."""
    ys = np.array([y_lo, y_hi])
    return (ys - fit.intercept) / fit.slope, ys


def draw_measurement(ax, res: ReposeResult, to_plot=None, scale: float = 1.0) -> None:
    """Draw profile, band, fitted lines and labels of ``res`` on ``ax``.

    ``to_plot(x, y) -> (X, Y)`` maps the result's coordinates to the axes' (default: the
    identity times ``scale``).
    """
    if to_plot is None:
        def to_plot(x, y):
            return np.asarray(x) * scale, np.asarray(y) * scale
    px, py = to_plot(res.profile_x, res.profile_y)
    ax.plot(px, py, "-", color="tab:cyan", lw=1.0, label="surface profile")
    for yb in res.band_y:
        bx, by = to_plot([res.toe_left_x, res.toe_right_x], [yb, yb])
        ax.plot(bx, by, ":", color="tab:orange", lw=1.0)
    bx, by = to_plot([res.toe_left_x, res.toe_right_x], [res.base_y, res.base_y])
    ax.plot(bx, by, "-", color="tab:green", lw=1.0, label="base")
    for fit, name, deg, se in ((res.left_fit, "left", res.left_deg, res.left_se_deg),
                               (res.right_fit, "right", res.right_deg, res.right_se_deg)):
        if fit.slope == 0:
            continue
        lx, ly = _line_points(fit, res.base_y, res.apex_y)
        X, Y = to_plot(lx, ly)
        ax.plot(X, Y, "--", color="red", lw=0.8)
        lx, ly = _line_points(fit, res.band_y[0], res.band_y[1])
        X, Y = to_plot(lx, ly)
        ax.plot(X, Y, "-", color="red", lw=2.0)
        ax.annotate(f"{name} {deg:.1f}\u00b0 \u00b1 {se:.2f}", (X.mean(), Y.mean()),
                    color="red", fontsize=8, ha="right" if name == "left" else "left",
                    xytext=(-8 if name == "left" else 8, 0), textcoords="offset points")
    ax.set_title(f"{res.source}: mean {res.mean_deg:.2f}\u00b0, diff "
                 f"{res.left_right_diff_deg:.2f}\u00b0, atan(2H/D) {res.cross_check_deg:.1f}\u00b0",
                 fontsize=9)


def plot_model_pile(x, y, r, result: ReposeResult, path, *, dpi: int = 150):
    """Draw a model pile's disks with its measurement and save it as PNG.

    Parameters
    ----------
    x, y, r : array_like
        Particle centres and radii, metres (as given to
        :func:`labkit.repose.measure_model_pile`).
    result : ReposeResult
        The measurement of that pile (lengths in metres).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path
        The file written. The plot is in mm and spans the pile and a quarter of its base
        width each side; particles left out of the pile are grey.
    """
    from labkit.repose.model import pile_particles

    x, y, r = (np.asarray(v, dtype=float) for v in (x, y, r))
    mm = 1e3
    mask = pile_particles(x, y, r, contact_tol=result.inputs.get("contact_tol"))
    # the pile and a quarter of its width each side: far strays would shrink the pile
    margin = 0.25 * result.base_width
    x0 = max((x - r).min(), result.toe_left_x - margin)
    x1 = min((x + r).max(), result.toe_right_x + margin)
    y0 = result.base_y - 0.05 * result.height
    y1 = result.apex_y + 0.15 * result.height
    width_in = 10.0
    fig, ax = plt.subplots(figsize=(width_in, min(6.0, max(2.5, width_in * (y1 - y0)
                                                            / (x1 - x0) + 1.0))))
    for sel, colour in ((mask, "#c8a165"), (~mask, "#9a9a9a")):
        if sel.any():
            d = 2 * r[sel] * mm
            ax.add_collection(EllipseCollection(
                d, d, np.zeros(d.size), units="xy", offsets=np.column_stack(
                    [x[sel] * mm, y[sel] * mm]), offset_transform=ax.transData,
                facecolors=colour, edgecolors="#6b5330", linewidths=0.2))
    draw_measurement(ax, result, scale=mm)
    ax.set_xlim(x0 * mm, x1 * mm)
    ax.set_ylim(y0 * mm, y1 * mm)
    n_out = int((~mask).sum())
    if n_out:
        ax.text(0.01, 0.97, f"{n_out} particle(s) not touching the pile (grey) left out",
                transform=ax.transAxes, fontsize=7, va="top", color="0.35")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    return save_figure(fig, path, dpi=dpi)


def plot_photo(image, result: ReposeResult, frame, path, *, width_in: float = 10.0,
               dpi: int = 100):
    """Save ``image`` (RGB array) annotated with ``result`` (measured in pixels in the
    levelled frame ``frame``, a :class:`labkit.repose.baseline.Baseline`): the surface
    profile, the base line, the band limits and the fitted lines with their angles."""
    h, w = image.shape[:2]
    fig, ax = plt.subplots(figsize=(width_in, width_in * h / w), dpi=dpi)
    ax.imshow(image)
    draw_measurement(ax, result, to_plot=frame.to_image)
    ax.set_xlim(0, w)
    ax.set_ylim(h, 0)
    ax.set_axis_off()
    return save_figure(fig, path, dpi=dpi)


def plot_drum_run(res, path, *, title: str = "", dpi: int = 150):
    """Draw a rotating-drum run: the bed at the end (turned so that gravity points down)
    and the sampled bed tilts and surface slopes against time, with the tilts' mean.

    Parameters
    ----------
    res : dem.scenarios.DrumResult
        The run (lengths in metres, angles in degrees).
    path : str or Path
        PNG file to write (atomically).

    Returns
    -------
    Path
    """
    mm = 1e3
    phi = res.omega * (res.simulated_s - res.fill_s)
    c, s = np.cos(phi), np.sin(phi)
    xg = res.x * c + res.y * s
    yg = -res.x * s + res.y * c
    fig, (ax, at) = plt.subplots(1, 2, figsize=(10.0, 4.2),
                                 gridspec_kw={"width_ratios": [1, 1.4]})
    d = 2 * res.r * mm
    ax.add_collection(EllipseCollection(
        d, d, np.zeros(d.size), units="xy", offsets=np.column_stack([xg * mm, yg * mm]),
        offset_transform=ax.transData, facecolors="#c8a165", edgecolors="#6b5330",
        linewidths=0.2))
    t = np.linspace(0, 2 * np.pi, 200)
    R = res.radius * mm
    ax.plot(R * np.cos(t), R * np.sin(t), color="0.3", lw=1.0)
    ax.set_xlim(-1.05 * R, 1.05 * R)
    ax.set_ylim(-1.05 * R, 1.05 * R)
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_title("bed at the end (gravity down)", fontsize=9)
    at.plot(res.times_s, res.surface_deg, ".-", lw=0.5, ms=1.5, color="0.6",
            label=f"surface line fit (mean {res.surface_mean_deg:.2f} deg)")
    at.plot(res.times_s, res.angles_deg, ".-", lw=0.6, ms=2, color="#6b5330",
            label="bed tilt")
    at.axhline(res.mean_deg, color="C3", lw=1.2,
               label=f"tilt mean {res.mean_deg:.2f} +/- {res.mean_se_deg:.2f} deg")
    at.set_xlabel("time (s)")
    at.set_ylabel("angle (deg)")
    at.legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path, dpi=dpi)
