"""Fixtures of the validation tests (the analytic toy lives in validation_toy.py)."""

import pytest
from validation_toy import toy_predict


@pytest.fixture
def predict():
    return toy_predict
