"""The README stays true: its variable tables and its Python examples."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from fmpy import read_model_description

from orchestration.cosim.paths import ROOT


def _readme() -> str:
    return (ROOT / "README.md").read_text()


def _table(section: str) -> dict:
    rows = re.findall(r"^\| `([^`]+)` \| ([^|]+) \| (\w+) \| ([^|]*) \|", section, re.M)
    return {name: (unit.strip(), causality, default.strip())
            for name, unit, causality, default in rows}


@pytest.mark.parametrize("heading,fmu", [
    ("## The plant FMU", "plant_fmu"), ("## The controller FMU", "controller_fmu"),
    ("## The RRR arm's plant FMU", "rrr_plant_fmu"),
    ("## The RRR arm's controller FMU", "rrr_controller_fmu")])
def test_variable_tables_match_the_model_descriptions(heading, fmu, request):
    text = _readme()
    section = text[text.index(heading):]
    section = section[:section.index("\n## ", 1)]
    md = read_model_description(str(request.getfixturevalue(fmu)))
    expected = {v.name: (v.unit or "1", v.causality,
                         v.start if v.causality in ("parameter", "input") else "")
                for v in md.modelVariables}
    assert _table(section) == expected


def _run_example(index: int) -> list[str]:
    code = re.findall(r"```python\n(.*?)```", _readme(), re.S)[index]
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300, check=True).stdout.split()


def test_fmpy_example_runs(plant_fmu):
    out = _run_example(0)
    y_end, phi_max = float(out[-2]), float(out[-1])
    assert -0.3 < y_end < 0.3 and phi_max < 1e-10


def test_closed_loop_example_tracks(plant_fmu, controller_fmu):
    """The README's closed loop: nominal plant, robust loop, 1 Hz (RMSE about 0.049 rad)."""
    rmse = float(_run_example(1)[-2])
    assert 0.03 < rmse < 0.06
