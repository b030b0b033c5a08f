"""Where the built artefacts live, relative to the repository root."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
FMU_DIR = ROOT / "fmus"
BUILD_DIR = ROOT / "build"
RESULTS_DIR = ROOT / "results"

PLANT_FMU = FMU_DIR / "FiveBarPlant.fmu"
CONTROLLER_FMU = FMU_DIR / "FiveBarController.fmu"

_SHLIB = "dylib" if sys.platform == "darwin" else "so"
MECHANISM_LIB = BUILD_DIR / f"libfivebar_mechanism.{_SHLIB}"


def require(path: Path) -> Path:
    """Return ``path`` if it exists, else raise with the command that builds it."""
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run `make fmus` first")
    return path
