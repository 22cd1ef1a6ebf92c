"""Exudyn-linearized roll model against the closed-form Lagrange model and textbook facts."""

import dataclasses
import math

import control
import numpy as np
import pytest

from spacecraft import (
    Mode,
    SpacecraftConfig,
    analytic_model,
    frequency_response,
    linear_model,
    modes,
)
from spacecraft.config import clamped_panel_inertia
from spacecraft.tree import box_inertia


def _variant(panel_mass=1.0, stiffness_scale=1.0, spin_inertia=7.96e-5, hinge_y=0.11315):
    base = SpacecraftConfig()
    panels = tuple(dataclasses.replace(
        p, mass=panel_mass, hinge_stiffness=p.hinge_stiffness * stiffness_scale,
        hinge_position=(0.05, math.copysign(hinge_y, p.hinge_position[1]), 0.0))
        for p in base.panels)
    wheels = tuple(dataclasses.replace(w, spin_inertia=spin_inertia) for w in base.wheels)
    return dataclasses.replace(base, panels=panels, wheels=wheels)


CONFIGS = {
    "default": SpacecraftConfig(),
    "heavy-stiff": _variant(panel_mass=2.5, stiffness_scale=4.0),
    "big-wheel-far-hinge": _variant(spin_inertia=4e-4, hinge_y=0.2),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_every_flexible_pole_and_zero_agrees_within_a_tenth_of_a_percent(name):
    config = CONFIGS[name]
    exudyn, analytic = modes(linear_model(config)), modes(analytic_model(config))
    assert [m.kind for m in exudyn] == [m.kind for m in analytic] == ["pole", "zero"]
    for numeric, exact in zip(exudyn, analytic, strict=True):
        assert numeric.frequency_hz == pytest.approx(exact.frequency_hz, rel=1e-3)
        assert numeric.damping == pytest.approx(exact.damping, rel=1e-3)


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_frequency_responses_agree(name):
    config = CONFIGS[name]
    f_hz = np.logspace(-2, 1, 60)
    numeric = frequency_response(linear_model(config), f_hz)
    exact = frequency_response(analytic_model(config), f_hz)
    np.testing.assert_allclose(numeric, exact, rtol=1e-6)


def test_antiresonance_is_the_clamped_panel_mode_of_design():
    # docs/plant.md: the default panel clamped at its hinge has its first mode at 0.80 Hz, 1 %
    zero = [m for m in modes(linear_model()) if m.kind == "zero"]
    assert len(zero) == 1
    assert zero[0].frequency_hz == pytest.approx(0.80, rel=1e-9)
    assert zero[0].damping == pytest.approx(0.01, rel=1e-9)
    pole = next(m for m in modes(linear_model()) if m.kind == "pole")
    assert pole.frequency_hz > 0.80


def test_low_frequency_gain_is_the_rigid_body_integrator():
    # far below the modes, bus rate / wheel torque = -1 / (J s), J the roll inertia without
    # the x-rotor (its momentum is what the torque moves)
    config = SpacecraftConfig()
    panel = config.panels[0]
    r = panel.size[1] / 2
    d = abs(panel.hinge_position[1])
    own = panel.mass * (panel.size[1] ** 2 + panel.size[2] ** 2) / 12
    inertia = (box_inertia(config.bus.mass, config.bus.size)[0, 0]
               + 2 * (own + panel.mass * (d + r) ** 2)
               + 2 * config.wheels[1].transverse_inertia)
    f = 1e-4
    response = frequency_response(linear_model(config), [f])[0]
    assert response == pytest.approx(-1.0 / (inertia * 2j * np.pi * f), rel=1e-6)


def test_no_panels_is_a_pure_integrator_without_modes():
    config = dataclasses.replace(SpacecraftConfig(), panels=())
    assert modes(linear_model(config)) == []
    assert modes(analytic_model(config)) == []
    f = np.array([0.1, 1.0])
    np.testing.assert_allclose(frequency_response(linear_model(config), f),
                               frequency_response(analytic_model(config), f), rtol=1e-9)


def test_clamped_panel_inertia_is_the_plate_about_its_edge():
    # parallel-axis theorem: m (b^2 + t^2) / 12 + m (b / 2)^2
    assert clamped_panel_inertia(2.0, (0.3, 0.5, 0.01)) == pytest.approx(
        2.0 * (0.25 + 1e-4) / 12 + 2.0 * 0.0625)


def test_analytic_model_rejects_geometry_it_does_not_describe():
    base = SpacecraftConfig()
    lopsided = dataclasses.replace(base, panels=(base.panels[0],))
    with pytest.raises(ValueError, match="0 or 2 panels"):
        analytic_model(lopsided)
    tilted = dataclasses.replace(base, wheels=(
        dataclasses.replace(base.wheels[0], axis=(1.0, 0.2, 0.0)), *base.wheels[1:]))
    with pytest.raises(ValueError, match=r"wheels\[0\]\.axis along body x"):
        analytic_model(tilted)
    uneven = dataclasses.replace(base, panels=(
        base.panels[0], dataclasses.replace(base.panels[1], mass=2.0)))
    with pytest.raises(ValueError, match="two identical panels"):
        analytic_model(uneven)


def test_modes_of_a_textbook_transfer_function():
    # (s^2 + 2 z w s + w^2) roots: frequency w, damping z; the free integrator is left out
    wz, zz, wp, zp = 2.0, 0.05, 5.0, 0.2
    model = control.tf([1, 2 * zz * wz, wz**2], [1, 2 * zp * wp, wp**2, 0])
    found = modes(model)
    assert found[0] == Mode("pole", pytest.approx(wp / (2 * np.pi)), pytest.approx(zp))
    assert found[1] == Mode("zero", pytest.approx(wz / (2 * np.pi)), pytest.approx(zz))
    real = modes(control.tf([1], [1, 3]))
    assert real == [Mode("pole", pytest.approx(3 / (2 * np.pi)), 1.0)]


def test_frequency_response_of_discrete_and_continuous_models():
    first_order = control.tf([1.0], [1.0, 1.0])
    f = np.array([0.0, 0.5])
    expected = 1.0 / (1.0 + 2j * np.pi * f)
    np.testing.assert_allclose(frequency_response(first_order, f), expected, rtol=1e-12)
    delay = control.tf([1.0], [1.0, 0.0], 0.1)  # z^-1
    np.testing.assert_allclose(frequency_response(delay, [1.25]), [np.exp(-2j * np.pi * 0.125)])
    with pytest.raises(ValueError, match="f_hz must be finite"):
        frequency_response(first_order, [-1.0])
