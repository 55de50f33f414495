"""Measure pile photos: one photo (:func:`measure_photo`) or folders with a manifest
(:func:`measure_folders`), collecting per-file failures instead of stopping."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit.errors import InputError, LabkitError
from labkit.repose.baseline import Baseline, find_baseline, find_plate_edges
from labkit.repose.profile import DEFAULT_BAND, measure_profile, silhouette_profile
from labkit.repose.result import ReposeResult
from labkit.repose.segment import (
    MIN_SATURATION,
    SAND_HUE_DEG,
    NoPileError,
    PileCutError,
    image_too_dark,
    segment_pile,
    segment_pile_intensity,
)

__all__ = ["PhotoMeasurement", "measure_photo", "read_image", "read_manifest",
           "measure_folders", "IMAGE_SUFFIXES", "MANIFEST_COLUMNS", "SEGMENTATIONS"]

#: Segmentation choices: "colour" (sand hue and saturation only), "intensity" (the
#: colour-free candidates of :func:`labkit.repose.segment.segment_pile_intensity`), "auto"
#: (colour first; where it finds no pile or no bright-below plate edge, every straight
#: edge of either sign, top to bottom, with colour then the colour-free segmentation).
SEGMENTATIONS = ("auto", "colour", "intensity")

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")
#: Manifest columns understood (all but ``image`` optional): ``px_per_mm`` or a reference
#: length (``ref_length_px`` with ``ref_length_mm``) for the scale, ``base_row`` (plate top
#: edge row, px from the top, when it cannot be detected), ``sand``, ``grading``.
MANIFEST_COLUMNS = ("image", "sand", "grading", "px_per_mm", "ref_length_px",
                    "ref_length_mm", "base_row")


@dataclass(frozen=True, eq=False)
class PhotoMeasurement:
    """One photo's measurement: ``result`` in pixels (levelled frame), ``result_mm`` when
    the scale is known, the base line and the manifest fields used."""

    image: str
    result: ReposeResult
    baseline: Baseline
    px_per_mm: float | None = None
    result_mm: ReposeResult | None = None
    meta: dict = field(default_factory=dict)


def read_image(path) -> np.ndarray:
    """Read an image file as RGB uint8 (alpha dropped, grey expanded)."""
    import cv2

    path = Path(path)
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise InputError("cannot read the image (not an image file, or damaged)", file=path)
    return to_rgb8(img, source=path, bgr=True)


def to_rgb8(img, *, source="image", bgr=False) -> np.ndarray:
    """An image array as RGB uint8: grey expanded, alpha dropped, 16-bit or float scaled.

    Integer images deeper than 8 bits are scaled by their own range (``2**b - 1`` for the
    smallest ``b`` in 9-16 that holds the maximum, so 10-, 12- and 14-bit data in a 16-bit
    file keep their brightness); floats are taken as 0-1 when their maximum is <= 1.
    """
    img = np.asarray(img)
    if img.ndim == 2:
        img = np.repeat(img[..., None], 3, axis=2)
    if img.ndim != 3 or img.shape[2] not in (1, 3, 4):
        raise InputError(f"expected an RGB or grey image, got shape {img.shape}", file=source)
    if img.shape[2] == 1:
        img = np.repeat(img, 3, axis=2)
    img = img[..., :3]
    if bgr:
        img = img[..., ::-1]
    if img.dtype == np.uint8:
        return np.ascontiguousarray(img)
    f = img.astype(np.float64)
    if not np.all(np.isfinite(f)):
        raise InputError("the image holds non-finite values", file=source)
    top = float(f.max()) if f.size else 0.0
    if np.issubdtype(img.dtype, np.integer):
        bits = next((b for b in range(9, 17) if top <= 2 ** b - 1), 16) if top > 255 else 8
        full = 2.0 ** bits - 1.0
    else:
        full = 1.0 if top <= 1.0 else 255.0
    return np.clip(np.round(f * (255.0 / full)), 0, 255).astype(np.uint8)


def measure_photo(image, *, band=DEFAULT_BAND, base_row: float | None = None,
                  px_per_mm: float | None = None, sand_hue=SAND_HUE_DEG,
                  min_saturation: float = MIN_SATURATION, source: str | None = None,
                  segmentation: str = "auto") -> PhotoMeasurement:
    """Measure the angle of repose on a side-view photo of a pile on a plate.

    Parameters
    ----------
    image : path or ndarray (H, W, 3) uint8 RGB
        The photo.
    band : (float, float)
        Height band of the flank fits, fractions of the pile height.
    base_row : float, optional
        Row of the plate's top edge (px from the top, taken as level); default: detected
        (:func:`labkit.repose.baseline.find_baseline`), which also levels a tilted camera.
    px_per_mm : float, optional
        Scale; when given, ``result_mm`` carries height and widths in mm.
    sand_hue, min_saturation
        Colour of the sand (see :func:`labkit.repose.segment.segment_pile`).
    source : str, optional
        Name for messages (default: the file name).
    segmentation : {"auto", "colour", "intensity"}
        How the pile is told from the background (:data:`SEGMENTATIONS`); "auto" falls back
        to the colour-free segmentation for grey, white or black sands and to edges of
        either sign for a plate darker than the pile or the background.

    Returns
    -------
    PhotoMeasurement

    Raises
    ------
    InputError
        Too dark, no plate edge, no pile, two piles, pile cut by the image edge, or a flank
        too short for the band.
    """
    if isinstance(image, (str, Path)):
        source = source or Path(image).name
        rgb = read_image(image)
    else:
        rgb = np.asarray(image)
        source = source or "image"
    if segmentation not in SEGMENTATIONS:
        raise InputError(f"segmentation must be one of {', '.join(SEGMENTATIONS)}, got "
                         f"{segmentation!r}", field="segmentation")
    if not isinstance(image, (str, Path)):
        if rgb.ndim not in (2, 3) or (rgb.ndim == 3 and rgb.shape[2] not in (1, 3, 4)):
            raise InputError(f"expected an RGB image, got shape {rgb.shape}", file=source)
        rgb = to_rgb8(rgb, source=source)
    dark = image_too_dark(rgb)
    if dark is not None:
        raise InputError(f"image too dark to segment (99th-percentile brightness {dark:.0f} "
                         "of 255); expose for the pile", file=source)
    lum = rgb.astype(np.float32).mean(axis=2)
    if base_row is not None:
        base_row = float(base_row)
        if not (0 < base_row < rgb.shape[0]):
            raise InputError(f"base_row must be inside the image (0-{rgb.shape[0]} px), got "
                             f"{base_row:g}", file=source, field="base_row")
    base, sil = _segment(rgb, lum, base_row, segmentation, sand_hue, min_saturation, source)
    u, v = silhouette_profile(sil.soft, base, cols=(sil.bbox[1], sil.bbox[3]), rgb=rgb)
    warn = []
    if abs(base.tilt_deg) > 0.05:
        warn.append(f"camera tilt {base.tilt_deg:+.2f} deg levelled")
    if sil.method != "colour":
        # less proven than the colour path on cluttered backgrounds: say so in the row
        warn.append(f"pile segmented without colour ({sil.method}); check the annotated "
                    "photo")
    res = measure_profile(u, v, band=band, base_y=0.0, unit="px", source=source,
                          smooth=None, warnings=warn,
                          inputs={"baseline": base.method, "tilt_deg": base.tilt_deg,
                                  "base_row0": base.row0, "base_slope": base.slope,
                                  "pile_area_px": sil.area_px,
                                  "segmentation": sil.method})
    res_mm = None
    if px_per_mm is not None:
        res_mm = res.scaled(1.0 / px_per_mm, "mm")
    return PhotoMeasurement(image=source, result=res, baseline=base, px_per_mm=px_per_mm,
                            result_mm=res_mm)


def _segment(rgb, lum, base_row, segmentation, sand_hue, min_saturation, source):
    """(Baseline, Silhouette) by the chosen segmentation; see :data:`SEGMENTATIONS`."""
    def colour(b):
        return segment_pile(rgb, b, sand_hue=sand_hue, min_saturation=min_saturation,
                            source=source)

    def intensity(b):
        return segment_pile_intensity(rgb, b, source=source)

    first_err = None
    if base_row is not None:
        bases = [Baseline(row0=base_row, slope=0.0, method="manifest base_row")]
    else:
        try:
            bases = [find_baseline(lum, source=source)]
        except InputError as exc:
            if segmentation == "colour":
                raise
            bases, first_err = [], exc
    tried = set()
    if bases and segmentation in ("colour", "auto"):
        # the colour path on the bright-below edge (or base_row) comes first
        tried.add((0, "colour"))
        try:
            return bases[0], colour(bases[0])
        except NoPileError as exc:
            if segmentation == "colour":
                raise
            first_err = exc
    if base_row is None:
        mid = lum.shape[1] / 2
        for b in find_plate_edges(lum, source=source):
            if all(abs(b.row_at(mid) - s.row_at(mid)) >= 3 for s in bases):
                bases.append(b)
        order = sorted(range(len(bases)), key=lambda i: float(bases[i].row_at(mid)))
        if (0, "colour") in tried:
            # the bright-below edge found first is the plate's top edge in most photos;
            # an edge above it may cut across the pile (a box's edge meeting the flank),
            # and the pile's top above such a line is pile-shaped too
            order = [0] + [i for i in order if i != 0]
    else:
        order = [0]
    segs = (("intensity", intensity),) if segmentation == "intensity" else (
        ("colour", colour), ("intensity", intensity))
    errors = []
    for i in order:
        for name, seg in segs:
            if (i, name) in tried:
                continue
            try:
                return bases[i], seg(bases[i])
            except (NoPileError, PileCutError) as exc:
                errors.append((name, exc))
    # the first message of the historical path, with what the colour-free one found on
    # the first edge tried: the bright-below plate edge when one was found (the plate's
    # top edge in most photos; the edges below it are the plate's front face and the
    # table, whose "spans the image width" says nothing about the pile)
    extra = next((e for _, e in errors if isinstance(e, PileCutError)), None) or next(
        (e for name, e in errors if name == "intensity"), errors[0][1] if errors else None)
    if first_err is None:
        raise extra if extra is not None else NoPileError(
            "no pile found: no plate edge with a pile on it", file=source)
    if extra is None or extra is first_err:
        raise first_err
    cls = PileCutError if isinstance(extra, PileCutError) else type(first_err)
    raise cls(f"{first_err.message}; colour-free segmentation: {extra.message}",
              file=source, field=first_err.field)


def _num(row, key, file, rown):
    val = row.get(key)
    if val is None or (isinstance(val, float) and math.isnan(val)) or str(val).strip() == "":
        return None
    try:
        out = float(val)
    except (TypeError, ValueError):
        raise InputError(f"expected a number, got {val!r}", file=file, row=rown,
                         field=key) from None
    if not (math.isfinite(out) and out > 0):
        raise InputError(f"expected a number > 0, got {val!r}", file=file, row=rown,
                         field=key)
    return out


def read_manifest(path) -> dict:
    """Read a manifest CSV into ``{image file name: {sand, grading, px_per_mm, base_row}}``.

    The scale is ``px_per_mm``, or ``ref_length_px / ref_length_mm`` (a length of known
    size measured in the photo, e.g. between two marks of the plate's scale).
    """
    import pandas as pd

    path = Path(path)
    try:
        df = pd.read_csv(path, dtype=str, keep_default_na=False)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the manifest: {exc}", file=path) from None
    if "image" not in df.columns:
        raise InputError("the manifest needs an 'image' column", file=path, field="image")
    out = {}
    for i, row in enumerate(df.to_dict("records"), start=1):
        name = str(row["image"]).strip()
        if not name:
            raise InputError("empty image name", file=path, row=i, field="image")
        scale = _num(row, "px_per_mm", path, i)
        ref_px, ref_mm = _num(row, "ref_length_px", path, i), _num(row, "ref_length_mm",
                                                                   path, i)
        if scale is None and ref_px is not None:
            if ref_mm is None:
                raise InputError("ref_length_px given without ref_length_mm", file=path,
                                 row=i, field="ref_length_mm")
            scale = ref_px / ref_mm
        out[Path(name).name] = {
            "sand": str(row.get("sand", "")).strip(),
            "grading": str(row.get("grading", "")).strip(),
            "px_per_mm": scale,
            "base_row": _num(row, "base_row", path, i),
        }
    return out


def find_images(dirs) -> list:
    """Image files in the given folders (or files), sorted by name within each folder."""
    files = []
    for d in dirs:
        d = Path(d)
        if d.is_file():
            files.append(d)
        elif d.is_dir():
            files.extend(sorted(p for p in d.iterdir()
                                if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()))
        else:
            raise InputError("no such folder or file", file=d)
    return files


def measure_folders(dirs, *, manifest=None, band=DEFAULT_BAND, sand_hue=SAND_HUE_DEG,
                    min_saturation: float = MIN_SATURATION, progress_desc="repose",
                    segmentation: str = "auto"):
    """Measure every photo in ``dirs``.

    Returns ``(measurements, failures)``: a list of :class:`PhotoMeasurement` and a list of
    ``(file, message)`` for the photos that could not be measured (and for manifest rows
    whose photo is not there).
    """
    from labkit.progress import progress

    meta = read_manifest(manifest) if manifest is not None else {}
    files = find_images(dirs)
    done, failed = [], []
    for path in progress(files, desc=progress_desc, unit="photo"):
        info = meta.get(path.name, {})
        try:
            m = measure_photo(path, band=band, base_row=info.get("base_row"),
                              px_per_mm=info.get("px_per_mm"), sand_hue=sand_hue,
                              min_saturation=min_saturation, source=path.name,
                              segmentation=segmentation)
        except LabkitError as exc:
            failed.append((str(path), str(exc)))
            continue
        done.append(PhotoMeasurement(image=str(path), result=m.result, baseline=m.baseline,
                                     px_per_mm=m.px_per_mm, result_mm=m.result_mm,
                                     meta=info))
    found = {p.name for p in files}
    for name in meta:
        if name not in found:
            failed.append((name, f"{manifest}: image {name!r} is listed but was not found in "
                                 f"the folders given"))
    return done, failed
