"""The spacecraft's physical parametrisation against independent references: the Exudyn
linearisation (the hub-with-wings model), the study's values (identification from data read
exactly through the gyro), and where the parameters show (summary, report, export)."""

from __future__ import annotations

import dataclasses
import io
import json

import numpy as np
import pytest
import scipy.io
from scipy import stats

from gyro import Gyro, GyroConfig
from identification import Experiment, fit_armax, fit_greybox
from identification.excitation import ActuatorLimits, log_chirp, white_noise
from runs.campaign import run_study
from runs.commands.export import export_model, read_model, read_physical
from runs.experimenters.truth import sampled_output
from runs.physical import (
    _bounds,
    _model_function,
    _names,
    effective_tied_truth,
    gyro_sensor,
    identify_physical,
    physical_rows,
    physical_summary,
    physical_truth,
    result_truth,
    roll_model,
    wing_geometry,
)
from runs.report import page
from runs.report import physical as report_physical
from runs.study import StudyConfig
from spacecraft import SpacecraftConfig, frequency_response, linear_model

PERIOD = 0.05


def _two_wings(k0: float, k1: float, mass0: float = 1.0) -> SpacecraftConfig:
    config = SpacecraftConfig()
    first, second = config.panels
    return dataclasses.replace(config, panels=(
        dataclasses.replace(first, hinge_stiffness=k0, mass=mass0),
        dataclasses.replace(second, hinge_stiffness=k1)))


def _hinge(truth: dict[str, float], index: str) -> tuple[float, float, float]:
    return tuple(truth[f"spacecraft.panels[{index}].hinge_{part}"]
                 for part in ("inertia", "stiffness", "damping"))


@pytest.mark.parametrize("config", [SpacecraftConfig(), _two_wings(2.0, 4.5, mass0=1.3)])
def test_hub_with_wings_model_equals_the_exudyn_linearisation(config):
    truth = physical_truth(config)
    wings, mass = wing_geometry(config)
    tied = len({(p.mass, p.hinge_stiffness, p.hinge_damping) for p in config.panels}) == 1
    hinge = [_hinge(truth, "*")] if tied else [_hinge(truth, "0"), _hinge(truth, "1")]
    model = roll_model(truth["inertia_xx"], hinge, wings, mass, tied=tied)
    f = np.geomspace(0.01, 8.0, 60)
    ratio = frequency_response(model, f) / frequency_response(linear_model(config), f)
    assert np.max(np.abs(ratio - 1.0)) < 1e-7


def _campaign_like(config: SpacecraftConfig, seed: int) -> list[Experiment]:
    """A white-noise and a chirp record through the exact truth model, with gyro noise."""
    gyro = GyroConfig()
    plant = linear_model(config)
    limits = ActuatorLimits(0.007, 0.05)
    rng = np.random.default_rng(seed)
    out = []
    for index, excitation in enumerate((white_noise((0.05, 5.0), 120.0, PERIOD, limits, rng),
                                        log_chirp((0.05, 5.0), 120.0, PERIOD, limits))):
        still = np.zeros(((len(excitation) + 1) * 2, 3))
        noise = Gyro(gyro, np.random.default_rng([seed, index])).measure(
            still, PERIOD / 2).delta_angle[: len(excitation), 0]
        y = sampled_output(plant, gyro, PERIOD, excitation.u) + noise
        out.append(Experiment(excitation.u, y, PERIOD))
    return out


@pytest.mark.parametrize(("config", "tied"), [(SpacecraftConfig(), True),
                                              (_two_wings(2.0, 4.0), False)])
def test_identified_parameters_cover_the_study_values(config, tied):
    data = _campaign_like(config, 3)
    black_box = fit_armax(data, 8, 8, 8, 1)
    result = identify_physical(data, black_box, config, GyroConfig(), (0.05, 5.0))
    assert result.tied is tied
    assert result.model.converged and not result.model.warnings
    truth = physical_truth(config, result.order)
    for name, value in result.model.parameters.items():
        assert abs(value - truth[name]) < 4.0 * result.model.sd[name], name
        assert result.model.sd[name] < 0.01 * truth[name], name
    if not tied:  # each wing is told apart: the stiffer one is panels[1]
        assert result.split_statistic > result.split_bound


