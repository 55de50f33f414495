"""Model against measurement: calibrate, compare, diagnose the missing effect, add it.

The statistical machinery (:mod:`~labkit.validation.fit`, :mod:`~labkit.validation.diagnose`)
sees the model only as a predictor callable, so it runs on the DEM
(:mod:`~labkit.validation.engine`) or on any other model.
"""

from labkit.validation.compare import Alternative, Comparison, compare_effects
from labkit.validation.diagnose import (
    CandidateResult,
    Confusion,
    Diagnosis,
    Signature,
    covariate_association,
    diagnose,
    measure_signatures,
)
from labkit.validation.engine import DemPredictor, dem_predictor
from labkit.validation.fit import (
    Calibration,
    Parameterization,
    Predictor,
    SeedPool,
    calibrate,
    config_groups,
    metrics,
    seed_se,
)
from labkit.validation.history import load_history, record_step
from labkit.validation.measurements import (
    DEFAULT_REPEATABILITY_DEG,
    MeasurementTable,
    read_measurements,
)
from labkit.validation.modelfile import Candidate, FreeParameter, ModelFile, read_model, write_model
from labkit.validation.nexttest import TestProposal, propose_tests
from labkit.validation.synth import read_design, synthesize
from labkit.validation.workflow import EffectLoop, Validation, add_effects, effect_loop, validate

__all__ = [
    "CandidateResult", "Confusion", "Diagnosis", "Signature", "covariate_association",
    "diagnose", "measure_signatures", "DemPredictor", "dem_predictor", "Calibration",
    "Parameterization", "Predictor", "SeedPool", "calibrate", "config_groups", "metrics",
    "seed_se", "load_history", "record_step",
    "DEFAULT_REPEATABILITY_DEG", "MeasurementTable", "read_measurements", "Candidate",
    "FreeParameter", "ModelFile", "read_model", "write_model", "read_design", "synthesize",
    "TestProposal", "propose_tests", "EffectLoop", "Validation", "add_effects", "effect_loop",
    "validate", "Alternative", "Comparison", "compare_effects",
]
