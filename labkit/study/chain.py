"""The step chain of a study, with on-disk caching, resume and failure isolation.

A study runs a fixed sequence of steps (sieve -> G_s -> shape -> repose photos -> clumps ->
DEM calibration -> validate -> diagnose). A step runs once per sand (``per_sand``) or once
for the whole study. Each run of a step on a target is a *task*:

- its **key** is the SHA-256 of the step's name and version, the labkit version, the
  source of the step's function, a description of its inputs (file contents hashed,
  parameters) and the keys of the upstream tasks it used, so a changed sheet re-runs
  exactly the tasks downstream of it;
- its result (a JSON-able dict) is written atomically to ``OUT/cache/<step>/<target>.json``
  only when the task completes, so an interrupted study resumes where it stopped and a
  rerun reuses everything already computed;
- an exception in a task is recorded (message, type, traceback in ``OUT/logs``) and the
  tasks that need it are marked *skipped* with the reason; the other sands go on. Failures
  are not cached: a rerun tries them again.

The chain knows nothing about sieves or DEM: steps are :class:`Step` objects (the study's
own are in :mod:`labkit.study.steps`).
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from labkit.fileio import to_jsonable, write_json, write_text
from labkit.progress import progress

__all__ = ["STUDY", "Step", "TaskResult", "ChainContext", "run_chain", "hash_path",
           "task_key"]

#: Target name of the steps that run once for the whole study.
STUDY = "study"

_HASH_CHUNK = 1 << 20


def hash_path(path) -> str:
    """SHA-256 of a file's bytes, or of a folder's files (relative names and bytes, sorted).

    Hidden files (``.name``) are ignored, so editors' and the OS's files do not invalidate
    a cache. A missing path hashes to ``"missing"`` so the task that reads it fails (and is
    not served from a cache).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()); _ = (d / "a.csv").write_text("x")
    >>> hash_path(d / "a.csv") == hashlib.sha256(b"x").hexdigest()
    True
    """
    path = Path(path)
    if path.is_file():
        h = hashlib.sha256()
        with open(path, "rb") as fh:
            for chunk in iter(lambda: fh.read(_HASH_CHUNK), b""):
                h.update(chunk)
        return h.hexdigest()
    if path.is_dir():
        h = hashlib.sha256()
        for p in sorted(path.rglob("*")):
            rel = p.relative_to(path)
            if any(part.startswith(".") for part in rel.parts) or not p.is_file():
                continue
            h.update(rel.as_posix().encode() + b"\0" + hash_path(p).encode() + b"\0")
        return h.hexdigest()
    return "missing"


def task_key(step: Step, inputs: dict, upstream_keys: dict) -> str:
    """The cache key of one task (hex SHA-256), see the module notes."""
    from labkit import __version__

    doc = {"step": step.name, "step_version": step.version, "labkit": __version__,
           "code": _code_hash(step.run), "inputs": to_jsonable(inputs),
           "upstream": upstream_keys}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _code_hash(func) -> str:
    """Hash of the source of the step's function, so editing a step invalidates its cache
    (a changed library it calls is covered by the labkit version)."""
    import inspect

    try:
        src = inspect.getsource(func)
    except (OSError, TypeError):
        src = getattr(func, "__qualname__", repr(func))
    return hashlib.sha256(src.encode()).hexdigest()[:16]


@dataclass
class ChainContext:
    """What every step may read: the study, where to write, and the run options.

    Attributes
    ----------
    study : labkit.study.Study
    out : Path
        Output folder; steps write their files under ``out / "steps" / step / target``.
    preset : str
        DEM preset (``quick`` or ``paper``).
    scheduler : str or None
        Dask scheduler address for the DEM runs (``None``: local process pool).
    store : Path
        The DEM run store shared by the DEM steps (issue 7), so runs are reused across
        steps and reruns.
    """

    study: object
    out: Path
    preset: str = "quick"
    scheduler: str | None = None
    options: dict = field(default_factory=dict)

    @property
    def store(self) -> Path:
        return self.out / "store.sqlite"

    def workdir(self, step: str, target: str) -> Path:
        d = self.out / "steps" / step / _safe(target)
        d.mkdir(parents=True, exist_ok=True)
        return d


@dataclass(frozen=True)
class Step:
    """One step of the chain.

    Attributes
    ----------
    name : str
        Short name (``sieve``, ``gs``, ...), used in cache paths and the report.
    title : str
        What the page calls it.
    run : callable
        ``run(ctx, target, upstream, workdir) -> dict``: ``target`` is a sand name (or
        :data:`STUDY`), ``upstream`` maps each needed step's name to its result data (for a
        study-wide step: step -> {sand: data} for the sands that have it). Returns JSON-able
        data; files it writes go in ``workdir`` and are named in the data relative to
        ``ctx.out``. Raise to fail the task.
    inputs : callable
        ``inputs(ctx, target) -> dict``: the description of the inputs that keys the cache
        (hash files with :func:`hash_path`). Returning ``None`` means the step does not
        apply to this target (no data given): it is recorded as ``not given``.
    needs : tuple of str
        Steps whose result (for the same sand) this one needs; if one failed or was skipped,
        this task is skipped with the reason.
    uses : tuple of str
        Steps whose result is used when present but not required.
    per_sand : bool
        Run once per sand (True) or once for the study.
    version : str
        Bump when the step's code changes its result, to invalidate old caches.
    """

    name: str
    title: str
    run: Callable
    inputs: Callable
    needs: tuple = ()
    uses: tuple = ()
    per_sand: bool = True
    version: str = "1"


@dataclass
class TaskResult:
    """Outcome of one task: ``status`` is ``done``, ``cached``, ``failed``, ``skipped`` or
    ``not given``; ``data`` the step's result (``None`` unless done/cached)."""

    step: str
    target: str
    status: str
    data: dict | None = None
    error: str | None = None
    seconds: float = 0.0
    key: str | None = None

    @property
    def ok(self) -> bool:
        return self.status in ("done", "cached")

    def to_dict(self) -> dict:
        return {"step": self.step, "target": self.target, "status": self.status,
                "data": self.data, "error": self.error, "seconds": round(self.seconds, 3),
                "key": self.key}


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "_"