# identify_physical's values and sd on the records of the test above (seed 3), made by the
# code before the speed-ups (b44d6cc: an output-error stage first, a forward-difference
# Jacobian of the noise coefficients too, every score start computed, an 18-term Taylor
# series and a second exponential per sampling), with its score or split statistic.
_REFERENCE = {
    "equal": (5.063053685146449, {
        "inertia_xx": (0.5723456159942071, 0.0002829114520295141),
        "spacecraft.panels[*].hinge_inertia": (0.12005106810541626, 0.00014134952875495852),
        "spacecraft.panels[*].hinge_stiffness": (3.033757717281003, 0.002496801502404137),
        "spacecraft.panels[*].hinge_damping": (0.012070728131669308, 1.2288209770318135e-05)}),
    "unequal": (15013.60554598162, {
        "inertia_xx": (0.5723314382791339, 0.00026199254590394516),
        "spacecraft.panels[*].hinge_inertia": (0.1200394626403826, 0.00012012434645316157),
        "spacecraft.panels[0].hinge_stiffness": (2.000482233784929, 0.0023012636755524235),
        "spacecraft.panels[0].hinge_damping": (0.01213589661991406, 5.3125383886567686e-05),
        "spacecraft.panels[1].hinge_stiffness": (4.00240551193107, 0.0029089870350953173),
        "spacecraft.panels[1].hinge_damping": (0.012021810689274244, 3.5872717914115964e-05)}),
}


@pytest.mark.parametrize(("config", "case"), [(SpacecraftConfig(), "equal"),
                                              (_two_wings(2.0, 4.0), "unequal")])
def test_the_faster_fit_gives_the_values_of_the_reference_fit(config, case):
    """The same model choice, every value within 0.01 sd and every sd within 0.1 % of the
    unoptimised code's (a search that stops on a relative cost decrease of 1e-7 is itself
    only that precise: the two codes take slightly different paths to the same minimum)."""
    data = _campaign_like(config, 3)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                               (0.05, 5.0))
    statistic, reference = _REFERENCE[case]
    assert result.tied is (case == "equal")
    if result.tied:
        assert result.score == pytest.approx(statistic, rel=1e-4)
    else:  # the per-wing fit made straight from the black box's two zeros
        assert result.split_test == "Wald"
        assert result.split_statistic == pytest.approx(_WALD_UNEQUAL, rel=1e-3)
        assert result.split_bound == pytest.approx(10.0 * stats.chi2.isf(1e-4, 2))
    _assert_reference(result, reference)


_WALD_UNEQUAL = 2316952.1171902786
"""The Wald statistic of equal wings of the direct per-wing fit of the 2 / 4 N m/rad case
(9d74d0b); its likelihood-ratio statistic is ``_REFERENCE["unequal"][0]``."""


def _identify_unequal_wings():
    """identify_physical on the 2 / 4 N m/rad wings' records of the reference (seed 3)."""
    data = _campaign_like(_two_wings(2.0, 4.0), 3)
    return identify_physical(data, fit_armax(data, 8, 8, 8, 1), _two_wings(2.0, 4.0),
                             GyroConfig(), (0.05, 5.0))


def _assert_reference(result, reference: dict[str, tuple[float, float]]) -> None:
    assert list(result.model.parameters) == list(reference)
    for name, (value, sd) in reference.items():
        assert abs(result.model.parameters[name] - value) < 0.01 * sd, name
        assert result.model.sd[name] == pytest.approx(sd, rel=1e-3), name


def test_unequal_wings_the_black_box_resolves_take_one_per_wing_fit(monkeypatch):
    """The black box shows one zero per wing (2 and 4 N m/rad): the per-wing fit is made
    straight from them and is the only grey-box fit (no tied fit, no restart)."""
    import runs.physical

    original, calls = runs.physical.fit_greybox, []

    def counted(*args, **kwargs):
        calls.append(sorted(args[2]))
        return original(*args, **kwargs)

    monkeypatch.setattr(runs.physical, "fit_greybox", counted)
    result = _identify_unequal_wings()
    assert not result.tied and result.split_test == "Wald"
    assert calls == [sorted(_REFERENCE["unequal"][1])]


