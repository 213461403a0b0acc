import os

# The tests compare the compiled kernels with their NumPy references: compile them even where
# numba's cache is cold (ftnn.kernels would otherwise run the references in a cold process).
os.environ["FTNN_KERNELS"] = "compile"

import numpy as np
import pytest
from hypothesis import settings

from ftnn import kernels
from ftnn.robot import load_robot

# ... and where ftnn was imported before this file (pytest resolves the warning classes of
# pyproject's filterwarnings first), its uncached kernels forward to the compiled code.
kernels.compile_now()

# CI runs the property tests on a fixed sequence of examples (a landing must not depend on luck);
# locally each run draws new ones.
settings.register_profile("ci", derandomize=True)
if os.environ.get("CI"):
    settings.load_profile("ci")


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
