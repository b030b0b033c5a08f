import pytest

from orchestration.paths import PLANT_FMU, require


@pytest.fixture(scope="session")
def plant_fmu():
    return require(PLANT_FMU)


@pytest.fixture(scope="session")
def controller_fmu():
    from orchestration.paths import CONTROLLER_FMU

    return require(CONTROLLER_FMU)
