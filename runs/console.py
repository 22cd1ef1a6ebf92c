"""What ``satid run`` and ``satid identify`` print at the end: the checks' verdicts and modes.

A campaign that reached its threshold is not yet a model to trust: the residual tests and the
simulation fit must agree.  :func:`verdict_lines` states each check and one overall verdict,
and lists the ``warnings`` of ``summary.json`` when there are any; standard deviations are
printed with two significant digits (never as ``0.0000``).

Examples
--------
>>> summary = {"reached_threshold": True, "fit_percent": 97.25,
...            "residual_tests": {"passed": True, "whiteness_passed": True,
...                               "autocorrelation_passed": True, "independence_passed": True,
...                               "ljung_box_p_value": 0.31, "alpha": 0.01}}
>>> print("\\n".join(verdict_lines(summary)))
residual tests            PASS  (whiteness p = 0.31, autocorrelation PASS, independence PASS)
simulation fit            97.2 %  (all data)
verdict                   ACCEPT: threshold reached, residual tests pass, fit 97.2 %
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from identification.modes import MODE_CLASS_LABELS

__all__ = ["mode_table", "recorded_verdict", "sd", "truth_table", "verdict", "verdict_lines",
           "whiteness_excused"]


def sd(value: float | None) -> str:
    """A standard deviation with two significant digits (``-`` when there is none).

    Examples
    --------
    >>> sd(1.234e-05), sd(0.0012), sd(3.0), sd(None)
    ('1.2e-05', '0.0012', '3', '-')
    """
    return "-" if value is None else f"{value:.2g}"


def _pass(passed: bool) -> str:
    return "PASS" if passed else "FAIL"


def verdict(summary: Mapping[str, Any], threshold: bool = True) -> dict[str, Any]:
    """The overall verdict of a campaign or identification: ``ACCEPT`` or ``CHECK`` and why.

    The ``verdict`` entry of ``summary.json`` and the ``verdict`` line of the console are this.

    Parameters
    ----------
    summary : mapping
        A ``summary.json`` document: its ``reached_threshold``, ``stop_reason``,
        ``residual_tests`` (a whiteness failure counts where its ``whiteness_binds``, absent
        in older folders: true), ``fit_percent`` and ``certification`` are read (each
        optional).
    threshold : bool
        Whether reaching the uncertainty threshold is part of the verdict (not for
        ``satid identify``, which runs no campaign).

    Returns
    -------
    dict
        ``status`` (``"ACCEPT"`` or ``"CHECK"``) and ``reasons``: for ``CHECK`` every problem
        found, for ``ACCEPT`` every check that passed.

    Examples
    --------
    >>> verdict({"reached_threshold": True, "fit_percent": -45.1})
    {'status': 'CHECK', 'reasons': ['fit -45.1 % < 0: the simulated output is worse than its mean']}
    >>> verdict({"reached_threshold": False, "fit_percent": 90.0}, threshold=False)
    {'status': 'ACCEPT', 'reasons': ['fit 90.0 %']}
    >>> tests = {"whiteness_passed": False, "autocorrelation_passed": True,
    ...          "independence_passed": True, "whiteness_binds": False}
    >>> verdict({"residual_tests": tests}, threshold=False)["status"]
    'ACCEPT'
    >>> verdict({"residual_tests": tests | {"whiteness_binds": True}}, threshold=False)["reasons"]
    ['residuals not white (noise model or orders too small?)']
    """
    problems = []
    tests = summary.get("residual_tests")
    fit = summary.get("fit_percent")
    certified = summary.get("stop_reason") == "certified"  # the goal of stop = "certified"
    if threshold and not certified and not summary.get("reached_threshold", False):
        problems.append("uncertainty threshold not reached")
    white = tests is None or _white(tests)
    if tests is not None:
        if not white and not whiteness_excused(tests):
            problems.append("residuals not white (noise model or orders too small?)")
        if not tests["independence_passed"]:
            problems.append("residuals correlate with the input (plant dynamics missed?)")
    if fit is not None and not fit > 0.0:
        problems.append(f"fit {fit:.1f} % < 0: the simulated output is worse than its mean")
    if problems:
        return {"status": "CHECK", "reasons": problems}
    passed = ["threshold reached"] if threshold and not certified else []
    passed += [f"controller certified (robust index "
               f"{summary['certification']['robust_stability_index']:.2g})"
               ] if threshold and certified else []
    passed += [] if tests is None else ["residual tests pass"] if white else [
        "residuals independent of the input (not white: advisory for an open-loop plant "
        "apart from its noise model)"]
    passed += [f"fit {fit:.1f} %"] if fit is not None else []
    return {"status": "ACCEPT", "reasons": passed}


def whiteness_excused(tests: Mapping[str, Any]) -> bool:
    """Whether the ``residual_tests`` of a ``summary.json`` failed whiteness where it does not
    bind (``whiteness_binds`` false: :func:`identification.validity.whiteness_binds`; older
    folders lack the key and bind).

    Examples
    --------
    >>> failed = {"whiteness_passed": False, "autocorrelation_passed": True}
    >>> whiteness_excused(failed | {"whiteness_binds": False}), whiteness_excused(failed)
    (True, False)
    """
    return not _white(tests) and not tests.get("whiteness_binds", True)


def _white(tests: Mapping[str, Any]) -> bool:
    return bool(tests["whiteness_passed"] and tests["autocorrelation_passed"])


def recorded_verdict(summary: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The verdict a ``summary.json`` records, or :func:`verdict` of it for an older folder.

    ``satid identify`` folders (``stop_reason`` ``"measured data"``) leave the threshold out.
    ``None`` without a summary or one holding none of the checks.

    Examples
    --------
    >>> recorded_verdict({"verdict": {"status": "ACCEPT", "reasons": ["fit 97.0 %"]}})
    {'status': 'ACCEPT', 'reasons': ['fit 97.0 %']}
    >>> recorded_verdict({"stop_reason": "measured data", "fit_percent": -3.0})["status"]
    'CHECK'
    >>> recorded_verdict({}) is None
    True
    """
    if not summary:
        return None
    if isinstance(summary.get("verdict"), Mapping):
        return dict(summary["verdict"])
    if summary.get("residual_tests") is None and summary.get("fit_percent") is None:
        return None
    return verdict(summary, threshold=summary.get("stop_reason") != "measured data")


