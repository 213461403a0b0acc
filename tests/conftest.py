import numpy as np
import pytest

from ftnn.robot import load_robot


@pytest.fixture(scope="session")
def panda():
    return load_robot("panda")


@pytest.fixture(scope="session")
def two_link():
    return load_robot("two_link_planar")


@pytest.fixture(scope="session")
def pendulum_continuous():
    return load_robot("double_pendulum_continuous")


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
