"""The README stays true: its variable table and its fmpy example."""

from __future__ import annotations

import re
import subprocess
import sys

from fmpy import read_model_description

from orchestration.paths import ROOT


def _readme() -> str:
    return (ROOT / "README.md").read_text()


def test_plant_variable_table_matches_the_model_description(plant_fmu):
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| (\w+) \| ([^|]*) \|", _readme(), re.M)
    table = {name: (unit.strip(), causality, default.strip())
             for name, unit, causality, default in rows}
    md = read_model_description(str(plant_fmu))
    expected = {v.name: (v.unit or "1", v.causality,
                         v.start if v.causality in ("parameter", "input") else "")
                for v in md.modelVariables}
    assert table == expected


def test_fmpy_example_runs(plant_fmu):
    code = re.search(r"```python\n(.*?)```", _readme(), re.S).group(1)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120, check=True).stdout.split()
    y_end, phi_max = float(out[-2]), float(out[-1])
    assert -0.3 < y_end < 0.3 and phi_max < 1e-10
