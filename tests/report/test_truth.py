"""The twin's truth: removed from what the report sees; leaks found in a page."""

from dataclasses import dataclass

import numpy as np

from flexlab.report.truth import is_truth_key, redact, redact_result, truth_leaks, truth_values
from flexlab.runs import Run

RESULTS = {"lab": "x", "rig": {"kind": "virtual", "seed": 0,
                               "true_parameters": {"Ks": 1.26608, "Beq": 0.01523}},
           "modes": {"twin": {"clamped_Hz": [3.1]},
                     "comparison": [{"mode": 1, "chirp_peak_Hz": 3.0, "twin_clamped_Hz": 3.1}]},
           "identification": {"stiffness_Nm_per_rad": 1.2655}}


@dataclass(frozen=True)
class Result:
    results: dict
    runs: dict
    other: int = 7


def test_truth_keys():
    assert is_truth_key("true_parameters") and is_truth_key("twin_response_peak_Hz")
    assert not is_truth_key("trueish") and not is_truth_key("identification")


def test_redact_removes_every_truth_entry_and_keeps_the_rest():
    out = redact(RESULTS)
    assert out["rig"] == {"kind": "virtual", "seed": 0}
    assert out["modes"] == {"comparison": [{"mode": 1, "chirp_peak_Hz": 3.0}]}
    assert out["identification"] == RESULTS["identification"]
    assert "true_parameters" in RESULTS["rig"]  # the original is untouched


def test_redact_result_also_cleans_the_runs_provenance():
    t = np.arange(3.0)
    res = Result(RESULTS, {"a": Run(t, {"theta": t}, {"rig": RESULTS["rig"]})})
    out = redact_result(res)
    assert out.runs["a"].meta == {"rig": {"kind": "virtual", "seed": 0}}
    assert out.other == 7 and np.array_equal(out.runs["a"]["theta"], t)
    assert "true_parameters" not in out.results["rig"]


def test_truth_values_and_leaks():
    assert dict(truth_values(RESULTS)) == {"rig.true_parameters.Ks": 1.26608,
                                           "rig.true_parameters.Beq": 0.01523,
                                           "modes.twin.clamped_Hz[0]": 3.1,
                                           "modes.comparison[0].twin_clamped_Hz": 3.1}
    assert truth_leaks("<td>0.0152</td>", RESULTS) == [
        "rig.true_parameters.Beq = 0.01523 shown as 0.0152"]
    assert truth_leaks("<td>0.0160</td><td>1.3</td>", RESULTS) == []  # 1.3: two digits only
