"""Two-tone identification of the 2x2 FL plant (issue 16): the Python FL loop around the
plant FMU against the linear design model, and the 2x2 relative error."""

from __future__ import annotations

import numpy as np
import pytest

from orchestration.analysis.samples import table4
from orchestration.design.fitting import ZPK
from orchestration.scenarios import twotone

G0 = ZPK(1600.0, (), (40.0, 40.0))  # lambda^2 / (s + lambda)^2


@pytest.fixture(scope="module")
def nominal_runs():
    return [twotone.simulate(0, table4()[0], f, 0.1) for f in ((2.0, 2.5), (2.5, 2.0))]


def test_nominal_joints_follow_the_design_model(nominal_runs):
    """Nominal parameters, small tones: each joint is lambda^2/(s+lambda)^2 within 3 %
    (the 1 ms hold), the other joint's tone leaks in below 1 %."""
    for r in nominal_runs:
        assert not r.error
        for col in range(2):
            g = G0(2j * np.pi * r.f[col])
            assert abs(r.resp[col, col] / g - 1) < 0.03
            assert abs(r.resp[1 - col, col]) < 0.01 * abs(g)


def test_relative_error_of_the_nominal_plant_is_small(nominal_runs):
    G = np.full((1, 2, 2, 2), np.nan + 0j)
    freqs = [2.0, 2.5]
    for r in nominal_runs:
        for col in range(2):
            G[0, freqs.index(r.f[col]), :, col] = r.resp[:, col]
    rel = twotone.relative_errors({"freqs_hz": freqs, "G": G}, G0)
    assert all(0 < v < 0.04 for v in rel["lm_2x2"])
    assert all(a >= b for a, b in zip(rel["lm_2x2"], rel["lm_per_joint"], strict=True))
    assert all(c < 0.01 for c in rel["coupling"])


def test_bad_tones():
    with pytest.raises(ValueError, match="1/\\(N h\\)"):
        twotone.simulate(0, table4()[0], (2.3e-1 * 3.1, 2.0), 0.1)
    with pytest.raises(ValueError, match="amplitude"):
        twotone.simulate(0, table4()[0], (2.0, 2.5), 1.5)
