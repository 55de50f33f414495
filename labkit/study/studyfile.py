"""The study file: which sheets, photo folders and measurements belong to which sand.

A study is a folder with a ``study.toml`` beside the lab data it names. Paths in the file are
relative to the file's folder. The file is parsed (TOML) only at the edge
(:func:`load_study`); the library works on :class:`Study` objects built with
:meth:`Study.from_dict`, which validates every key and names the one that is wrong.

Layout of ``study.toml``::

    [study]
    name = "Five sands"
    seed = 1                      # seeds every random step (recorded in the report)
    preset = "quick"              # default DEM preset: "quick", "standard" or "paper"
    reference = "reference"       # optional folder of published values (thesis tables)

    [measurements]
    file = "repose_lab.csv"       # lab angles: sand, grading, repose_deg[, repose_sd_deg]
    repeatability_deg = 0.5       # stated lab repeatability when no repeats are given

    [model]
    calibrate = "friction"        # the parameter calibrated against the lab angles
    per = "sand"                  # "sand": one value per sand and grading; "global": one value
    bounds = [0.3, 1.0]           # search interval of the calibrated parameter
    balls_per_clump = 4           # clump resolution (0: plain balls)
    templates = 4                 # clump templates per sand
    effects = []                  # effects switched on (issue 5's registry names)
    candidates = ["rolling_resistance", "base_friction", "cohesion", "clump_balls"]
    max_effects = 1               # effects the loop adds, one at a time, where the diagnosis
                                  # names them (0: stop at the diagnosis)

    [[sand]]
    name = "Sile"
    sieve_sheet = "sheets/sieve.csv"
    sieve_samples = { uniform = "Sile uniform", well = "Sile well" }
    gs_sheet = "sheets/pycnometer.csv"
    gs_sample = "Sile"
    grain_photos = { "No.16-No.40" = "grains/Sile/No.16-No.40" }
    px_per_mm = 60.0
    pile_photos = "piles/Sile"

Examples
--------
>>> s = Study.from_dict({"study": {"name": "demo"},
...                      "sand": [{"name": "Sile", "gs_sheet": "gs.csv", "gs_sample": "Sile"}]},
...                     root="/data/demo")
>>> s.sands[0].gs_sheet
PosixPath('/data/demo/gs.csv')
>>> Study.from_dict(s.to_dict(), root="/data/demo") == s
True
"""

from __future__ import annotations

import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from labkit.errors import InputError

__all__ = ["PRESETS", "GRADINGS", "SandSpec", "ModelSpec", "Study", "load_study"]

#: DEM presets understood by the virtual repose test (issue 7): ``quick`` is a few hundred
#: grains for demos and tests, ``standard`` 500 / 1,000 grains settled to rest (the
#: precision preset, labkit.simulate.config), ``paper`` the thesis's counts (2000 uniform,
#: 1251 mixed).
PRESETS = ("quick", "standard", "paper")

#: Gradings of the thesis (sec. 5.3): uniform No.16-40 and the "well graded" mix.
GRADINGS = ("uniform", "well")

_STUDY_KEYS = {"name", "seed", "preset", "reference"}
_MEAS_KEYS = {"file", "repeatability_deg"}
_MODEL_KEYS = {"calibrate", "per", "bounds", "balls_per_clump", "templates", "effects",
               "candidates", "seeds", "model_file", "size_convention", "max_effects"}
_SAND_KEYS = {"name", "sieve_sheet", "sieve_samples", "gs_sheet", "gs_sample", "grain_photos",
              "px_per_mm", "pile_photos", "pile_px_per_mm", "pile_manifest"}


def _unknown(where: str, got: dict, allowed: set, file) -> None:
    extra = sorted(set(got) - allowed)
    if extra:
        raise InputError(f"unknown key {extra[0]!r} in [{where}]; expected one of "
                         f"{', '.join(sorted(allowed))}", file=file, field=extra[0])


