"""The design pipeline end to end on a small family, and its controller in the FMU."""

from __future__ import annotations

import json

import numpy as np
import pytest

from orchestration.analysis.samples import table4
from orchestration.cosim.master import Master
from orchestration.scenarios import design, sweep


@pytest.fixture(scope="module")
def small_design(tmp_path_factory):
    """Sweep samples 1, 4, 11, 12 at 1-16 Hz (both joints: 8 members), then design."""
    root = tmp_path_factory.mktemp("design")
    sweep.run(root / "sweep", "fl_feedforward", freqs=(1.0, 2.0, 4.0, 8.0, 16.0),
              sample_ids=[1, 4, 11, 12], workers=2, progress=False)
    results = design.run(root / "design", root / "sweep", verify=False, progress=False)
    return root, results


def test_design_writes_its_results(small_design):
    root, r = small_design
    for name in ("controller.json", "norms.md", "summary.json", "fig22_family.png",
                 "fig23_uncertainty.png", "fig24_weights.png", "fig25_controllers.png",
                 "fig26_loop.png"):
        assert (root / "design" / name).exists(), name
    assert 0.3 < r["gamma_opt"] < 1.0
    assert r["gamma"] == pytest.approx(r["gamma_opt"] * 1.01, rel=1e-9)
    assert r["w_delta_margins"]["min_margin_db"] >= -1e-9
    # The centric plant is a feedback-linearized joint: unit DC gain within 2 %, poles near
    # lambda = 40 rad/s.
    assert r["plant_gain"] / np.prod(r["plant_poles"]) == pytest.approx(1.0, abs=0.02)
    assert all(15 < p < 80 for p in r["plant_poles"])
    assert r["norms"]["full"]["stable"] and r["norms"]["full"]["RS"] < 1


def test_the_designed_controller_runs_in_the_fmu(small_design):
    """controller.json holds K.b, K.a; through the FMU parameters it closes the loop on
    sample 11 with an RMSE below the FL-only loop's."""
    root, r = small_design
    params = json.loads((root / "design" / "controller.json").read_text())["parameters"]
    assert params["K.a[7]"] == 1.0 and params["K.b[7]"] > 0
    m = Master()
    record = ("plant.theta11", "controller.theta11_ref", "controller.uR1")
    ctrl = params | {"f_ref": 1.0}
    with_k = m.run(1.0, 1e-3, table4()[11], ctrl, record)
    fl_only = m.run(1.0, 1e-3, table4()[11], ctrl | {"outer_loop": 0}, record)
    m.close()

    def rmse(res):
        return np.sqrt(np.mean((res["controller.theta11_ref"] - res["plant.theta11"]) ** 2))

    assert rmse(with_k) < 0.7 * rmse(fl_only)
    uR = with_k["controller.uR1"]
    assert uR[0] == pytest.approx(with_k["controller.theta11_ref"][0], abs=1e-12)  # bumpless