def test_equal_wings_a_black_box_shows_as_two_zeros_keep_the_tied_model(monkeypatch):
    """Equal default wings (seed 12) whose black box is made to show two
    resolved zeros 5 % either side of the one it found (its pole moved with the lower one,
    so the start's hinge inertia is the black box's).  The direct per-wing fit converges
    unflagged with a Wald statistic of 25.7, above the likelihood-ratio bound of 18.4 but not
    ten times it: the tied path decides, and its likelihood-ratio test (7.7) keeps the tied
    model (with the bound alone the split would stand, every value 3-3.5 sd off)."""
    import runs.physical

    original = runs.physical._black_box_start

    def two_zeros(usable):
        mode = original(usable)
        (f, zeta), *_ = mode["zeros"]
        return dict(mode, resolved=True, zeros=[(0.95 * f, zeta), (1.05 * f, zeta)],
                    pole_hz=0.95 * mode["pole_hz"])

    direct, found = runs.physical._direct_split, []

    def recorded(*args, **kwargs):
        found.append(direct(*args, **kwargs))
        return found[-1]

    monkeypatch.setattr(runs.physical, "_black_box_start", two_zeros)
    monkeypatch.setattr(runs.physical, "_direct_split", recorded)
    data = _campaign_like(SpacecraftConfig(), 12)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), SpacecraftConfig(),
                               GyroConfig(), (0.05, 5.0))
    (fit, wald), = found  # the direct fit converged unflagged, between the bound and 10x it
    assert fit.converged and not fit.warnings
    assert stats.chi2.isf(1e-4, 2) < wald < 10.0 * stats.chi2.isf(1e-4, 2)
    assert result.tied and result.split_test == "likelihood-ratio"
    assert result.split_statistic < result.split_bound


def test_a_flagged_direct_per_wing_fit_is_made_again_by_the_tied_path(monkeypatch):
    """The direct per-wing fit, like a joint tied one, may be a local
    minimum; when the adequacy check flags it (forced here, for the first fit only), the
    identification is made again by the tied path, whose unflagged result stands: the
    reference values, unflagged."""
    import runs.physical

    original, joints, checked = runs.physical._identify, [], []

    def spied(*args, **kwargs):
        joints.append(kwargs.get("joint", True))
        return original(*args, **kwargs)

    def first_flagged(fit, box, experiments):
        checked.append(fit)
        return "stand-in: inadequate" if len(checked) == 1 else None

    monkeypatch.setattr(runs.physical, "_identify", spied)
    monkeypatch.setattr(runs.physical, "_inadequacy", first_flagged)
    result = _identify_unequal_wings()
    assert joints == [True, False] and len(checked) == 2
    assert not result.tied and result.split_test == "likelihood-ratio"
    assert not result.model.warnings
    _assert_reference(result, _REFERENCE["unequal"][1])


@pytest.mark.parametrize("retry", ["flagged", "raises"])
def test_a_flagged_direct_per_wing_fit_whose_retry_fails_keeps_its_flag(monkeypatch, retry):
    """When the tied path's result is flagged as well, or the retry raises, the direct fit
    stands with the adequacy check's warning (never a value without its flag)."""
    import runs.physical

    original = runs.physical._identify

    def retried(*args, **kwargs):
        if retry == "raises" and kwargs.get("joint", True) is False:
            raise ValueError("stand-in: the retry ran off")
        return original(*args, **kwargs)

    monkeypatch.setattr(runs.physical, "_identify", retried)
    monkeypatch.setattr(runs.physical, "_inadequacy", lambda *args: "stand-in: inadequate")
    result = _identify_unequal_wings()
    assert result.split_test == "Wald"
    assert result.model.warnings == ("stand-in: inadequate",)


