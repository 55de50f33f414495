"""A whole study in one command: the step chain, its cache, and the HTML report.

Public API
----------
load_study(path) -> Study ; Study.from_dict / to_dict
run_study(study, out, preset=, scheduler=) -> StudyResult
run_chain(ctx, steps) -> list[TaskResult]   (the generic cached chain)
build_report(run, study, out) -> Path
default_steps() -> list[Step]
"""

from labkit.study.chain import STUDY, ChainContext, Step, TaskResult, hash_path, run_chain
from labkit.study.report import build_report, read_reference
from labkit.study.run import StudyResult, run_study
from labkit.study.steps import default_steps
from labkit.study.studyfile import GRADINGS, PRESETS, ModelSpec, SandSpec, Study, load_study

__all__ = ["GRADINGS", "PRESETS", "STUDY", "ChainContext", "ModelSpec", "SandSpec", "Step",
           "Study", "StudyResult", "TaskResult", "build_report", "default_steps", "hash_path",
           "load_study", "read_reference", "run_chain", "run_study"]
