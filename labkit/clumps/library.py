"""The clump library file: read, write, validate.

Format (``docs/formats.md``, section "Clump library"; read by :func:`dem.load_clump_library`)::

    {"format": "dem-clump-library", "version": 1,
     "normalisation": {"area": 1.0, "centroid": [0, 0], "inertia": "sphere", ...},
     "generator": {...},
     "libraries": {"<sample>": {"templates": [
         {"name": "grain_001", "disks": [[x, y, r], ...], "weight": 0.4,
          "volume": 0.61, "unit_volume_scale": 1.18,
          "source": {"roundness": ..., "sphericity": ..., "image": ..., "grain": ...},
          "fidelity": {"iou": ..., "roundness": ..., "sphericity": ..., "n_balls": ...}}],
         ...}}}

Every template's disks are in the grain's own frame: the union of the disks (the clump's
silhouette) has unit area and its centroid at the origin. ``volume`` is the template's
volume under the DEM's mass convention named in ``normalisation.inertia`` (the union of the
member spheres for ``"sphere"``, the silhouette area for ``"disk"``), and
``unit_volume_scale = volume ** (-1/3)`` (sphere) or ``volume ** (-1/2)`` (disk) is the length
factor that gives the template unit volume. ``weight`` is the share of the sample's grains
the template stands for (weights of a sample sum to 1).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from labkit.clumps.disks import union_area_centroid
from labkit.clumps.mass import INERTIA_CONVENTIONS, clump_volume
from labkit.errors import InputError
from labkit.fileio import write_json

__all__ = ["FORMAT", "VERSION", "AREA_TOLERANCE", "ClumpTemplate", "make_template",
           "library_document", "write_library", "read_library", "validate_library"]

FORMAT = "dem-clump-library"
VERSION = 1
#: Relative tolerance on the unit area and on the centroid (as a fraction of sqrt(area)).
AREA_TOLERANCE = 1e-6


@dataclass(frozen=True, eq=False)
class ClumpTemplate:
    """One clump template of a library (unit silhouette area, centroid at the origin).

    Attributes
    ----------
    name : str
    disks : numpy.ndarray, shape (n, 3)
        ``[x, y, r]`` of the members, dimensionless (unit silhouette area).
    weight : float
        Share of the sample's grains this template represents.
    volume : float
        Volume at unit area under the library's mass convention.
    source : dict
        The grain it was made from (``roundness``, ``sphericity``, ``image``, ``grain``, ...).
    fidelity : dict
        ``iou``, ``roundness``, ``sphericity``, ``n_balls``, errors, ``curve``.
    """

    name: str
    disks: np.ndarray
    weight: float = 1.0
    volume: float = float("nan")
    source: dict = field(default_factory=dict)
    fidelity: dict = field(default_factory=dict)

    @property
    def n_balls(self) -> int:
        """Number of member disks."""
        return len(self.disks)

    def unit_volume_scale(self, inertia: str = "sphere") -> float:
        """Length factor giving the template unit volume under ``inertia``."""
        return float(self.volume ** (-1.0 / (3.0 if inertia == "sphere" else 2.0)))

    def to_dict(self, inertia: str = "sphere") -> dict:
        """The template's JSON object."""
        return {"name": self.name, "disks": np.round(self.disks, 12).tolist(),
                "weight": float(self.weight), "volume": float(self.volume),
                "unit_volume_scale": self.unit_volume_scale(inertia),
                "source": dict(self.source), "fidelity": dict(self.fidelity)}


def make_template(name: str, disks, *, weight: float = 1.0, source: dict | None = None,
                  fidelity: dict | None = None, inertia: str = "sphere") -> ClumpTemplate:
    """A template from normalised disks, with its volume under the DEM's convention."""
    d = np.asarray(disks, dtype=float).reshape(-1, 3)
    return ClumpTemplate(name=str(name), disks=d, weight=float(weight),
                         volume=clump_volume(d, inertia), source=dict(source or {}),
                         fidelity=dict(fidelity or {}))


def library_document(libraries: dict, *, inertia: str = "sphere",
                     generator: dict | None = None, samples: dict | None = None) -> dict:
    """The JSON document of a library.

    Parameters
    ----------
    libraries : dict
        ``sample -> list[ClumpTemplate]``.
    inertia : {"sphere", "disk"}
        Mass convention the volumes were computed under.
    generator : dict, optional
        Method and parameters (provenance).
    samples : dict, optional
        ``sample -> dict`` of per-sample metadata (source file, grain count, means).
    """
    if inertia not in INERTIA_CONVENTIONS:
        raise InputError(f"inertia must be one of {INERTIA_CONVENTIONS}", field="inertia")
    libs = {}
    for name, templates in libraries.items():
        entry = dict((samples or {}).get(name, {}))
        entry["templates"] = [t.to_dict(inertia) for t in templates]
        libs[str(name)] = entry
    return {
        "format": FORMAT, "version": VERSION,
        "normalisation": {
            "area": 1.0, "centroid": [0.0, 0.0], "inertia": inertia,
            "frame": "grain's own frame: x right, y up, centroid of the clump silhouette at "
                     "the origin, orientation as photographed",
            "scale_to_ball": ("s = (4/3 pi r^3 / volume)^(1/3) gives the mass of a sphere of "
                              "radius r" if inertia == "sphere" else
                              "s = sqrt(pi r^2 / volume) gives the mass of a disk of radius r"),
        },
        "generator": dict(generator or {}),
        "libraries": libs,
    }