def _table(d: dict, key: str, file) -> dict:
    value = d.get(key, {})
    if not isinstance(value, dict):
        raise InputError(f"[{key}] must be a table, got {type(value).__name__}", file=file,
                         field=key)
    return value


def _path(root: Path, value, field_name: str, file) -> Path | None:
    if value is None:
        return None
    if not isinstance(value, (str, Path)) or not str(value):
        raise InputError(f"expected a path (string), got {value!r}", file=file, field=field_name)
    p = Path(value)
    return p if p.is_absolute() else root / p


def _rel(root: Path, p: Path | None) -> str | None:
    if p is None:
        return None
    try:
        return p.relative_to(root).as_posix()
    except ValueError:
        return str(p)


def _number(value, field_name: str, file, *, lo=None, hi=None, integer=False):
    ok_type = int if integer else (int, float)
    if isinstance(value, bool) or not isinstance(value, ok_type):
        kind = "an integer" if integer else "a number"
        raise InputError(f"expected {kind}, got {value!r}", file=file, field=field_name)
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise InputError(f"expected a value in [{lo}, {hi}], got {value!r}", file=file,
                         field=field_name)
    return value


@dataclass(frozen=True)
class SandSpec:
    """The lab data of one sand.

    Attributes
    ----------
    name : str
        Sand name as in the measurement table (``sand`` column).
    sieve_sheet : Path or None
        Sieve sheet (CSV/XLSX, issue 2's long format) holding this sand's samples.
    sieve_samples : dict
        Grading (``uniform``/``well``) -> sample name in the sieve sheet.
    gs_sheet : Path or None
        Pycnometer sheet; ``gs_sample`` is the sample name in it.
    grain_photos : dict
        Sieve range (``No.16-No.40``) -> folder of grain photos.
    px_per_mm : float, dict or None
        Scale of the grain photos, pixels per millimetre: one value, or one per sieve range
        (a stereomicroscope is zoomed per range). See :meth:`scale`.
    pile_photos : Path or None
        Folder of side-view pile photos (angle of repose, thesis sec. 5.3).
    pile_px_per_mm : float or None
        Scale of the pile photos, pixels per millimetre (heights in mm when given).
    pile_manifest : Path or None
        Optional manifest for the pile photos (issue 4's columns).
    """

    name: str
    sieve_sheet: Path | None = None
    sieve_samples: dict = field(default_factory=dict)
    gs_sheet: Path | None = None
    gs_sample: str | None = None
    grain_photos: dict = field(default_factory=dict)
    px_per_mm: float | dict | None = None
    pile_photos: Path | None = None
    pile_px_per_mm: float | None = None
    pile_manifest: Path | None = None

    @classmethod
    def from_dict(cls, d: dict, root: Path, file=None, index: int = 0) -> SandSpec:
        """Build from one ``[[sand]]`` table; paths relative to ``root``."""
        if not isinstance(d, dict):
            raise InputError("each [[sand]] entry must be a table", file=file, row=index + 1,
                             field="sand")
        _unknown("sand", d, _SAND_KEYS, file)
        name = d.get("name")
        if not isinstance(name, str) or not name.strip():
            raise InputError("each [[sand]] needs a non-empty 'name'", file=file,
                             row=index + 1, field="name")
        samples = d.get("sieve_samples", {})
        if not isinstance(samples, dict) or not all(isinstance(v, str) for v in samples.values()):
            raise InputError("sieve_samples must map grading -> sample name (strings)",
                             file=file, row=index + 1, field="sieve_samples")
        bad = sorted(set(samples) - set(GRADINGS))
        if bad:
            raise InputError(f"unknown grading {bad[0]!r}; expected one of {', '.join(GRADINGS)}",
                             file=file, row=index + 1, field="sieve_samples")
        photos = d.get("grain_photos", {})
        if not isinstance(photos, dict):
            raise InputError("grain_photos must map sieve range -> folder", file=file,
                             row=index + 1, field="grain_photos")
        px = d.get("px_per_mm")
        if isinstance(px, dict):
            bad = sorted(set(px) - set(photos))
            if bad:
                raise InputError(f"px_per_mm names sieve range {bad[0]!r}, which has no "
                                 "grain_photos", file=file, row=index + 1, field="px_per_mm")
            px = {str(k): float(_number(v, f"px_per_mm.{k}", file, lo=1e-6))
                  for k, v in px.items()}
        elif px is not None:
            px = float(_number(px, "px_per_mm", file, lo=1e-6))
        ppx = d.get("pile_px_per_mm")
        if ppx is not None:
            ppx = float(_number(ppx, "pile_px_per_mm", file, lo=1e-6))
        gs_sample = d.get("gs_sample", name if d.get("gs_sheet") else None)
        return cls(
            name=name.strip(),
            sieve_sheet=_path(root, d.get("sieve_sheet"), "sieve_sheet", file),
            sieve_samples=dict(samples),
            gs_sheet=_path(root, d.get("gs_sheet"), "gs_sheet", file),
            gs_sample=gs_sample,
            grain_photos={str(k): _path(root, v, f"grain_photos.{k}", file)
                          for k, v in photos.items()},
            px_per_mm=px,
            pile_photos=_path(root, d.get("pile_photos"), "pile_photos", file),
            pile_px_per_mm=ppx,
            pile_manifest=_path(root, d.get("pile_manifest"), "pile_manifest", file),
        )

    def scale(self, sieve_range: str) -> float | None:
        """Pixels per mm of the photos of ``sieve_range`` (None: the photos' own)."""
        if isinstance(self.px_per_mm, dict):
            return self.px_per_mm.get(sieve_range)
        return self.px_per_mm

    def to_dict(self, root: Path) -> dict:
        """The ``[[sand]]`` table, paths relative to ``root``; ``None`` entries dropped."""
        out = {
            "name": self.name,
            "sieve_sheet": _rel(root, self.sieve_sheet),
            "sieve_samples": dict(self.sieve_samples),
            "gs_sheet": _rel(root, self.gs_sheet),
            "gs_sample": self.gs_sample,
            "grain_photos": {k: _rel(root, v) for k, v in self.grain_photos.items()},
            "px_per_mm": (dict(self.px_per_mm) if isinstance(self.px_per_mm, dict)
                          else self.px_per_mm),
            "pile_photos": _rel(root, self.pile_photos),
            "pile_px_per_mm": self.pile_px_per_mm,
            "pile_manifest": _rel(root, self.pile_manifest),
        }
        return {k: v for k, v in out.items() if v not in (None, {}, [])}


