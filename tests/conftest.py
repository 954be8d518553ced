"""Shared fixtures: models are expensive to assemble, so each is built once per session."""
import pytest

from builder.fom import assemble
from builder import verification


@pytest.fixture(scope="session")
def coarse_fom():
    return assemble("default", "coarse")


@pytest.fixture(scope="session")
def default_fom():
    return assemble("default", "default")


@pytest.fixture(scope="session")
def wing32():
    return verification.wing_2d(32)


@pytest.fixture(scope="session")
def wing64():
    return verification.wing_2d(64)