def test_a_direct_per_wing_fit_that_does_not_converge_gives_way_to_the_tied_path(
        monkeypatch):
    """With one joint iteration the straight per-wing fit cannot converge: the tied path
    (its output-error stage, the joint one capped too) then decides by the likelihood-ratio
    test, at the reference statistic and values."""
    import runs.physical

    monkeypatch.setattr(runs.physical, "_JOINT_ITERATIONS", 1)
    result = _identify_unequal_wings()
    statistic, reference = _REFERENCE["unequal"]
    assert not result.tied and result.split_test == "likelihood-ratio"
    assert result.split_statistic == pytest.approx(statistic, rel=1e-4)
    _assert_reference(result, reference)


def _assert_equal_wings_reference() -> None:
    """The default (equal) wings identified tied, unflagged, at the reference values."""
    data = _campaign_like(SpacecraftConfig(), 3)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), SpacecraftConfig(),
                               GyroConfig(), (0.05, 5.0))
    assert result.tied and result.model.converged and not result.model.warnings
    assert result.split_test is None  # the score test kept the tied model: no split compared
    for name, (value, sd) in _REFERENCE["equal"][1].items():
        assert abs(result.model.parameters[name] - value) < 0.01 * sd, name


def test_a_joint_tied_fit_that_ends_flagged_is_made_again_with_the_output_error_stage(
        monkeypatch):
    """One joint iteration cannot converge: the tied fit is then made again with the
    output-error stage first, and gives the reference values, unflagged (without the
    fallback it would end "did not converge")."""
    import runs.physical

    monkeypatch.setattr(runs.physical, "_JOINT_ITERATIONS", 1)
    _assert_equal_wings_reference()


def test_a_joint_tied_fit_that_fails_is_made_again_with_the_output_error_stage(monkeypatch):
    """B draw 52's sibling, B draw 178: a trial point of the joint tied search could not be
    sampled (LinAlgError from np.poly) and the whole identification failed, where the
    output-error stage first gives the per-wing fit.  A joint fit that raises is now made
    again that way: the reference values, unflagged."""
    import runs.physical

    original = runs.physical.fit_greybox

    def joint_fails(*args, **kwargs):
        if kwargs.get("initial_noise") is runs.physical._WHITE:
            raise np.linalg.LinAlgError("Array must not contain infs or NaNs")
        return original(*args, **kwargs)

    monkeypatch.setattr(runs.physical, "fit_greybox", joint_fails)
    _assert_equal_wings_reference()


def test_a_retry_that_fails_keeps_the_first_result(monkeypatch):
    """The identification is made again from the output-error stage when the black box
    beats the tied answer; when that retry raises, the first result stands (it was lost:
    the draw became "not identified")."""
    import runs.physical

    original = runs.physical._identify

    def retry_fails(*args, **kwargs):
        if kwargs.get("joint", True) is False:
            raise ValueError("stand-in: the retry ran off")
        return original(*args, **kwargs)

    monkeypatch.setattr(runs.physical, "_identify", retry_fails)
    monkeypatch.setattr(runs.physical, "_against_black_box", lambda fit, box: (1.0, 0.0))
    data = _campaign_like(SpacecraftConfig(), 3)
    black_box = fit_armax(data, 8, 8, 8, 1)
    first = original(data, black_box, SpacecraftConfig(), GyroConfig(), (0.05, 5.0))
    result = identify_physical(data, black_box, SpacecraftConfig(), GyroConfig(), (0.05, 5.0))
    assert result.tied
    assert result.model.parameters == first.model.parameters


