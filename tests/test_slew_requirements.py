"""Time-domain controller requirements: ``max_overshoot_percent`` and ``max_settling_s``.

The design checks them on the linear step on the identified model; the validation checks them
on the nonlinear slew on the truth.  References: the step response of the same closed loop by
python-control, and the analytic overshoot and settling time of simple responses.
"""

from __future__ import annotations

import dataclasses
import math

import control
import numpy as np
import pytest

from acs import synthesize
from acs.requirements import Requirements
from acs.synthesis import StepResponse, rigid_body_model, settling_time
from identification import SettingError
from runs.study import StudyConfig
from runs.validation import certified, controller_document, validate, verdict
from tomlconfig import ConfigError

MODEL = rigid_body_model(0.5722, 0.05, 0.01)


def test_overshoot_and_settling_of_a_second_order_step_match_the_closed_form():
    zeta, wn, dt = 0.3, 2.0, 1e-3
    t = np.arange(0.0, 30.0, dt)
    wd = wn * math.sqrt(1 - zeta**2)
    angle = 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2)
                                           * np.sin(wd * t))
    step = StepResponse(t, angle, np.zeros_like(t), np.zeros_like(t))
    assert step.overshoot_percent == pytest.approx(
        100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2)), rel=1e-4)
    first = 1 - np.exp(-t / 2.0)  # first order: within 2 % after tau ln 50
    assert settling_time(t, first, 1.0) == pytest.approx(2.0 * math.log(50.0), abs=dt)
    assert settling_time(t[:5000], first[:5000], 1.0) == math.inf  # not settled in 5 s


def test_the_design_meets_the_overshoot_requirement_and_python_control_agrees():
    free = synthesize(MODEL, Requirements(max_overshoot_percent=math.inf))
    bound = synthesize(MODEL, Requirements(max_overshoot_percent=25.0))
    assert free.certified and bound.certified
    assert free.step.overshoot_percent > 40.0  # margins alone: the 45 %
    assert bound.step.overshoot_percent <= 25.0
    # the same closed loop by python-control: L = z^-1 C P = C G / (z - 1), T = L / (1 + L)
    size = max(bound.num.size, bound.den.size)  # C in z^-1 powers, as descending powers of z
    num, den = (np.pad(c, (0, size - c.size)) for c in (bound.num, bound.den))
    loop = (control.tf(num, den, MODEL.dt) * MODEL.to_control()[0]
            * control.tf([1.0], [1.0, -1.0], MODEL.dt))
    response = control.step_response(control.feedback(loop, 1), bound.step.t)
    reference = math.radians(bound.requirements.step_deg) * np.squeeze(response.outputs)
    assert np.allclose(reference, bound.step.angle, atol=1e-6 * abs(reference).max())


def test_an_impossible_settling_time_is_a_named_failure():
    result = synthesize(MODEL, Requirements(max_settling_s=0.5))
    assert not result.certified
    assert any("max_settling_s 0.5 s" in line for line in result.failures)


def test_requirement_fields_are_checked_in_the_study_and_accept_inf(tmp_path):
    with pytest.raises(ConfigError) as caught:
        StudyConfig.from_dict({"control": {"max_overshoot_percent": -5.0}})
    assert caught.value.field == "control.max_overshoot_percent"
    with pytest.raises(SettingError):
        Requirements(max_settling_s=0.0)
    path = tmp_path / "study.toml"
    path.write_text("[control]\nmax_overshoot_percent = inf\nmax_settling_s = 40.0\n")
    required = StudyConfig.from_toml(path).requirements()
    assert required.max_overshoot_percent == math.inf and required.max_settling_s == 40.0
    defaults = StudyConfig().requirements()
    assert defaults.max_overshoot_percent == 25.0 and defaults.max_settling_s == math.inf
    assert StudyConfig.from_dict(StudyConfig().to_dict()) == StudyConfig()  # inf round-trips


def test_the_validation_slew_is_checked_and_its_misses_are_failures():
    designed = synthesize(MODEL)
    assert designed.certified  # on the model, the default 25 % met
    study = StudyConfig.from_dict({"control": {"hold_s": 10.0}})
    assert validate(study, designed).failures == ()
    # the validation checks the result's requirements: a bound the model step met (the
    # design never saw it) and the truth slew misses
    strict = dataclasses.replace(designed, requirements=Requirements(max_overshoot_percent=5.0))
    missed = validate(study, strict)
    assert missed.slew.overshoot_percent > 5.0
    assert missed.failures == (f"validation slew: 1 deg step overshoots "
                               f"{missed.slew.overshoot_percent:.0f} % > max_overshoot_percent "
                               "5 %",)
    assert strict.certified and not certified(strict, missed)
    document = controller_document(strict, missed)
    assert document["certified"] is False and document["certified_on_model"] is True
    assert document["failures"] == list(missed.failures)
    assert document["validation"]["failures"] == list(missed.failures)
    assert verdict(strict, missed).startswith("NOT certified")
