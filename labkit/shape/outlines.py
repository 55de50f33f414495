"""The grain-outline file ``outlines.json`` written by ``labkit shape --out DIR``.

Format (documented in docs/formats.md, section "Grain outlines")::

    {"format": "labkit-grain-outlines", "version": 1, "units": "mm",
     "grains": [{"sample": ..., "image": ..., "grain": 1, "px_per_mm": ...,
                 "centroid_px": [x, y],
                 "outline_mm": [[x, y], ...],
                 "roundness": ..., "sphericity": ..., "regularity": ...,
                 "area_mm2": ..., "equivalent_diameter_mm": ...,
                 "inscribed_radius_mm": ..., "circumscribed_radius_mm": ...}, ...]}

``centroid_px`` is in image pixels (x = column, y = row, origin the top-left pixel's
centre). ``outline_mm`` is closed, counter-clockwise, without a repeated last point,
relative to the grain's area centroid, x right and y up (the image's y axis flipped), in
mm, resampled to :data:`OUTLINE_POINTS` points equally spaced along the outline.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit.errors import InputError
from labkit.shape.contour import orient_ccw, resample_closed
from labkit.shape.geometry import polygon_centroid, polygon_perimeter

__all__ = ["FORMAT", "VERSION", "OUTLINE_POINTS", "GrainOutline", "outline_record",
           "write_outlines", "read_outlines"]

FORMAT = "labkit-grain-outlines"
VERSION = 1
#: Points per written outline.
OUTLINE_POINTS = 256

_SCALARS = ("roundness", "sphericity", "regularity", "area_mm2", "equivalent_diameter_mm",
            "inscribed_radius_mm", "circumscribed_radius_mm")


@dataclass(frozen=True, eq=False)
class GrainOutline:
    """One grain of an outline file (lengths in mm, outline about the centroid, y up)."""

    sample: str
    image: str
    grain: int
    px_per_mm: float
    centroid_px: tuple[float, float]
    outline_mm: np.ndarray
    roundness: float
    sphericity: float
    regularity: float = float("nan")
    area_mm2: float = float("nan")
    equivalent_diameter_mm: float = float("nan")
    inscribed_radius_mm: float = float("nan")
    circumscribed_radius_mm: float = float("nan")
    extra: dict = field(default_factory=dict)


def outline_record(result, extra: dict | None = None) -> dict:
    """The JSON record of one :class:`labkit.shape.measure.GrainResult`."""
    xy = np.asarray(result.geometry.outline, float)
    step = polygon_perimeter(xy) / OUTLINE_POINTS
    xy = orient_ccw(resample_closed(xy, step))
    cx, cy = polygon_centroid(xy)
    mm = (xy - [cx, cy]) / result.px_per_mm
    rec = {"sample": result.sample, "image": result.image, "grain": result.grain,
           "px_per_mm": result.px_per_mm,
           "centroid_px": [round(result.centroid_x_px, 3), round(result.centroid_y_px, 3)],
           "outline_mm": np.round(mm, 5).tolist()}
    for k in _SCALARS:
        rec[k] = getattr(result, k)
    if extra:
        rec.update(extra)
    return rec


def write_outlines(path, records: list[dict]) -> Path:
    """Write the outline file atomically from records made by :func:`outline_record`
    (compact JSON, one grain per line)."""
    from labkit.fileio import to_jsonable, write_text

    head = json.dumps({"format": FORMAT, "version": VERSION, "units": "mm"})[:-1]
    lines = [json.dumps(to_jsonable(r), separators=(",", ":")) for r in records]
    body = ",\n".join(lines)
    return write_text(path, head + ', "grains": [\n' + body + "\n]}\n")


def read_outlines(path) -> list[GrainOutline]:
    """Read an outline file; raises InputError naming the file and the bad field.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from labkit.shape.measure import measure_outline
    >>> from labkit.shape.synth import stadium
    >>> m = measure_outline(stadium(2.0, 1.0).outline, sample="demo")
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "outlines.json"
    >>> _ = write_outlines(p, [outline_record(m)])
    >>> g = read_outlines(p)[0]
    >>> g.sample, g.outline_mm.shape, round(g.sphericity, 3)
    ('demo', (256, 2), 0.5)
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read a JSON outline file ({exc})", file=path) from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(f"expected 'format': '{FORMAT}'", file=path, field="format")
    if doc.get("version") != VERSION:
        raise InputError(f"expected version {VERSION}, got {doc.get('version')!r}", file=path,
                         field="version")
    if doc.get("units") != "mm":
        raise InputError(f"expected units 'mm', got {doc.get('units')!r}", file=path,
                         field="units")
    out = []
    for i, g in enumerate(doc.get("grains", []), start=1):
        try:
            xy = np.asarray(g["outline_mm"], float)
            if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 3 or not np.isfinite(xy).all():
                raise ValueError("outline_mm must be >= 3 finite [x, y] pairs")
            vals = {k: (float("nan") if g.get(k) is None else float(g[k])) for k in _SCALARS
                    if k in g}
            known = {"sample", "image", "grain", "px_per_mm", "centroid_px", "outline_mm",
                     *_SCALARS}
            out.append(GrainOutline(
                sample=str(g["sample"]), image=str(g["image"]), grain=int(g["grain"]),
                px_per_mm=float(g["px_per_mm"]),
                centroid_px=(float(g["centroid_px"][0]), float(g["centroid_px"][1])),
                outline_mm=xy, **vals,
                extra={k: v for k, v in g.items() if k not in known}))
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise InputError(f"grain {i}: {exc}", file=path, row=i, field="grains") from None
    if any(not math.isfinite(g.px_per_mm) or g.px_per_mm <= 0 for g in out):
        raise InputError("px_per_mm must be > 0", file=path, field="px_per_mm")
    return out