def test_a_tied_answer_the_black_box_beats_is_made_again_with_the_output_error_stage(
        monkeypatch):
    """Review M5: a joint tied fit that stops early but unflagged (one iteration, its
    convergence and warnings forced clean: a stand-in for a local joint minimum) predicts
    worse than the black box beyond the bound; the identification is made again from the
    output-error stage and gives the reference values, unflagged.  Without the rerun the
    one-iteration fit would be the answer."""
    import runs.physical

    original = runs.physical.fit_greybox

    def stopped_early(*args, **kwargs):
        if kwargs.get("initial_noise") is runs.physical._WHITE:
            fit = original(*args, **{**kwargs, "max_iterations": 1})
            return dataclasses.replace(fit, converged=True, warnings=())
        return original(*args, **kwargs)

    monkeypatch.setattr(runs.physical, "fit_greybox", stopped_early)
    data = _campaign_like(SpacecraftConfig(), 3)
    black_box = fit_armax(data, 8, 8, 8, 1)
    result = identify_physical(data, black_box, SpacecraftConfig(), GyroConfig(), (0.05, 5.0))
    assert result.tied and result.model.converged and not result.model.warnings
    for name, (value, sd) in _REFERENCE["equal"][1].items():
        assert abs(result.model.parameters[name] - value) < 0.01 * sd, name


def test_rows_carry_units_truth_and_the_fit_flags():
    config = SpacecraftConfig()
    data = _campaign_like(config, 4)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                               (0.05, 5.0))
    rows, warnings = physical_rows(result, physical_truth(config))
    assert [r["unit"] for r in rows] == ["kg m^2", "kg m^2", "N m/rad", "N m s/rad"]
    assert all(r["flag"] == "ok" and r["truth"] is not None for r in rows) and warnings == []
    flagged = dataclasses.replace(result, model=dataclasses.replace(
        result.model, warnings=("grey-box parameter x is at its bound",)))
    rows, warnings = physical_rows(flagged, None)
    assert all(r["flag"] == "check" and r["truth"] is None for r in rows)
    assert warnings == ["physical parameters: grey-box parameter x is at its bound"]


def test_run_summary_report_and_export_hold_the_physical_parameters(tmp_path):
    study = StudyConfig.from_dict({"identification": {"white_noise_duration": 60.0,
                                                      "max_iterations": 1}})
    _, summary = run_study(study, tmp_path, report=False)
    names = [row["name"] for row in summary["physical"]]
    assert names[0] == "inertia_xx" and "spacecraft.panels[*].hinge_stiffness" in names
    assert "Physical parameters</h2>" in "".join(page._physical_section(summary))
    [(stem, build, _)] = report_physical.figure_plan(summary)
    assert stem == "physical" and len(build().axes[0].lines) >= len(names)
    model, f_hz = read_model(tmp_path)
    physical = read_physical(tmp_path)
    document = json.loads(export_model(model, f_hz, "json", physical))
    assert [r["name"] for r in document["physical"]] == names
    assert np.array(document["physical_state_space"]["A"]).shape == (3, 3)
    mat = scipy.io.loadmat(io.BytesIO(export_model(model, f_hz, "mat", physical)))
    np.testing.assert_array_equal(mat["PhysicalValues"][0],
                                  [r["value"] for r in summary["physical"]])
    csv = export_model(model, f_hz, "csv", physical).decode()
    assert "# inertia_xx," in csv and "# physical state space A = " in csv


def test_mirror_wings_are_ranked_by_clamped_frequency_whatever_the_study_calls_them():
    """The roll rate of two mirror-image wings cannot say which is which: the estimate is the
    same bits whether the study calls the stiffer wing panels[0] or panels[1] (nothing is
    read from the study's stiffness), the rows are ranked by clamped frequency and say so,
    and the truth column is ranked the same way."""
    config, swapped = _two_wings(2.0, 4.0), _two_wings(4.0, 2.0)
    data = _campaign_like(config, 3)
    black_box = fit_armax(data, 8, 8, 8, 1)
    one = identify_physical(data, black_box, config, GyroConfig(), (0.05, 5.0))
    other = identify_physical(data, black_box, swapped, GyroConfig(), (0.05, 5.0))
    assert one.order == "frequency" and one.model.parameters == other.model.parameters
    assert "spacecraft.panels[*].hinge_inertia" in one.model.parameters
    rows, warnings = physical_rows(other, physical_truth(swapped, other.order))
    assert any("which wing is which is not determined by the data" in w for w in warnings)
    by_name = {row["name"]: row for row in rows}
    assert by_name["spacecraft.panels[0].hinge_stiffness"]["order"] == "clamped frequency"
    assert by_name["spacecraft.panels[0].hinge_stiffness"]["truth"] == 2.0
    assert "order" not in by_name["inertia_xx"]
    for row in rows:
        assert abs(row["value"] - row["truth"]) < 4.0 * row["sd"], row["name"]