@dataclass(frozen=True)
class ModelSpec:
    """The DEM model of the study and what is calibrated.

    Attributes
    ----------
    calibrate : str
        Parameter calibrated against the lab angles (``friction``: interparticle sliding
        friction coefficient, as in thesis Tables 8.2/8.3).
    per : str
        ``sand`` (one value per sand and grading, the thesis's way) or ``global``.
    bounds : tuple of float
        Search interval of the calibrated parameter.
    balls_per_clump : int
        Balls per clump (0 means plain balls; the thesis used 4).
    templates : int
        Clump templates per sand drawn from the measured grains.
    effects : tuple of str
        Effects switched on in the model (names of the DEM effect registry).
    candidates : tuple of str
        Effects the diagnosis tries.
    seeds : int or None
        DEM seeds per run (``None``: the preset's choice).
    size_convention : {"radius", "diameter"}
        How a sieve opening becomes a model grain size: ``radius`` is the thesis's
        convention (sec. 7.4: openings used as radii, 0.42-1.19 mm for No.16-40), which also
        keeps the quick preset's time step stable; ``diameter`` is the physical reading.
    model_file : Path or None
        A model TOML in issue 8's format; when given it is used as is.
    max_effects : int
        Most effects the study's loop adds, one at a time, each where the diagnosis names
        it (:mod:`labkit.study.loop`); 0 stops at the diagnosis.
    """

    calibrate: str = "friction"
    per: str = "sand"
    bounds: tuple = (0.3, 1.0)
    balls_per_clump: int = 4
    templates: int = 4
    effects: tuple = ()
    candidates: tuple = ("rolling_resistance", "base_friction", "cohesion", "clump_balls")
    seeds: int | None = None
    size_convention: str = "radius"
    model_file: Path | None = None
    max_effects: int = 1

    @classmethod
    def from_dict(cls, d: dict, root: Path, file=None) -> ModelSpec:
        """Build from the ``[model]`` table."""
        _unknown("model", d, _MODEL_KEYS, file)
        kw = {}
        if "calibrate" in d:
            if not isinstance(d["calibrate"], str) or not d["calibrate"]:
                raise InputError("expected a parameter name", file=file, field="calibrate")
            kw["calibrate"] = d["calibrate"]
        if "per" in d:
            if d["per"] not in ("sand", "global"):
                raise InputError(f"expected 'sand' or 'global', got {d['per']!r}", file=file,
                                 field="per")
            kw["per"] = d["per"]
        if "bounds" in d:
            b = d["bounds"]
            if (not isinstance(b, list) or len(b) != 2
                    or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                               for x in b) or not b[0] < b[1]):
                raise InputError(f"expected [low, high] with low < high, got {b!r}", file=file,
                                 field="bounds")
            kw["bounds"] = (float(b[0]), float(b[1]))
        if "balls_per_clump" in d:
            kw["balls_per_clump"] = _number(d["balls_per_clump"], "balls_per_clump", file,
                                            lo=0, hi=64, integer=True)
        if "templates" in d:
            kw["templates"] = _number(d["templates"], "templates", file, lo=1, hi=100,
                                      integer=True)
        if "seeds" in d:
            kw["seeds"] = _number(d["seeds"], "seeds", file, lo=1, hi=100, integer=True)
        if "max_effects" in d:
            kw["max_effects"] = _number(d["max_effects"], "max_effects", file, lo=0, hi=10,
                                        integer=True)
        for key in ("effects", "candidates"):
            if key in d:
                v = d[key]
                if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
                    raise InputError("expected a list of effect names", file=file, field=key)
                kw[key] = tuple(v)
        if "size_convention" in d:
            if d["size_convention"] not in ("radius", "diameter"):
                raise InputError(f"expected 'radius' or 'diameter', got "
                                 f"{d['size_convention']!r}", file=file,
                                 field="size_convention")
            kw["size_convention"] = d["size_convention"]
        if "model_file" in d:
            kw["model_file"] = _path(root, d["model_file"], "model_file", file)
        return cls(**kw)

    def to_dict(self, root: Path) -> dict:
        """The ``[model]`` table."""
        out = dataclasses.asdict(self)
        out["bounds"] = list(self.bounds)
        out["effects"] = list(self.effects)
        out["candidates"] = list(self.candidates)
        out["model_file"] = _rel(root, self.model_file)
        return {k: v for k, v in out.items() if v is not None}


