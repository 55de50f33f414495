"""Fixtures of the validation tests (the analytic toy lives in validation_toy.py; pytest
runs in importlib mode, so its folder is put on the path here)."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from validation_toy import toy_predict  # noqa: E402


@pytest.fixture
def predict():
    return toy_predict