def verdict_lines(summary: Mapping[str, Any], threshold: bool = True) -> list[str]:
    """Lines stating the residual tests, the simulation fit, one verdict and any warnings.

    Parameters
    ----------
    summary : mapping
        A ``summary.json`` document; its ``residual_tests`` and ``fit_percent`` (older run
        folders lack them: those lines are left out; with ``noise_integrator`` the fit is of
        the 2 s-ahead prediction) and ``warnings`` (optional).
    threshold : bool
        As :func:`verdict`.

    Examples
    --------
    A campaign that reached its threshold with residuals that fail and a negative fit:

    >>> summary = {"reached_threshold": True, "fit_percent": -12.0,
    ...            "residual_tests": {"passed": False, "whiteness_passed": False,
    ...                               "autocorrelation_passed": False,
    ...                               "independence_passed": True,
    ...                               "ljung_box_p_value": 1.2e-9, "alpha": 0.01},
    ...            "warnings": ["wheel 0 crosses zero speed in experiment 3"]}
    >>> print("\\n".join(verdict_lines(summary)))  # doctest: +NORMALIZE_WHITESPACE
    residual tests            FAIL  (whiteness p = 1.2e-09, autocorrelation FAIL,
                              independence PASS)
    simulation fit            -12.0 %  (all data)
    verdict                   CHECK: residuals not white (noise model or orders too small?);
                              fit -12.0 % < 0: the simulated output is worse than its mean
    warning                   wheel 0 crosses zero speed in experiment 3

    The same tests of an open-loop BJ fit, whose whiteness is advisory:

    >>> summary["residual_tests"]["whiteness_binds"] = False
    >>> print("\\n".join(verdict_lines(summary)[::2]))  # doctest: +NORMALIZE_WHITESPACE
    residual tests            FAIL  (whiteness p = 1.2e-09, autocorrelation FAIL,
                              independence PASS; whiteness advisory: an open-loop plant apart
                              from its noise model)
    verdict                   CHECK: fit -12.0 % < 0: the simulated output is worse than its
                              mean

    A ``stop = "certified"`` campaign ends when its controller is certified, which is its
    verdict (the uncertainty threshold is not its goal):

    >>> summary = {"stop_reason": "certified", "reached_threshold": False, "fit_percent": 97.0,
    ...            "certification": {"certified": True, "robust_stability_index": 0.33}}
    >>> verdict_lines(summary)[-1]
    'verdict                   ACCEPT: controller certified (robust index 0.33), fit 97.0 %'
    """
    lines = []
    tests = summary.get("residual_tests")
    fit = summary.get("fit_percent")
    if tests is not None:
        advisory = ("; whiteness advisory: an open-loop plant apart from its noise model"
                    if whiteness_excused(tests) else "")
        lines.append(
            f"residual tests            {_pass(tests['passed'])}  (whiteness p = "
            f"{tests['ljung_box_p_value']:.2g}, autocorrelation "
            f"{_pass(tests['autocorrelation_passed'])}, independence "
            f"{_pass(tests['independence_passed'])}{advisory})")
    if fit is not None:
        basis = "2 s prediction, all data" if summary.get("noise_integrator") else "all data"
        lines.append(f"simulation fit            {fit:.1f} %  ({basis})")
    if tests is not None or fit is not None:
        outcome = verdict(summary, threshold)
        joiner = "; " if outcome["status"] == "CHECK" else ", "
        lines.append(f"verdict                   {outcome['status']}: "
                     f"{joiner.join(outcome['reasons'])}")
    lines += [f"warning                   {text}" for text in summary.get("warnings", [])]
    return lines