@dataclass(frozen=True)
class Study:
    """A whole study: its sands, the lab angles and the model.

    Attributes
    ----------
    root : Path
        Folder of the study file; relative paths are resolved against it.
    name : str
    seed : int
        Seed of every random step (DEM packing, clump orientation); recorded in the report.
    preset : str
        Default DEM preset (``quick``, ``standard`` or ``paper``); the CLI's ``--preset``
        overrides it.
    sands : tuple of SandSpec
    measurements : Path or None
        Lab angle table (CSV): ``sand, grading, repose_deg`` and optional
        ``repose_sd_deg`` plus any condition columns.
    repeatability_deg : float
        Lab repeatability used as the measurement uncertainty when a row has none (deg).
    model : ModelSpec
    reference : Path or None
        Folder of published values (files named as in the thesis reference set:
        ``specific_gravity.csv``, ``shape_parameters.csv``, ``repose_lab.csv``,
        ``repose_pfc2d_clumps.csv``, ``calibrated_friction_pfc2d.csv``); shown beside ours.
    """

    root: Path
    name: str = "study"
    seed: int = 1
    preset: str = "quick"
    sands: tuple = ()
    measurements: Path | None = None
    repeatability_deg: float = 0.5
    model: ModelSpec = field(default_factory=ModelSpec)
    reference: Path | None = None
    file: Path | None = field(default=None, compare=False)

    @classmethod
    def from_dict(cls, d: dict, root, file=None) -> Study:
        """Build and validate a study from the parsed TOML (a dict).

        Raises
        ------
        InputError
            Unknown keys, wrong types, duplicated sand names, no sand at all.
        """
        root = Path(root)
        if not isinstance(d, dict):
            raise InputError("the study file must be a table", file=file)
        _unknown("top level", d, {"study", "measurements", "model", "sand"}, file)
        st = _table(d, "study", file)
        _unknown("study", st, _STUDY_KEYS, file)
        meas = _table(d, "measurements", file)
        _unknown("measurements", meas, _MEAS_KEYS, file)
        sands_raw = d.get("sand", [])
        if not isinstance(sands_raw, list) or not sands_raw:
            raise InputError("the study needs at least one [[sand]] table", file=file,
                             field="sand")
        sands = tuple(SandSpec.from_dict(s, root, file, i) for i, s in enumerate(sands_raw))
        names = [s.name for s in sands]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"sand {dup[0]!r} is listed twice", file=file, field="name")
        preset = st.get("preset", "quick")
        if preset not in PRESETS:
            raise InputError(f"expected one of {', '.join(PRESETS)}, got {preset!r}", file=file,
                             field="preset")
        name = st.get("name", root.name or "study")
        if not isinstance(name, str):
            raise InputError(f"expected a string, got {name!r}", file=file, field="name")
        rep = float(_number(meas.get("repeatability_deg", 0.5), "repeatability_deg", file,
                            lo=0.0, hi=20.0))
        return cls(
            root=root,
            name=name,
            seed=_number(st.get("seed", 1), "seed", file, lo=0, integer=True),
            preset=preset,
            sands=sands,
            measurements=_path(root, meas.get("file"), "file", file),
            repeatability_deg=rep,
            model=ModelSpec.from_dict(_table(d, "model", file), root, file),
            reference=_path(root, st.get("reference"), "reference", file),
            file=None if file is None else Path(file),
        )

    def to_dict(self) -> dict:
        """The study as a TOML-shaped dict (paths relative to :attr:`root`)."""
        study = {"name": self.name, "seed": self.seed, "preset": self.preset}
        if self.reference is not None:
            study["reference"] = _rel(self.root, self.reference)
        meas = {"repeatability_deg": self.repeatability_deg}
        if self.measurements is not None:
            meas["file"] = _rel(self.root, self.measurements)
        return {"study": study, "measurements": meas, "model": self.model.to_dict(self.root),
                "sand": [s.to_dict(self.root) for s in self.sands]}

    def sand(self, name: str) -> SandSpec:
        """The sand called ``name``."""
        for s in self.sands:
            if s.name == name:
                return s
        raise KeyError(name)


def load_study(path) -> Study:
    """Read a study from a ``study.toml`` file, or from a folder holding one.

    Raises
    ------
    InputError
        Missing file, TOML syntax error (with its line), or invalid content.
    """
    path = Path(path)
    if path.is_dir():
        path = path / "study.toml"
    if not path.is_file():
        raise InputError("no study file (expected study.toml in the folder)", file=path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML: {exc}", file=path) from None
    except UnicodeDecodeError:
        raise InputError("not a UTF-8 text file", file=path) from None
    return Study.from_dict(data, root=path.parent.resolve(), file=path)