def test_tied_values_kept_because_the_per_wing_fit_failed_are_flagged(monkeypatch):
    """Unequal wings whose per-wing fit cannot be made: the tied values average the wings, so
    they are returned with a warning (every row flagged), never as clean estimates."""
    import runs.physical

    config = _two_wings(2.0, 4.0)
    data = _campaign_like(config, 3)
    monkeypatch.setattr(runs.physical, "_split_fit", lambda *args, **kwargs: None)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                               (0.05, 5.0))
    assert result.tied
    assert any("the per-wing fit failed" in w for w in result.model.warnings)
    rows, _ = physical_rows(result, physical_truth(config))
    assert rows and all(row["flag"] == "check" for row in rows)
    # a flagged fit's truth column is the study's: no effective values are fitted from it
    monkeypatch.setattr(runs.physical, "effective_tied_truth", _never)
    assert result_truth(result, data, config, GyroConfig()) == physical_truth(config, "tied")


def _never(*args, **kwargs):
    raise AssertionError("called")


def _run_off(monkeypatch, inertia: float, stiffness: float) -> None:
    """Force every tied grey-box fit to end at hinge ``inertia`` and ``stiffness`` (the tied
    path taken even where the black box resolves one zero per wing)."""
    import runs.physical

    original = runs.physical.fit_greybox
    names = {"spacecraft.panels[*].hinge_inertia": inertia,
             "spacecraft.panels[*].hinge_stiffness": stiffness}

    def run_off(*args, **kwargs):
        fit = original(*args, **kwargs)
        if not set(names) <= set(fit.names):
            return fit
        values = np.array(fit.values, dtype=float)
        for name, value in names.items():
            values[fit.names.index(name)] = value
        return dataclasses.replace(fit, values=values)

    monkeypatch.setattr(runs.physical, "fit_greybox", run_off)
    monkeypatch.setattr(runs.physical, "_direct_split", lambda *args, **kwargs: None)
    monkeypatch.setattr(runs.physical, "_split_fit", _never)


@pytest.mark.parametrize(("inertia", "stiffness"), [(2.05e32, 7.28e-213), (1e30, 1e-300),
                                                    (0.18, 0.0), (np.inf, 3.0),
                                                    (0.18, 1e10)])
def test_a_tied_fit_that_runs_off_to_a_hinge_without_a_clamped_mode_is_refused(
        monkeypatch, inertia, stiffness):
    """B draw 52 of the physical benchmark: a tied fit ran off to a hinge inertia of 2e32 and
    a stiffness of 7e-213 (a clamped mode at 6e-123 rad/s).  Such a fit, and one whose
    ratio k / I underflows to 0, or is infinite, or puts the clamped mode above the
    Nyquist frequency, is refused with a ValueError naming its values (no per-wing stage
    is started from it: it once divided by zero), which the run summary turns into one
    warning and no rows."""
    config = _two_wings(2.0, 4.0)
    data = _campaign_like(config, 3)
    _run_off(monkeypatch, inertia, stiffness)
    with pytest.raises(ValueError, match="ran off to a hinge with no clamped mode"):
        identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                          (0.05, 5.0))


def test_the_summary_of_a_run_off_fit_is_one_warning_and_no_rows(monkeypatch):
    study = StudyConfig()
    data = _campaign_like(study.spacecraft, 3)
    _run_off(monkeypatch, 2.05e32, 7.28e-213)
    summary = physical_summary(study, data, fit_armax(data, 8, 8, 8, 1), True)
    assert summary.rows == [] and summary.model is None
    assert len(summary.warnings) == 1
    assert summary.warnings[0].startswith("physical parameters: not identified (the tied "
                                          "grey-box fit ran off")


