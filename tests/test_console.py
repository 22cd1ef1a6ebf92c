"""The console's verdict lines: every failed check is named, an old summary prints none."""

from runs.console import verdict_lines

PASSING = {"passed": True, "whiteness_passed": True, "autocorrelation_passed": True,
           "independence_passed": True, "ljung_box_p_value": 0.5, "alpha": 0.01}


def test_threshold_not_reached_and_dependent_residuals_are_named():
    summary = {"reached_threshold": False, "fit_percent": 80.0,
               "residual_tests": {**PASSING, "passed": False, "independence_passed": False}}
    verdict = verdict_lines(summary)[-1]
    assert verdict.startswith("verdict                   CHECK: ")
    assert "uncertainty threshold not reached" in verdict
    assert "residuals correlate with the input" in verdict
    assert "not white" not in verdict


def test_identify_verdict_ignores_the_threshold():
    summary = {"reached_threshold": False, "fit_percent": 80.0, "residual_tests": PASSING}
    assert verdict_lines(summary, threshold=False)[-1].endswith(
        "ACCEPT: residual tests pass, fit 80.0 %")


def test_a_summary_without_checks_prints_only_its_warnings():
    assert verdict_lines({"reached_threshold": True}) == []
    assert verdict_lines({"reached_threshold": True, "warnings": ["w"]}) == [
        "warning                   w"]
