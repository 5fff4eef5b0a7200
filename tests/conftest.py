"""Shared fixtures and hypothesis settings."""

from __future__ import annotations

import os

# The models are small (at most tens of states): a multi-threaded BLAS only adds
# thread hand-offs, and on a loaded 2-core machine made each design ~20x slower.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest
from hypothesis import HealthCheck, settings

from unicyclist import preset
from unicyclist.design.spec import thesis_spec

settings.register_profile(
    "default",
    max_examples=25,
    deadline=None,
    derandomize=True,  # reproducible: the same examples on every run
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("thorough", max_examples=300, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


@pytest.fixture(scope="session")
def thesis():
    """The thesis's robot (appendix 3)."""
    return preset("thesis")


@pytest.fixture(scope="session")
def spec():
    """The thesis's design choices (3.5.2, 3.6, 3.7, 4.7.2, 4.8.2)."""
    return thesis_spec()