def test_a_truth_that_cannot_be_fitted_costs_the_truth_column_not_the_run(monkeypatch):
    """The effective values of a tied fit are a fit of their own; when it fails, the rows
    keep the study's values as their truth and a warning says so (it once raised out of
    the run's summary)."""
    import runs.physical

    def refuse(*args, **kwargs):
        raise ValueError("unidentifiable parametrisation: stand-in")

    study = StudyConfig()
    data = _campaign_like(study.spacecraft, 3)
    monkeypatch.setattr(runs.physical, "result_truth", refuse)
    summary = physical_summary(study, data, fit_armax(data, 8, 8, 8, 1), True)
    truth = physical_truth(study.spacecraft, "tied")
    assert summary.rows and all(row["truth"] == truth[row["name"]] for row in summary.rows)
    assert summary.warnings == ["physical parameters: the truth of the common (*) rows is the "
                                "wings' mean, not the tied fit's effective values, which could "
                                "not be fitted (unidentifiable parametrisation: stand-in)"]


def _resonance(f_hz: float, zeta: float) -> list[complex]:
    s = 2 * np.pi * f_hz * (-zeta + 1j * np.sqrt(1 - zeta**2))
    return [np.exp(s * PERIOD), np.exp(np.conj(s) * PERIOD)]


def test_the_start_keeps_close_wing_zeros_about_their_antisymmetric_pole():
    """Two wings 4 % apart (B draw 52's black box): resolved zeros at 1.210 and 1.259 Hz with
    the antisymmetric flap's pole at 1.239 Hz between them and the coupled pole at 1.497
    Hz, plus an over-fitted pole/zero pair on one root at 3.068 Hz.  The start takes both
    wing zeros (resolved) and the pole above the lowest, the antisymmetric one, and leaves
    the cancelling pair out; a rule of 3 % in frequency called both wing zeros cancelled
    and gave no start."""
    from identification.model import ArmaxModel
    from runs.physical import _black_box_start, _usable_modes

    poles = [(1.2388, 0.0191), (1.4972, 0.0172), (3.0677, 0.0216)]
    zeros = [(1.2103, 0.0263), (1.2594, 0.0067), (3.0677, 0.0216)]
    a = np.real(np.poly([r for f, z in poles for r in _resonance(f, z)]))
    b = np.concatenate([[0.0], np.real(np.poly([r for f, z in zeros for r in _resonance(f, z)]))])
    model = ArmaxModel.from_polynomials(a, b, [1.0], dt=PERIOD)  # no parameter uncertainty
    usable = _usable_modes(model, (0.05, 5.0))
    assert sorted((m.kind, round(m.frequency_hz, 4), sure) for m, sure in usable) == [
        ("pole", 1.2388, True), ("pole", 1.4972, True), ("zero", 1.2103, True),
        ("zero", 1.2594, True)]
    start = _black_box_start(usable)
    assert start is not None and start["resolved"]
    assert [round(f, 4) for f, _ in start["zeros"]] == [1.2103, 1.2594]
    assert round(start["pole_hz"], 4) == 1.2388


def _draw(seed: int) -> SpacecraftConfig:
    """Two wings of one geometry, each stiffness lognormal (sigma 0.3) and damping ratio
    uniform in 0.3-5 % (the structure population's wings)."""
    rng = np.random.default_rng([seed, 23])
    config = SpacecraftConfig()
    inertia = physical_truth(config)["spacecraft.panels[0].hinge_inertia"]
    panels = []
    for panel in config.panels:
        k = panel.hinge_stiffness * float(np.exp(0.3 * rng.normal()))
        zeta = float(rng.uniform(0.003, 0.05))
        panels.append(dataclasses.replace(panel, hinge_stiffness=k,
                                          hinge_damping=2.0 * zeta * np.sqrt(k * inertia)))
    return dataclasses.replace(config, panels=tuple(panels))


