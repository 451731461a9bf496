"""Shared pytest fixtures (keep generic: other test files add their own)."""

from __future__ import annotations

import numpy as np
import pytest

SEED = 20240611


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh, seeded generator for each test (tests are reproducible and independent)."""
    return np.random.default_rng(SEED)
