import pytest

from px4_smc.config import load_config


@pytest.fixture(scope="session")
def cfg():
    """The shipped configuration (Tables 1-5)."""
    return load_config()


@pytest.fixture(scope="session")
def vehicle(cfg):
    return cfg.vehicle


@pytest.fixture(scope="session")
def g(cfg):
    return cfg.home.gravity