def test_dispersed_wings_stiffness_intervals_cover_binomially():
    """N = 12 seeded draws: every unflagged stiffness (per wing, ranked, or the tied mean) and
    inertia_xx inside its 95 % interval in at least 9 of 12 (a calibrated interval fails this
    with probability 0.2 %, Binomial(12, 0.95)); per-wing stiffness within 2 % RMS; at most
    one draw flagged."""
    covered: dict[str, list[bool]] = {"stiffness": [], "inertia_xx": []}
    errors, flagged = [], 0
    for seed in range(12):
        config = _draw(seed)
        data = _campaign_like(config, 100 + seed)
        result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                                   (0.05, 5.0))
        if result.model.warnings:
            flagged += 1
            continue
        truth = physical_truth(config, result.order)
        for name, value in result.model.parameters.items():
            key = "inertia_xx" if name == "inertia_xx" else name.rsplit("_", 1)[-1]
            if key in covered:
                covered[key].append(abs(value - truth[name]) <= 1.96 * result.model.sd[name])
            if key == "stiffness" and not result.tied:
                errors.append(value / truth[name] - 1.0)
    assert flagged <= 1
    for key, hits in covered.items():
        assert sum(hits) >= stats.binom.ppf(0.002, len(hits), 0.95), key
    assert len(errors) >= 12 and np.sqrt(np.mean(np.square(errors))) < 0.02


def test_a_tied_fit_of_unequal_wings_estimates_its_effective_values_not_the_mean():
    """Wings 2.95 and 3.11 N m/rad, 0.3 % and 2 % damping ratio, fitted tied on N = 6 seeded
    data sets: every value is within 3.29 sd (two-sided 1e-3 each, 24 values) of the
    effective values, while the damping is more than 5 sd above the wings' mean in every
    one (it averages about 19 sd): the mean is not what the tied fit estimates."""
    config = SpacecraftConfig()
    config = dataclasses.replace(config, panels=tuple(
        dataclasses.replace(p, hinge_stiffness=k, hinge_damping=c)
        for p, k, c in zip(config.panels, (2.95, 3.11), (0.003, 0.02), strict=True)))
    wings, mass = wing_geometry(config)
    mean = physical_truth(config)
    names = _names(True, 2)
    for seed in range(6):
        data = _campaign_like(config, 300 + seed)
        fit = fit_greybox(data, _model_function(wings, mass, True, 1.0),
                          {name: mean[name] for name in names}, bounds=_bounds(names, wings),
                          sensor=gyro_sensor(GyroConfig(), PERIOD), noise=(1, 0))
        effective = effective_tied_truth(data, config, GyroConfig(), fit.parameters,
                                         (fit.discrete.c, fit.discrete.d))
        for name in names:
            assert abs(fit.parameters[name] - effective[name]) < 3.29 * fit.sd[name], name
        damping = names[-1]
        assert fit.parameters[damping] - mean[damping] > 5.0 * fit.sd[damping]


def test_a_fit_worse_than_the_black_box_is_flagged():
    """Wings 2 and 4 N m/rad seen by 240 s of data and an ARMAX(8) that resolves one wing
    zero: the per-wing search ends in a local minimum that predicts worse than the black box,
    and the warning says its values are not estimates (so every row is flagged)."""
    config = _two_wings(2.0, 4.0)
    data = _campaign_like(config, 5)
    result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                               (0.05, 5.0))
    assert any("predicts the data worse than the black box" in w for w in result.model.warnings)
    rows, _ = physical_rows(result, None)
    assert {row["flag"] for row in rows} == {"check"}


def test_equal_wings_are_rarely_split():
    """N = 12 seeded data sets of the default (equal) wings: the per-wing model at most twice
    (the score test's 5 % level, then the likelihood-ratio test; 3 or more in 12 has
    probability 2 % at a 5 % rate), and no correct fit flagged by the adequacy check (its
    level 1e-3: one or more in 12 has probability 1.2 %)."""
    config = SpacecraftConfig()
    split = flagged = 0
    for seed in range(12):
        data = _campaign_like(config, 200 + seed)
        result = identify_physical(data, fit_armax(data, 8, 8, 8, 1), config, GyroConfig(),
                                   (0.05, 5.0))
        split += not result.tied
        flagged += any("worse than the black box" in w for w in result.model.warnings)
    assert split <= 2
    assert flagged == 0