def write_library(path, libraries: dict, **kwargs) -> Path:
    """Write a library atomically (see :func:`library_document` for the arguments).

    The document is validated before it is written.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> r = 1 / np.sqrt(np.pi)                       # one disk of unit area
    >>> t = make_template("disc", [[0.0, 0.0, r]], source={"roundness": 1.0})
    >>> p = write_library(pathlib.Path(tempfile.mkdtemp()) / "clumps.json", {"demo": [t]})
    >>> lib = read_library(p)
    >>> list(lib), lib["demo"][0].n_balls, round(lib["demo"][0].volume, 4)  # 4/3 pi r^3
    (['demo'], 1, 0.7523)
    """
    doc = library_document(libraries, **kwargs)
    validate_library(doc, file=path)
    return write_json(path, doc, indent=1)


def _bad(msg, file, field, row=None):
    return InputError(msg, file=file, field=field, row=row)


def validate_library(doc, file=None) -> dict[str, list[ClumpTemplate]]:
    """Check a library document and return its templates, ``sample -> [ClumpTemplate]``.

    Raises
    ------
    InputError
        Naming the file, the template (row: its 1-based position in the sample) and the field.
    """
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise _bad(f"expected 'format': '{FORMAT}'", file, "format")
    if doc.get("version") != VERSION:
        raise _bad(f"expected version {VERSION}, got {doc.get('version')!r}", file, "version")
    norm = doc.get("normalisation", {})
    inertia = norm.get("inertia", "sphere") if isinstance(norm, dict) else "sphere"
    if inertia not in INERTIA_CONVENTIONS:
        raise _bad(f"normalisation.inertia must be one of {INERTIA_CONVENTIONS}, got "
                   f"{inertia!r}", file, "normalisation")
    libs = doc.get("libraries")
    if not isinstance(libs, dict) or not libs:
        raise _bad("expected a non-empty object 'libraries' of samples", file, "libraries")
    out: dict[str, list[ClumpTemplate]] = {}
    for sample, lib in libs.items():
        where = f"libraries.{sample}.templates"
        templates = lib.get("templates") if isinstance(lib, dict) else None
        if not isinstance(templates, list) or not templates:
            raise _bad("expected a non-empty list of templates", file, where)
        got = []
        for i, t in enumerate(templates, start=1):
            if not isinstance(t, dict):
                raise _bad("expected a template object", file, where, i)
            try:
                d = np.asarray(t["disks"], dtype=float)
            except (KeyError, TypeError, ValueError):
                raise _bad("expected 'disks': [[x, y, r], ...] of numbers", file,
                           f"{where}.disks", i) from None
            if d.ndim != 2 or d.shape[1] != 3 or len(d) == 0 or not np.isfinite(d).all():
                raise _bad(f"expected 'disks' of shape (n, 3), got {d.shape}", file,
                           f"{where}.disks", i)
            if (d[:, 2] <= 0).any():
                raise _bad("disk radii must be > 0", file, f"{where}.disks", i)
            area, c = union_area_centroid(d)
            if abs(area - 1.0) > 1e3 * AREA_TOLERANCE or np.hypot(*c) > 1e3 * AREA_TOLERANCE:
                raise _bad(f"silhouette must have unit area and its centroid at the origin "
                           f"(area {area:.6g}, centroid {c.round(6).tolist()})", file,
                           f"{where}.disks", i)
            weight = t.get("weight", 1.0)
            volume = t.get("volume")
            if not isinstance(weight, (int, float)) or not math.isfinite(weight) or weight < 0:
                raise _bad(f"weight must be a number >= 0, got {weight!r}", file,
                           f"{where}.weight", i)
            if volume is None:
                volume = clump_volume(d, inertia)
            if not isinstance(volume, (int, float)) or not volume > 0:
                raise _bad(f"volume must be a number > 0, got {volume!r}", file,
                           f"{where}.volume", i)
            for key in ("source", "fidelity"):
                if not isinstance(t.get(key, {}), dict):
                    raise _bad(f"'{key}' must be an object", file, f"{where}.{key}", i)
            got.append(ClumpTemplate(name=str(t.get("name", f"template_{i}")), disks=d,
                                     weight=float(weight), volume=float(volume),
                                     source=dict(t.get("source", {})),
                                     fidelity=dict(t.get("fidelity", {}))))
        if sum(t.weight for t in got) <= 0:
            raise _bad("template weights sum to zero", file, f"{where}.weight")
        out[str(sample)] = got
    return out


def read_library(path, sample: str | None = None):
    """Read a clump library.

    Parameters
    ----------
    path : str or Path
    sample : str, optional
        Return only this sample's templates (a list); by default a dict of every sample.

    Returns
    -------
    dict[str, list[ClumpTemplate]] or list[ClumpTemplate]

    Raises
    ------
    InputError
        Unreadable file, bad field (named), or a sample not in the file.
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"cannot read a JSON clump library ({exc})", file=path) from None
    libs = validate_library(doc, file=path)
    if sample is None:
        return libs
    if sample not in libs:
        raise InputError(f"no sample {sample!r} (have: {', '.join(libs)})", file=path,
                         field="libraries")
    return libs[sample]


def library_inertia(path_or_doc) -> str:
    """The mass convention a library's volumes were computed under."""
    doc = path_or_doc
    if not isinstance(doc, dict):
        doc = json.loads(Path(doc).read_text(encoding="utf-8"))
    return doc.get("normalisation", {}).get("inertia", "sphere")
