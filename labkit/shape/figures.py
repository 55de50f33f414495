"""Annotated photos for a person to check the machine: each grain's outline (green), its
inscribed circle (blue), its circumscribed circle (red) and its corner circles (yellow;
corners excluded next to a watershed cut in gray) at the radii R uses, with the grain
number, R and S. A grain with a quality flag (rough, low contrast, split, touching; see
``labkit.shape.measure.QUALITY_FLAGS``) has its outline drawn in orange and its flags
after the label.

Drawn with OpenCV (fast enough to annotate every photo of a large folder); coordinates are
drawn at 1/16 pixel precision.
"""

from __future__ import annotations

import numpy as np

from labkit.fileio import atomic_path

__all__ = ["annotate_image", "save_annotated"]

_SHIFT = 4
_F = 1 << _SHIFT


def _pt(x, y_up):
    return (int(round(x * _F)), int(round(-y_up * _F)))


def annotate_image(image: np.ndarray, grains, max_side: int = 1600, excluded=()) -> np.ndarray:
    """Return an 8-bit BGR copy of ``image`` with every grain's circles drawn.

    Parameters
    ----------
    image : 2-D or 3-D array (8/16 bit or float, gray or RGB)
    grains : list of GrainResult (with geometry)
    max_side : int
        The figure is shrunk so that its longer side is at most this many pixels.
    excluded : sequence of (reason, x, y, w, h)
        Components left out (cut by the border): drawn as gray boxes.
    """
    import cv2

    from labkit.shape.segment import to_gray

    g = (to_gray(image) * 255).astype(np.uint8)
    canvas = cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)
    scale = min(1.0, max_side / max(canvas.shape[:2]))
    if scale < 1.0:
        canvas = cv2.resize(canvas, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    lw = max(1, int(round(2 * scale)))
    for reason, x, y, w, h in excluded:
        p0 = (int(x * scale), int(y * scale))
        p1 = (int((x + w) * scale), int((y + h) * scale))
        cv2.rectangle(canvas, p0, p1, (150, 150, 150), 1, cv2.LINE_AA)
        cv2.putText(canvas, f"excluded: {reason}", (p0[0] + 3, max(p0[1] + 14, 14)),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.45, (150, 150, 150), 1, cv2.LINE_AA)
    for gr in grains:
        geo = gr.geometry
        if geo is None:
            continue
        xy = geo.outline * scale
        pts = np.column_stack([np.round(xy[:, 0] * _F), np.round(-xy[:, 1] * _F)]).astype(np.int32)
        flagged = getattr(gr, "quality", "ok") != "ok"
        cv2.polylines(canvas, [pts], True, (0, 140, 255) if flagged else (60, 200, 60), lw,
                      cv2.LINE_AA, _SHIFT)
        for circ, color in ((geo.inscribed, (230, 120, 30)), (geo.circumscribed, (40, 40, 220))):
            cv2.circle(canvas, _pt(circ.x * scale, circ.y * scale), int(round(circ.r * scale * _F)),
                       color, lw, cv2.LINE_AA, _SHIFT)
        for c in geo.corners:
            color = (150, 150, 150) if c.excluded else (0, 215, 255)
            cv2.circle(canvas, _pt(c.x * scale, c.y * scale), int(round(c.r * scale * _F)),
                       color, max(1, lw - 1), cv2.LINE_AA, _SHIFT)
        label = f"{gr.grain}: R {gr.roundness:.2f} S {gr.sphericity:.2f}"
        if flagged:
            label += f" [{gr.quality.replace(';', ', ')}]"
        x = int(gr.centroid_x_px * scale - 60 * max(scale, 0.5))
        y = int((gr.centroid_y_px - gr.circumscribed_radius_mm * gr.px_per_mm) * scale) - 6
        cv2.putText(canvas, label, (max(x, 2), max(y, 14)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (20, 20, 20), 3, cv2.LINE_AA)
        cv2.putText(canvas, label, (max(x, 2), max(y, 14)), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return canvas


def save_annotated(path, image: np.ndarray, grains, max_side: int = 1600, excluded=()):
    """Write the annotated photo as PNG, atomically."""
    import cv2

    canvas = annotate_image(image, grains, max_side=max_side, excluded=excluded)
    with atomic_path(path, suffix=".png") as tmp:
        # light compression: annotating every photo of a folder must stay cheap
        if not cv2.imwrite(str(tmp), canvas, [cv2.IMWRITE_PNG_COMPRESSION, 1]):
            raise OSError(f"cannot write {path}")
    return path
