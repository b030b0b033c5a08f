import pytest

from orchestration.paths import PLANT_FMU, require


@pytest.fixture(scope="session")
def plant_fmu():
    return require(PLANT_FMU)
