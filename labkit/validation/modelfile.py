"""The model file (TOML): the DEM test set-up, the effects that are on, the parameters
calibrated against the measurements, and the candidate effects the diagnosis tries.

Layout (every key optional except where said)::

    seeds = [1, 2]                 # DEM seeds run for every row (recorded in outputs)

    [setup]                        # configuration of the virtual test (dotted names of
    preset = "quick"               # labkit.simulate.ReposeConfig; tables nest)
    friction = 0.5

    [effects.rolling_resistance]   # effects that are on, with their parameters
    mu_r = 0.1

    [conditions]                   # measurement column -> configuration name
    columns = { sand = "sand", grading = "grading", drop_height_mm = "drop_height_mm" }
    [conditions.lookup.base_material.glass]   # label of a column -> configuration values
    base_friction = 0.2

    [[calibrate]]                  # free parameters (required: name)
    name = "friction"              # dotted configuration name
    per = "sand"                   # one value per label of this column (omit: global)
    start = 0.5
    step = 0.05                    # finite-difference step for the sensitivities
    lower = 0.05
    upper = 1.5

    [[candidates]]                 # effects the diagnosis may propose (required: name, param)
    name = "rolling_resistance"
    param = "effects.rolling_resistance.mu_r"
    off = 0.0                      # value equivalent to the effect being absent
    probe = 0.1                    # strength of the "switched on a little" runs
    lower = 0.0
    upper = 1.0
    separate_by = ["balls_per_clump"]   # conditions that set it apart from look-alikes

Library functions take :class:`ModelFile` objects; TOML is read and written only by
:func:`read_model` and :func:`write_model`.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

from labkit.errors import InputError

__all__ = ["FreeParameter", "Candidate", "ModelFile", "read_model", "write_model",
           "flatten", "unflatten", "to_toml"]


@dataclass(frozen=True)
class FreeParameter:
    """A configuration value calibrated against the measurements.

    ``per`` names a measurement column: one value per label of that column (e.g. one
    friction per sand); ``None`` is one global value. ``start`` is one number, or for a
    per-column parameter a table label -> number (labels not listed start at the mean).
    """

    name: str
    start: float | dict
    step: float
    lower: float = -math.inf
    upper: float = math.inf
    per: str | None = None

    @classmethod
    def from_dict(cls, d: dict, *, source=None, where="calibrate") -> FreeParameter:
        _keys(d, {"name", "start", "step", "lower", "upper", "per"}, source, where)
        name = _str(d, "name", source, where)
        per = d.get("per")
        if per is not None and not isinstance(per, str):
            raise InputError(f"{where}: 'per' must be a column name", file=source,
                             field=f"{where}.per")
        raw = d.get("start")
        if isinstance(raw, dict) and per is not None:
            start = {str(k): _num(raw, k, source, f"{where}.start", default=None) for k in raw}
            if not start:
                raise InputError(f"{where}: empty 'start' table", file=source,
                                 field=f"{where}.start")
            values = list(start.values())
        else:
            start = _num(d, "start", source, where, default=None)
            if start is None:
                raise InputError(f"{where}: '{name}' needs a 'start' value (a number, or a "
                                 "table label -> number with 'per')", file=source,
                                 field=f"{where}.start")
            values = [start]
        step = _num(d, "step", source, where,
                    default=max(abs(sum(values) / len(values)) * 0.1, 1e-3))
        if step <= 0:
            raise InputError(f"{where}: 'step' must be > 0, got {step}", file=source,
                             field=f"{where}.step")
        lo = _num(d, "lower", source, where, default=-math.inf)
        hi = _num(d, "upper", source, where, default=math.inf)
        for v in values:
            if not lo <= v <= hi:
                raise InputError(f"{where}: start {v} outside [{lo}, {hi}] for '{name}'",
                                 file=source, field=f"{where}.start")
        return cls(name=name, start=start, step=step, lower=lo, upper=hi, per=per)

    def start_for(self, label) -> float:
        """Starting value at ``label`` (per-column parameters) or the global start."""
        if isinstance(self.start, dict):
            if label is not None and str(label) in self.start:
                return float(self.start[str(label)])
            return float(sum(self.start.values()) / len(self.start))
        return float(self.start)

    def to_dict(self) -> dict:
        start = dict(self.start) if isinstance(self.start, dict) else self.start
        out = {"name": self.name, "start": start, "step": self.step}
        if math.isfinite(self.lower):
            out["lower"] = self.lower
        if math.isfinite(self.upper):
            out["upper"] = self.upper
        if self.per is not None:
            out["per"] = self.per
        return out


@dataclass(frozen=True)
class Candidate:
    """An effect the diagnosis may propose: one configuration value ``param`` whose
    ``off`` value is the model without the effect (a number, or the dotted name of the
    parameter whose value it equals when absent, e.g. ``base_friction`` off = ``friction``);
    its signature is measured by runs at ``probe``."""

    name: str
    param: str
    probe: float
    off: float | str = 0.0
    lower: float = -math.inf
    upper: float = math.inf
    per: str | None = None
    separate_by: tuple[str, ...] = ()
    enable: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, d: dict, *, source=None, where="candidates") -> Candidate:
        _keys(d, {"name", "param", "probe", "off", "lower", "upper", "per", "separate_by",
                  "enable"}, source, where)
        name = _str(d, "name", source, where)
        param = _str(d, "param", source, where)
        off = d.get("off", 0.0)
        if not isinstance(off, str):
            off = _num(d, "off", source, where, default=0.0)
        probe = _num(d, "probe", source, where, default=None)
        if probe is None or probe == off:
            raise InputError(f"{where}: '{name}' needs a 'probe' different from off={off}",
                             file=source, field=f"{where}.probe")
        lo = _num(d, "lower", source, where, default=-math.inf)
        hi = _num(d, "upper", source, where, default=math.inf)
        sep = d.get("separate_by", ())
        if isinstance(sep, str):
            sep = (sep,)
        enable = d.get("enable", {})
        if not isinstance(enable, dict):
            raise InputError(f"{where}: 'enable' must be a table", file=source,
                             field=f"{where}.enable")
        return cls(name=name, param=param, probe=probe, off=off, lower=lo, upper=hi,
                   per=d.get("per"), separate_by=tuple(str(s) for s in sep),
                   enable=flatten(enable))

    def to_dict(self) -> dict:
        out = {"name": self.name, "param": self.param, "off": self.off, "probe": self.probe}
        if math.isfinite(self.lower):
            out["lower"] = self.lower
        if math.isfinite(self.upper):
            out["upper"] = self.upper
        if self.per is not None:
            out["per"] = self.per
        if self.separate_by:
            out["separate_by"] = list(self.separate_by)
        if self.enable:
            out["enable"] = dict(self.enable)
        return out


@dataclass(frozen=True)
class ModelFile:
    """Parsed model file (see the module docstring).

    Examples
    --------
    >>> m = ModelFile.from_dict({"setup": {"friction": 0.5},
    ...     "calibrate": [{"name": "friction", "start": 0.5, "step": 0.05}],
    ...     "candidates": [{"name": "rr", "param": "effects.rolling_resistance.mu_r",
    ...                     "probe": 0.1}]})
    >>> m2 = m.with_effect("rr", start=0.2)
    >>> m2.effects, [p.name for p in m2.calibrate], [c.name for c in m2.candidates]
    ({'rolling_resistance': {'mu_r': 0.2}}, ['friction', 'effects.rolling_resistance.mu_r'], [])
    >>> ModelFile.from_dict(m2.to_dict()) == m2
    True
    """

    setup: dict = field(default_factory=dict)
    effects: dict = field(default_factory=dict)
    columns: dict = field(default_factory=dict)
    lookup: dict = field(default_factory=dict)
    calibrate: tuple[FreeParameter, ...] = ()
    candidates: tuple[Candidate, ...] = ()
    seeds: tuple[int, ...] = (0,)
    added: tuple[str, ...] = ()
    source: str = "<memory>"

    @classmethod
    def from_dict(cls, d: dict, *, source="<memory>") -> ModelFile:
        src = str(source)
        _keys(d, {"setup", "effects", "conditions", "calibrate", "candidates", "seeds",
                  "added"}, src, "model")
        setup = d.get("setup", {})
        effects = d.get("effects", {})
        for key, val in (("setup", setup), ("effects", effects)):
            if not isinstance(val, dict):
                raise InputError(f"'{key}' must be a table", file=src, field=key)
        for name, params in effects.items():
            if not isinstance(params, dict):
                raise InputError(f"effects.{name} must be a table of parameters", file=src,
                                 field=f"effects.{name}")
        cond = d.get("conditions", {})
        if not isinstance(cond, dict):
            raise InputError("'conditions' must be a table", file=src, field="conditions")
        _keys(cond, {"columns", "lookup"}, src, "conditions")
        columns = dict(cond.get("columns", {}))
        lookup = {}
        for col, table in dict(cond.get("lookup", {})).items():
            if not isinstance(table, dict):
                raise InputError("lookup tables map a label to configuration values",
                                 file=src, field=f"conditions.lookup.{col}")
            lookup[col] = {str(lab): flatten(v) for lab, v in table.items()}
        cal = d.get("calibrate", [])
        cand = d.get("candidates", [])
        if not isinstance(cal, list) or not isinstance(cand, list):
            raise InputError("'calibrate' and 'candidates' are arrays of tables "
                             "([[calibrate]], [[candidates]])", file=src, field="calibrate")
        free = tuple(FreeParameter.from_dict(x, source=src, where=f"calibrate[{i}]")
                     for i, x in enumerate(cal))
        cands = tuple(Candidate.from_dict(x, source=src, where=f"candidates[{i}]")
                      for i, x in enumerate(cand))
        names = [p.name for p in free]
        if len(set(names)) != len(names):
            raise InputError("a parameter is listed twice under [[calibrate]]", file=src,
                             field="calibrate")
        cnames = [c.name for c in cands]
        if len(set(cnames)) != len(cnames):
            raise InputError("a candidate is listed twice under [[candidates]]", file=src,
                             field="candidates")
        seeds = d.get("seeds", [0])
        if (not isinstance(seeds, list) or not seeds
                or not all(isinstance(s, int) and s >= 0 for s in seeds)):
            raise InputError(f"'seeds' must be a list of integers >= 0, got {seeds!r}",
                             file=src, field="seeds")
        return cls(setup=setup, effects={k: dict(v) for k, v in effects.items()},
                   columns=columns, lookup=lookup, calibrate=free, candidates=cands,
                   seeds=tuple(seeds), added=tuple(d.get("added", ())), source=src)

    def to_dict(self) -> dict:
        out = {"seeds": list(self.seeds), "setup": self.setup, "effects": self.effects}
        cond = {}
        if self.columns:
            cond["columns"] = dict(self.columns)
        if self.lookup:
            cond["lookup"] = {c: {lab: unflatten(v) for lab, v in t.items()}
                              for c, t in self.lookup.items()}
        if cond:
            out["conditions"] = cond
        out["calibrate"] = [p.to_dict() for p in self.calibrate]
        out["candidates"] = [c.to_dict() for c in self.candidates]
        if self.added:
            out["added"] = list(self.added)
        return out

    def candidate(self, name: str) -> Candidate:
        """The candidate called ``name`` (InputError listing the known ones otherwise)."""
        for c in self.candidates:
            if c.name == name:
                return c
        raise InputError(f"no candidate effect '{name}' in the model file; known: "
                         f"{[c.name for c in self.candidates]}", file=self.source,
                         field="candidates")

    def with_effect(self, name: str, start=None) -> ModelFile:
        """Switch candidate ``name`` on and make its strength a calibrated parameter.

        ``start`` (a number, or a dict label -> number for a per-column candidate) is the
        starting strength; the probe strength otherwise.
        """
        c = self.candidate(name)

        def clip(v):
            return min(max(float(v), c.lower), c.upper)

        if isinstance(start, dict):
            table = {str(k): clip(v) for k, v in start.items()
                     if v is not None and math.isfinite(v)}
            s0 = sum(table.values()) / len(table) if table else clip(c.probe)
            first = table if (table and c.per is not None) else s0
        else:
            s0 = clip(c.probe if start is None or not math.isfinite(start) else start)
            first = s0
        flat_eff = flatten({"effects": self.effects})
        flat_eff.update({k: v for k, v in c.enable.items() if k.startswith("effects.")})
        setup = flatten(self.setup)
        setup.update({k: v for k, v in c.enable.items() if not k.startswith("effects.")})
        if c.param.startswith("effects."):
            flat_eff[c.param] = s0
        else:
            setup[c.param] = s0
        step = abs(c.probe - c.off) / 2.0 if not isinstance(c.off, str) else \
            max(abs(c.probe) * 0.2, 1e-3)
        free = FreeParameter(name=c.param, start=first, step=step, lower=c.lower,
                             upper=c.upper, per=c.per)
        return replace(self, setup=unflatten(setup),
                       effects=unflatten(flat_eff).get("effects", {}),
                       calibrate=self.calibrate + (free,),
                       candidates=tuple(x for x in self.candidates if x.name != name),
                       added=self.added + (name,))

    def start_values(self) -> dict:
        """The calibrated parameters' starts, as :meth:`with_start` takes them (name ->
        number, or name -> {label: number})."""
        return {p.name: (dict(p.start) if isinstance(p.start, dict) else float(p.start))
                for p in self.calibrate}

    def with_start(self, values: dict) -> ModelFile:
        """A copy whose calibrated parameters start at ``values`` (name -> number, or
        name -> {label: number} for per-column parameters)."""
        def clip(p, v):
            if isinstance(v, dict):
                return {str(k): min(max(float(x), p.lower), p.upper) for k, x in v.items()}
            return min(max(float(v), p.lower), p.upper)

        cal = tuple(replace(p, start=clip(p, values[p.name])) if p.name in values else p
                    for p in self.calibrate)
        # an added effect's value in [effects] follows its calibrated start (a model file
        # written after a fit shows the fitted strength there, not the probe)
        flat_eff = flatten({"effects": self.effects})
        moved = False
        for p in cal:
            if p.name in values and p.name in flat_eff and not isinstance(p.start, dict):
                flat_eff[p.name] = p.start
                moved = True
        if moved:
            return replace(self, calibrate=cal,
                           effects=unflatten(flat_eff).get("effects", {}))
        return replace(self, calibrate=cal)

    def fixed_config(self) -> dict:
        """Flat dotted configuration shared by every row (set-up plus effects)."""
        flat = flatten(self.setup)
        flat.update(flatten({"effects": self.effects}))
        return flat

    def row_config(self, row: dict) -> dict:
        """Flat configuration values a measurement row contributes (columns + lookups).

        Raises InputError for a label that a lookup table does not know.
        """
        out = {}
        for col, target in self.columns.items():
            if col in row:
                out[str(target)] = _plain(row[col])
        for col, table in self.lookup.items():
            if col not in row:
                continue
            lab = str(row[col])
            if lab not in table:
                raise InputError(f"label '{lab}' of column '{col}' is not in the model's "
                                 f"conditions.lookup.{col} (known: {sorted(table)})",
                                 file=self.source, field=f"conditions.lookup.{col}")
            out.update(table[lab])
        return out


def _plain(v):
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and v.is_integer() and abs(v) < 2**31:
        return v
    return v


def flatten(d: dict, prefix: str = "") -> dict:
    """Nested tables to dotted names.

    >>> flatten({"a": {"b": 1, "c": {"d": 2}}, "e": 3})
    {'a.b': 1, 'a.c.d': 2, 'e': 3}
    """
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten(v, key + "."))
        else:
            out[key] = v
    return out


def unflatten(flat: dict) -> dict:
    """Dotted names to nested tables (inverse of :func:`flatten`).

    >>> unflatten({"a.b": 1, "a.c.d": 2, "e": 3})
    {'a': {'b': 1, 'c': {'d': 2}}, 'e': 3}
    """
    out: dict = {}
    for key, v in flat.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = v
    return out


def read_model(path) -> ModelFile:
    """Read a model TOML file (InputError naming the file and key on bad content)."""
    path = Path(path)
    if not path.is_file():
        raise InputError("file not found", file=path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"not valid TOML ({exc})", file=path) from None
    return ModelFile.from_dict(data, source=path)


def write_model(model: ModelFile, path) -> Path:
    """Write ``model`` as TOML atomically."""
    from labkit.fileio import write_text

    return write_text(path, to_toml(model.to_dict()))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        if math.isnan(v):
            return "nan"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _key(k: str) -> str:
    k = str(k)
    if k and all(ch.isalnum() or ch in "_-" for ch in k):
        return k
    return _toml_value(k)


def to_toml(d: dict) -> str:
    """Serialise the nested dict of a model file (tables, arrays of tables, scalars).

    >>> print(to_toml({"seeds": [1], "setup": {"a": 1.5, "b": {"c": "x"}},
    ...                "calibrate": [{"name": "f"}]}).strip())
    seeds = [1]
    <BLANKLINE>
    [setup]
    a = 1.5
    <BLANKLINE>
    [setup.b]
    c = "x"
    <BLANKLINE>
    [[calibrate]]
    name = "f"
    """
    lines: list[str] = []

    def emit(table: dict, prefix: str):
        scalars = {k: v for k, v in table.items()
                   if not isinstance(v, dict) and not _is_aot(v)}
        if prefix and (scalars or not table):
            lines.append("")
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_key(k)} = {_toml_value(v)}")
        for k, v in table.items():
            name = f"{prefix}.{_key(k)}" if prefix else _key(k)
            if isinstance(v, dict):
                emit(v, name)
            elif _is_aot(v):
                for item in v:
                    lines.append("")
                    lines.append(f"[[{name}]]")
                    for kk, vv in item.items():
                        lines.append(f"{_key(kk)} = {_toml_value(vv)}")

    emit(d, "")
    return "\n".join(lines).lstrip("\n") + "\n"


def _is_aot(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _keys(d, allowed, source, where):
    if not isinstance(d, dict):
        raise InputError(f"{where} must be a table", file=source, field=where)
    extra = sorted(set(d) - set(allowed))
    if extra:
        raise InputError(f"unknown key '{extra[0]}' in {where}; expected one of "
                         f"{sorted(allowed)}", file=source, field=f"{where}.{extra[0]}")


def _str(d, key, source, where) -> str:
    v = d.get(key)
    if not isinstance(v, str) or not v:
        raise InputError(f"{where}: '{key}' must be a non-empty string, got {v!r}",
                         file=source, field=f"{where}.{key}")
    return v


def _num(d, key, source, where, default):
    if key not in d:
        return default
    v = d[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v):
        raise InputError(f"{where}: '{key}' must be a number, got {v!r}", file=source,
                         field=f"{where}.{key}")
    return float(v)