def truth_table(rows: Sequence[Mapping[str, Any]],
                modes: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """Identified modes against the truth modes they are paired with (``mode_errors``, whose
    identified modes are the physical ones), then the other ``modes`` with their class.

    Examples
    --------
    >>> print("\\n".join(truth_table([{"kind": "pole", "truth_hz": 1.4376,
    ...     "identified_hz": 1.4376, "identified_sd_hz": 1.2e-05, "error_percent": -0.002,
    ...     "truth_damping": 0.018, "identified_damping": 0.018}], [{"kind": "zero",
    ...     "frequency_hz": 7.598, "frequency_sd_hz": 0.27, "damping": -0.086,
    ...     "damping_sd": 0.014, "class": "non_minimum_phase"}])))
    mode    truth Hz  ident. Hz     ± sd  error %  truth ζ  ident. ζ
    pole      1.4376     1.4376  1.2e-05   -0.002   0.0180    0.0180
    not physical (left out of synthesis, trades and truth scores):
    mode    ident. Hz     ± sd  ident. ζ     ± sd  class
    zero       7.5980     0.27   -0.0860    0.014  non-minimum phase
    """
    lines = [f"{'mode':6} {'truth Hz':>9} {'ident. Hz':>10} {'± sd':>8} {'error %':>8} "
             f"{'truth ζ':>8} {'ident. ζ':>9}"]
    for row in rows:
        if row["identified_hz"] is None:
            lines.append(f"{row['kind']:6} {row['truth_hz']:9.4f} {'not found':>10}")
            continue
        lines.append(
            f"{row['kind']:6} {row['truth_hz']:9.4f} {row['identified_hz']:10.4f} "
            f"{sd(row['identified_sd_hz']):>8} {row['error_percent']:8.3f} "
            f"{row['truth_damping']:8.4f} {row['identified_damping']:9.4f}"
        )
    return lines + _other_modes(modes)


def mode_table(modes: Sequence[Mapping[str, Any]]) -> list[str]:
    """The physical modes with their standard deviations, then the others with their class.

    ``modes`` is ``summary.json``'s; an entry without ``class`` (an older run folder) counts
    as physical.

    Examples
    --------
    >>> print("\\n".join(mode_table([{"kind": "pole", "frequency_hz": 1.4376,
    ...     "frequency_sd_hz": 1.2e-05, "damping": 0.018, "damping_sd": 3.4e-06,
    ...     "class": "physical"}, {"kind": "pole", "frequency_hz": 3.5542,
    ...     "frequency_sd_hz": 0.044, "damping": 0.142, "damping_sd": 0.017,
    ...     "class": "cancelling"}])))
    mode    ident. Hz     ± sd  ident. ζ     ± sd
    pole       1.4376  1.2e-05    0.0180  3.4e-06
    not physical (left out of synthesis, trades and truth scores):
    mode    ident. Hz     ± sd  ident. ζ     ± sd  class
    pole       3.5542    0.044    0.1420    0.017  cancelling
    """
    physical = [m for m in modes if m.get("class", "physical") == "physical"]
    return [_MODE_HEADER] + [_mode_row(m) for m in physical] + _other_modes(modes)


def _mode_row(m: Mapping[str, Any]) -> str:
    return (f"{m['kind']:6} {m['frequency_hz']:10.4f} {sd(m['frequency_sd_hz']):>8} "
            f"{m['damping']:9.4f} {sd(m['damping_sd']):>8}")


_MODE_HEADER = f"{'mode':6} {'ident. Hz':>10} {'± sd':>8} {'ident. ζ':>9} {'± sd':>8}"


def _other_modes(modes: Sequence[Mapping[str, Any]]) -> list[str]:
    """The modes that are not physical, each with its class (none: no lines)."""
    others = [m for m in modes if m.get("class", "physical") != "physical"]
    if not others:
        return []
    return (["not physical (left out of synthesis, trades and truth scores):",
             f"{_MODE_HEADER}  class"]
            + [f"{_mode_row(m)}  {MODE_CLASS_LABELS.get(m['class'], m['class'])}" for m in others])