def _default_log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _error_text(exc: BaseException) -> str:
    from labkit.errors import LabkitError

    if isinstance(exc, LabkitError):
        return str(exc)
    return f"{type(exc).__name__}: {exc}"


def _load_cached(path: Path, key: str):
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("key") != key or "data" not in doc:
        return None
    return doc


def run_chain(ctx: ChainContext, steps, *, log: Callable | None = _default_log,
              only: set | None = None) -> list[TaskResult]:
    """Run every step on every target, reusing cached results; return the task results.

    Parameters
    ----------
    ctx : ChainContext
    steps : sequence of Step
        In order; a step may only need steps listed before it.
    log : callable, optional
        Receives one line per task (``[3/12] shape Sile: done in 2.1 s``); ``None`` silences.
    only : set of str, optional
        Run only these steps (and serve the others from the cache when present); for
        debugging a single step.

    Returns
    -------
    list of TaskResult
        One per (step, target), in run order. ``OUT/study_run.json`` holds the same.
    """
    sands = [s.name for s in ctx.study.sands]
    tasks = [(st, t) for st in steps for t in (sands if st.per_sand else [STUDY])]
    names = [st.name for st in steps]
    for st in steps:
        for n in (*st.needs, *st.uses):
            if n not in names[:names.index(st.name)]:
                raise ValueError(f"step {st.name!r} needs {n!r}, which does not run before it")
    results: dict[tuple, TaskResult] = {}
    bar = progress(total=len(tasks), desc="study", unit="task")
    log = log or (lambda msg: None)
    try:
        for i, (st, target) in enumerate(tasks, 1):
            bar.set_postfix_str(f"{st.name} {target}")
            res = _run_task(ctx, st, target, sands, results, only)
            results[(st.name, target)] = res
            bar.update(1)
            tail = {"done": f"done in {res.seconds:.1f} s", "cached": "reused (cached)",
                    "failed": f"FAILED: {res.error}", "skipped": f"skipped: {res.error}",
                    "not given": "not given"}[res.status]
            log(f"[{i}/{len(tasks)}] {st.name} {target}: {tail}")
    finally:
        bar.close()
        ordered = [results[(st.name, t)] for st, t in tasks if (st.name, t) in results]
        write_json(ctx.out / "study_run.json",
                   {"study": ctx.study.name, "preset": ctx.preset,
                    "tasks": [r.to_dict() for r in ordered]})
    return ordered


def _run_task(ctx, st: Step, target: str, sands, results, only) -> TaskResult:
    upstream, upstream_keys = {}, {}
    for n in (*st.needs, *st.uses):
        required = n in st.needs
        if st.per_sand:
            r = results[(n, target)]
            if r.ok:
                upstream[n], upstream_keys[n] = r.data, r.key
            elif required:
                why = r.error if r.status == "skipped" else f"{n} {r.status}"
                if r.status == "failed":
                    why = f"needs {n}, which failed"
                elif r.status == "not given":
                    why = f"needs {n}, which was not given"
                return TaskResult(st.name, target, "skipped", error=why)
        else:
            per = {s: results[(n, s)] for s in sands} if (n, STUDY) not in results \
                else {STUDY: results[(n, STUDY)]}
            ok = {s: r for s, r in per.items() if r.ok}
            if not ok and required:
                return TaskResult(st.name, target, "skipped",
                                  error=f"needs {n}, which no sand completed")
            if (n, STUDY) in results:
                if ok:
                    upstream[n], upstream_keys[n] = ok[STUDY].data, ok[STUDY].key
            else:
                upstream[n] = {s: r.data for s, r in ok.items()}
                upstream_keys[n] = {s: r.key for s, r in ok.items()}
    try:
        inputs = st.inputs(ctx, target)
    except Exception as exc:  # a bad study entry fails this task only
        return TaskResult(st.name, target, "failed", error=_error_text(exc))
    if inputs is None:
        return TaskResult(st.name, target, "not given")
    key = task_key(st, inputs, upstream_keys)
    cache = ctx.out / "cache" / st.name / f"{_safe(target)}.json"
    cached = _load_cached(cache, key)
    if cached is not None and (only is None or st.name not in only):
        return TaskResult(st.name, target, "cached", data=cached["data"], key=key,
                          seconds=cached.get("seconds", 0.0))
    t0 = time.perf_counter()
    try:
        data = st.run(ctx, target, upstream, ctx.workdir(st.name, target))
    except Exception as exc:
        log = ctx.out / "logs" / f"{st.name}-{_safe(target)}.log"
        write_text(log, traceback.format_exc())
        return TaskResult(st.name, target, "failed", error=_error_text(exc),
                          seconds=time.perf_counter() - t0, key=key)
    seconds = time.perf_counter() - t0
    data = to_jsonable(data)
    write_json(cache, {"key": key, "step": st.name, "target": target, "seconds": seconds,
                       "inputs": inputs, "data": data})
    return TaskResult(st.name, target, "done", data=data, key=key, seconds=seconds)
