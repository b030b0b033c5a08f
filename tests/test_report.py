"""make reproduce QUICK=1 end to end: every item of the thesis's chapter 4 is in the report."""

from __future__ import annotations

import pytest

from orchestration.scenarios import report

ITEMS = ["Table 4", "Figure 17", "Figure 18", "Figure 19", "Figure 22", "Figure 23",
         "Figure 24", "Figure 25", "Figure 26", "Figure 27", "Table 5", "Table 6",
         "Figure 29", "Table 7", "Figure 30", "Figure 31", "Figure 32", "eq. 4.21",
         "NP", "RS", "RP", "gamma_opt", "Section 4.1", "Figure 11", "Figure 12",
         "Beyond the thesis", "time at 8 A", "**Compare.** Ranking: ", "| DOBC+CTC |",
         "Workspace, singularity curves", "animation.gif"]


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("reproduce")
    stages = report.run(root / "report", quick=True, workers=2, results_dir=root)
    return root / "report", stages


def test_quick_reproduce_writes_every_item(quick_report):
    out, stages = quick_report
    md = (out / "index.md").read_text()
    html = (out / "index.html").read_text()
    for item in ITEMS:
        assert item in md, item
    assert md.count("**Reproduces.**") >= 8
    assert html.startswith("<!DOCTYPE html>") and html.count("<img") == md.count("![")
    for line in md.splitlines():
        if line.startswith("!["):
            target = line[line.index("](") + 2:-1]
            assert (out / target).exists(), target
    assert {"sweep closed_loop", "design", "timedomain", "rrr", "timedomain 8 A", "compare",
            "report", "total"} <= set(stages)


def test_report_states_versions_checksums_and_stage_times(quick_report):
    out, _ = quick_report
    md = (out / "index.md").read_text()
    assert "FiveBarPlant.fmu" in md and "FiveBarController.fmu" in md
    for word in ("fmpy", "control", "slycot", "machine", "wall time"):
        assert word in md, word


def test_thesis_numbers_that_reproduce_are_marked_so(quick_report):
    """The NP/RS/RP reproduction (eq. 4.25-4.27) and the synthesis from the thesis's data
    do not depend on the co-simulation: they must always read 'Reproduces'."""
    md = (quick_report[0] / "index.md").read_text()
    assert "**Reproduces.** S, T and NP/RS/RP of eq. 4.23-4.27" in md
    assert ("**Reproduces.** From the thesis's G and weights the synthesis gives "
            "gamma_opt = 0.6001") in md


def test_rrr_section_states_findings_and_the_factor(quick_report):
    """The RRR arm (section 4.1): the findings of Figs 11-12 reproduce; the factor against
    "almost ten times" is reported as a difference with its reason; Table 7 carries the
    feedforward modes 3 and 4 without thesis values."""
    md = (quick_report[0] / "index.md").read_text()
    assert "**Reproduces.** Figs 11-12's findings: on the nominal arm FL and FL+K" in md
    assert "**Differs.** The factor: ours " in md and "linear prediction 27.4" in md
    assert "| 2 | robust K, feedforward (uR = qref + K e) | " in md
    row = next(ln for ln in md.splitlines() if ln.startswith("| 1 | FL, feedforward"))
    assert row.split("|")[5:7] == ["  ", "  "]  # no thesis value beside it
