"""Run a whole study: the chain of :mod:`labkit.study.steps`, then the report."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from labkit.fileio import write_json
from labkit.study.chain import ChainContext, TaskResult, run_chain
from labkit.study.report import build_report

__all__ = ["StudyResult", "run_study"]


@dataclass
class StudyResult:
    """What a study run produced.

    Attributes
    ----------
    tasks : list of TaskResult
    report : Path
        ``OUT/report.html``.
    seconds : float
        Wall time of the chain (cached tasks cost nothing).
    preset : str
    """

    tasks: list
    report: Path
    seconds: float
    preset: str

    @property
    def partial_failures(self) -> list[str]:
        """Parts that failed inside completed tasks (a photo, a grading the DEM could not
        pour, a row the validation left out)."""
        from labkit.study.report import partial_failures

        return partial_failures([t.to_dict() for t in self.tasks])

    @property
    def complete(self) -> bool:
        """True when no task failed or was skipped (``not given`` is fine) and nothing
        failed inside a task."""
        return (all(t.status in ("done", "cached", "not given") for t in self.tasks)
                and not self.partial_failures)

    def summary(self) -> dict:
        """The JSON document of ``labkit study --json``."""
        counts = {}
        for t in self.tasks:
            counts[t.status] = counts.get(t.status, 0) + 1
        return {"report": str(self.report), "preset": self.preset,
                "seconds": round(self.seconds, 2), "complete": self.complete,
                "counts": counts,
                "failures": [{"step": t.step, "target": t.target, "status": t.status,
                              "error": t.error} for t in self.tasks
                             if t.status in ("failed", "skipped")],
                "partial_failures": self.partial_failures,
                "tasks": [{"step": t.step, "target": t.target, "status": t.status,
                           "seconds": round(t.seconds, 2)} for t in self.tasks]}

    def text_summary(self) -> str:
        s = self.summary()
        lines = [f"report: {s['report']}",
                 "tasks: " + ", ".join(f"{v} {k}" for k, v in sorted(s["counts"].items()))
                 + f"; {s['seconds']:.1f} s ({s['preset']} preset)"]
        for f in s["failures"]:
            lines.append(f"  {f['status']}: {f['step']} {f['target']}: {f['error']}")
        for p in s["partial_failures"]:
            lines.append(f"  part failed: {p}")
        return "\n".join(lines)


def run_study(study, out, *, preset: str | None = None, scheduler: str | None = None,
              log=None, only: set | None = None, steps=None,
              options: dict | None = None) -> StudyResult:
    """Run every step of ``study`` into ``out`` and write the report.

    Parameters
    ----------
    study : Study
    out : path-like
        Output folder. Results already there (``OUT/cache``, the DEM store) are reused.
    preset : {"quick", "paper"}, optional
        DEM preset; defaults to the study file's.
    scheduler : str, optional
        Dask scheduler address for the DEM runs.
    log : callable, optional
        One line per task.
    only : set of str, optional
        Recompute only these steps.
    steps : sequence of Step, optional
        The chain (default :data:`labkit.study.steps.STEPS`).
    options : dict, optional
        Overrides for the DEM steps (e.g. ``{"particles": 150}``), for tests and demos; they
        are part of the cache key.
    """
    from labkit.study.steps import default_steps

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ctx = ChainContext(study=study, out=out, preset=preset or study.preset,
                       scheduler=scheduler, options=dict(options or {}))
    t0 = time.perf_counter()
    tasks: list[TaskResult] = run_chain(ctx, steps if steps is not None else default_steps(),
                                        log=log, only=only)
    seconds = time.perf_counter() - t0
    run_doc = json.loads((out / "study_run.json").read_text(encoding="utf-8"))
    run_doc["seconds"] = seconds
    write_json(out / "study_run.json", run_doc)
    report = build_report(run_doc, study, out)
    return StudyResult(tasks=tasks, report=report, seconds=seconds, preset=ctx.preset)
