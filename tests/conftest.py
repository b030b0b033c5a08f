import pytest

from orchestration.cosim.paths import PLANT_FMU, require


@pytest.fixture(scope="session")
def plant_fmu():
    return require(PLANT_FMU)


@pytest.fixture(scope="session")
def controller_fmu():
    from orchestration.cosim.paths import CONTROLLER_FMU

    return require(CONTROLLER_FMU)


@pytest.fixture(scope="session")
def rrr_plant_fmu():
    """RRRSerialPlant.fmu of FMU_DIR (FIVEBAR_FMU_DIR selects e.g. the sanitizer build)."""
    from orchestration.cosim.paths import RRR_PLANT_FMU

    return require(RRR_PLANT_FMU)


@pytest.fixture(scope="session")
def rrr_controller_fmu():
    """RRRSerialController.fmu of FMU_DIR."""
    from orchestration.cosim.paths import RRR_CONTROLLER_FMU

    return require(RRR_CONTROLLER_FMU)
