"""Controller synthesis against independent references.

- margins: ``control.stability_margins`` on known discrete loops, and the textbook rigid body
  ``J s^2`` under PD, whose crossover, phase margin and peak sensitivity are known in closed form;
- the synthesised design: its margins recomputed by python-control from ``C`` and the model;
- the robust index: a Monte Carlo over plants drawn from the parameter covariance;
- an under-identified model is not certified and says why; bad requirements name the field.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import control
import numpy as np
import pytest
from scipy.signal import lfilter
from synthesis_fixtures import DT, exact_plant, identified_model, over_fitted_model

from acs import DiscreteController, Requirements, flexible_mode, loop_margins, synthesize
from identification import ROBUST_K, ArmaxModel, SettingError


def _control_loop(result, model):
    """``L = z^-1 C P`` assembled by python-control from the design's C and the model's G."""
    z1 = control.tf([1.0], [1.0, 0.0], DT)
    integrate = control.tf([1.0, 0.0], [1.0, -1.0], DT)
    c = control.tf(result.num, result.den, DT)
    return z1 * c * model.to_control()[0] * integrate


def test_margins_agree_with_python_control_on_known_loops():
    z1 = control.tf([1.0], [1.0, 0.0], DT)
    loops = [
        0.4 * z1 * control.tf([1.0, 0.0], [1.0, -1.0], DT),  # integrator with delay
        control.tf([0.02, 0.01], [1.0, -1.6, 0.64], DT) * 3.0,  # second order, double pole
        control.sample_system(control.tf([2.0, 1.0], [1.0, 0.5, 0.0, 0.0]) * 0.3, DT) * z1,
    ]
    f = np.geomspace(1e-3, 0.999 * 0.5 / DT, 3000)
    for system in loops:
        def loop(f_hz, system=system):
            return system(np.exp(2j * np.pi * np.asarray(f_hz) * DT))
        mine = loop_margins(loop, f, dt=DT)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gm, pm, sm, _, wpc, _ = control.stability_margins(system)
        assert mine.phase_margin_deg == pytest.approx(pm, abs=1e-4)
        assert mine.crossover_hz == pytest.approx(wpc / (2 * np.pi), rel=1e-6)
        if system is loops[0]:
            # L = 0.4 / (z - 1): the closed-loop pole z = 1 - 0.4 K leaves the unit circle at
            # K = 5, through z = -1 (Nyquist), which python-control's search misses (gm = inf)
            assert mine.gain_margin_db == pytest.approx(20 * np.log10(5.0), abs=1e-9)
        else:
            assert mine.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=1e-4)
        # python-control's stability margin is min |1 + L| = 1 / max |S|
        assert mine.peak_sensitivity_db == pytest.approx(-20 * np.log10(sm), abs=1e-3)
        # (0 for a negative phase margin: that loop is unstable as it is)
        assert mine.delay_margin_s == pytest.approx(max(np.radians(pm), 0) / wpc, rel=1e-6)


def test_rigid_body_pd_margins_in_closed_form():
    """L = (Kp + Kd s) / (J s^2): crossover from J^2 w^4 = Kd^2 w^2 + Kp^2, PM = atan(Kd w / Kp),
    no phase crossover, and max |S| at w^2 = wn^2 / (1 - 2 zeta^2)."""
    inertia, kp, kd = 0.57, 0.4, 0.5

    def loop(f_hz):
        s = 2j * np.pi * np.asarray(f_hz)
        return (kp + kd * s) / (inertia * s**2)

    mine = loop_margins(loop, np.geomspace(1e-3, 10.0, 2000))
    w2 = (kd**2 + math.sqrt(kd**4 + 4 * inertia**2 * kp**2)) / (2 * inertia**2)
    wc = math.sqrt(w2)
    assert mine.crossover_hz == pytest.approx(wc / (2 * math.pi), rel=1e-9)
    assert mine.phase_margin_deg == pytest.approx(math.degrees(math.atan(kd * wc / kp)),
                                                  abs=1e-6)
    assert mine.gain_margin_db == math.inf
    assert mine.delay_margin_s == pytest.approx(math.atan(kd * wc / kp) / wc, rel=1e-9)
    wn, zeta = math.sqrt(kp / inertia), kd / (2 * math.sqrt(kp * inertia))
    x = 1 / (1 - 2 * zeta**2)
    peak = math.sqrt(x**2 / ((1 - x) ** 2 + 4 * zeta**2 * x))
    assert mine.peak_sensitivity_db == pytest.approx(20 * math.log10(peak), abs=1e-6)
    assert wn > 0


def test_synthesised_design_meets_every_requirement_and_python_control_agrees():
    model = identified_model()
    result = synthesize(model)
    assert result.certified and result.failures == ()
    req = result.requirements
    m = result.margins
    assert m.gain_margin_db >= req.gain_margin_db and m.phase_margin_deg >= req.phase_margin_deg
    assert m.peak_sensitivity_db <= req.peak_sensitivity_db
    assert m.delay_margin_s >= req.delay_margin_periods * DT
    assert result.step.peak_torque <= req.torque_limit
    assert result.robust_stability_index < 1
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _sm, _, wpc, _ = control.stability_margins(_control_loop(result, model))
    assert m.phase_margin_deg == pytest.approx(pm, abs=1e-3)
    assert m.gain_margin_db == pytest.approx(20 * np.log10(gm), abs=1e-3)
    assert m.crossover_hz == pytest.approx(wpc / (2 * np.pi), rel=1e-5)
    closed = control.feedback(_control_loop(result, model), 1)
    assert np.max(np.abs(closed.poles())) < 1
    # the controller object runs the same C(z): its step response is lfilter's
    controller = DiscreteController(result.num, result.den, DT)
    errors = np.sin(np.arange(50) * 0.3)
    expected = lfilter(result.num, result.den, errors)
    got = [controller.step(e) for e in errors]
    assert np.allclose(got, expected, rtol=1e-12, atol=1e-15)


def test_a_weaker_wheel_lowers_the_crossover():
    model = identified_model()
    strong = synthesize(model)
    weak = synthesize(model, Requirements(torque_limit=0.0035))
    assert weak.certified
    assert weak.margins.crossover_hz < 0.85 * strong.margins.crossover_hz
    assert weak.step.peak_torque <= 0.0035


def _stable_fraction(result, model, scale, draws, rng):
    """Closed-loop stability of plants drawn from N(theta, scale P), by the closed-loop poles;
    returns (inside, unstable_inside, unstable_all): draws whose G stays inside the k sigma_G
    discs on the grid, how many of those are unstable, and how many draws are unstable."""
    plant = model.na + model.nb  # P is ordered (a, b, c); the plant draws need a and b
    cov = scale * model.parameter_covariance[:plant, :plant]
    theta = np.concatenate([model.a[1:], model.b[1:]])
    g, sigma = model.frequency_response_uncertainty(result.f_hz)
    radius = ROBUST_K * math.sqrt(scale) * sigma
    zinv = np.exp(-2j * np.pi * result.f_hz * DT)
    na = model.na
    inside = unstable_inside = unstable_all = 0
    for sample in rng.multivariate_normal(theta, cov, size=draws):
        a = np.concatenate([[1.0], sample[:na]])
        b = np.concatenate([[0.0], sample[na:]])
        g_drawn = np.polyval(b[::-1], zinv) / np.polyval(a[::-1], zinv)
        within = bool(np.all(np.abs(g_drawn - g) <= radius + 1e-9 * np.abs(g)))
        # characteristic polynomial of 1 + z^-1 C G / (1 - z^-1) in powers of z^-1
        char = np.polyadd(np.convolve(np.convolve(result.den, a), [1.0, -1.0])[::-1],
                          np.convolve(np.convolve(result.num, b), [0.0, 1.0])[::-1])[::-1]
        unstable = bool(np.max(np.abs(np.roots(char[::-1][::-1]))) >= 1.0)
        inside += within
        unstable_inside += within and unstable
        unstable_all += unstable
    return inside, unstable_inside, unstable_all


def test_robust_index_below_one_means_no_unstable_plant_in_the_95_percent_region():
    """Bound: with index < 1 (here 0.9), NO plant whose response lies inside the 95 % discs
    (|G' - G| <= k sigma_G on the grid) destabilises the loop.  The model is a poorly
    identified one (index 2.5 as fitted); its controller is kept and its covariance shrunk
    until the index is 0.9, so the draws are realistic ones.  Sensitivity check: with the
    covariance as fitted (index 2.5 > 1) some draws are unstable, so the Monte Carlo can see
    instability when it is there."""
    model = identified_model(noise=2e-5, seconds=120.0)
    result = synthesize(model)
    index0 = result.robust_stability_index
    assert index0 > 1.5
    rng = np.random.default_rng(12)
    inside, unstable_inside, _ = _stable_fraction(result, model, (0.9 / index0) ** 2, 400, rng)
    assert inside >= 200  # enough draws inside the region for the bound to mean something
    assert unstable_inside == 0
    _, _, unstable = _stable_fraction(result, model, 1.0, 400, rng)
    assert unstable >= 5


def test_characteristic_polynomial_helper_matches_python_control():
    model = identified_model()
    result = synthesize(model)
    closed = control.feedback(_control_loop(result, model), 1)
    rng = np.random.default_rng(0)
    inside, unstable_inside, unstable = _stable_fraction(result, model, 0.0, 1, rng)
    assert (inside, unstable_inside, unstable) == (1, 0, 0)
    assert np.max(np.abs(closed.poles())) < 1


def test_unstable_nonminimum_phase_plant_is_not_certified_and_does_not_raise():
    model = identified_model()
    # a right-half-plane zero far below any crossover the wheel allows, and an unstable pole
    b = np.convolve(model.b, [1.0, -1.02])
    a = np.convolve(model.a, [1.0, -1.03])
    d = (a.size - 1) + (b.size - 1) + model.nc
    bad = replace(model, a=a, b=b, parameter_covariance=np.eye(d) * 1e-14)
    result = synthesize(bad)
    assert not result.certified and result.failures
    assert all(isinstance(reason, str) and reason for reason in result.failures)


@pytest.mark.parametrize(("field", "value"), [("phase_margin_deg", 90.0),
                                              ("gain_margin_db", 0.0),
                                              ("peak_sensitivity_db", -1.0),
                                              ("flex_attenuation_db", 3.0),
                                              ("torque_limit", float("nan"))])
def test_impossible_requirements_name_the_field(field, value):
    with pytest.raises(SettingError, match=f"^{field} "):
        Requirements(**{field: value})


def test_no_design_below_the_identified_band():
    """min_crossover_hz (a study sets the band's lower edge): the search starts there, and a
    wheel too weak for it leaves the model uncertified, naming the torque limit."""
    model = identified_model()
    free = synthesize(model)
    assert free.margins.crossover_hz < 0.2
    bounded = synthesize(model, Requirements(min_crossover_hz=0.2))
    # The design honours the bound (0.252 Hz here); what it misses is the wheel, not the bound.
    assert bounded.margins.crossover_hz >= 0.2
    assert not any("min_crossover_hz" in reason for reason in bounded.failures)
    assert not bounded.certified
    assert any("torque_limit" in reason for reason in bounded.failures)


def test_synthesis_on_an_over_fitted_model_uses_the_physical_mode():
    model = over_fitted_model()
    band = (0.05, 5.0)
    candidates = [m for m in model.modes()
                  if m.kind == "pole" and m.damping < 0.2 and m.frequency_hz < 9.0]
    least_damped = min(candidates, key=lambda m: m.damping)
    assert least_damped.frequency_hz > 5.0  # the rule "least damped below 0.9 Nyquist" fails
    mode = flexible_mode(model, band)
    assert mode.frequency_hz == pytest.approx(1.44, rel=0.005)
    result = synthesize(model, band_hz=band)
    assert result.flex_mode == mode
    assert result.certified, result.failures


def test_a_flexible_mode_near_nyquist_keeps_its_band_within_nyquist():
    """A physical mode at 8.6 Hz (dt = 0.05 s): its +-20 % band would end at 10.3 Hz, past
    Nyquist, where the margins cannot be evaluated; it is cut at 10 Hz."""
    b, a = exact_plant(f_zero=6.0, f_pole=8.6, zeta=0.01)
    model = ArmaxModel.from_polynomials(a, b, [1.0], dt=DT)
    result = synthesize(model)
    assert result.flex_mode.frequency_hz == pytest.approx(8.6, rel=1e-3)
    assert np.isfinite(result.margins.gain_margin_db)
    assert synthesize(model, band_hz=(0.05, 5.0)).flex_mode is None  # out of band
