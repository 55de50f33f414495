"""The study's steps: each calls one package's public API and reduces its result to the
data the report reads (the contract is in :mod:`labkit.study.report`).

=========  ========  ====================================================================
step       per       calls
=========  ========  ====================================================================
sieve      sand      :mod:`labkit.lab` (sieve sheet -> D10..D60, Cu, Cc, USCS, curve)
gs         sand      :mod:`labkit.lab` (pycnometer sheet -> G_s at 20 C)
shape      sand      :mod:`labkit.shape` (grain photos per sieve range -> R, S)
repose     sand      :mod:`labkit.repose` (pile photos -> left/right/mean angle)
clumps     sand      :mod:`labkit.clumps` (measured outlines -> clump library)
calibrate  sand      :mod:`labkit.simulate` (virtual repose test sweep + calibration)
validate   study     :mod:`labkit.validation` (model against every lab angle)
diagnose   study     :mod:`labkit.validation` (which effect is missing)
effect     study     :mod:`labkit.validation` (the named effect added, model re-calibrated)
=========  ========  ====================================================================

Imports of the step packages happen inside each step, so a study whose data does not need
a step never imports it, and a broken package fails only its own tasks. The steps live by
role: :mod:`~labkit.study.lab_steps` (the laboratory's), :mod:`~labkit.study.model_steps`
(the DEM model's) and :mod:`~labkit.study.loop` (the effect loop); this module orders them.
"""

from __future__ import annotations

from labkit.study.chain import Step
from labkit.study.lab_steps import (
    _clumps_inputs,
    _clumps_run,
    _gs_inputs,
    _gs_run,
    _repose_inputs,
    _repose_run,
    _shape_inputs,
    _shape_run,
    _sieve_inputs,
    _sieve_run,
)
from labkit.study.loop import _effect_run
from labkit.study.model_steps import (
    CANDIDATES,
    DEM_SETTINGS,
    _calibrate_run,
    _dem_inputs,
    _diagnose_run,
    _validate_inputs,
    _validate_run,
    sample_config,
    study_model,
)

__all__ = ["default_steps", "DEM_SETTINGS", "CANDIDATES", "sample_config", "study_model"]


def default_steps() -> list[Step]:
    """The study chain, in order."""
    return [
        Step("sieve", "Sieve analysis", _sieve_run, _sieve_inputs),
        Step("gs", "Specific gravity", _gs_run, _gs_inputs),
        Step("shape", "Grain shape", _shape_run, _shape_inputs),
        Step("repose", "Angle of repose (photos)", _repose_run, _repose_inputs),
        Step("clumps", "Clumps", _clumps_run, _clumps_inputs, needs=("shape",)),
        Step("calibrate", "DEM repose test and calibration", _calibrate_run, _dem_inputs,
             needs=("sieve", "gs"), uses=("clumps",)),
        Step("validate", "Model against measurement", _validate_run, _validate_inputs,
             needs=("calibrate", "sieve", "gs"), uses=("shape", "clumps"), per_sand=False),
        Step("diagnose", "Diagnosis", _diagnose_run, _validate_inputs,
             needs=("validate", "calibrate"), uses=("sieve", "gs", "clumps"),
             per_sand=False),
        Step("effect", "Effect added and model re-calibrated", _effect_run, _validate_inputs,
             needs=("diagnose", "validate", "calibrate"), uses=("sieve", "gs", "clumps"),
             per_sand=False),
    ]

