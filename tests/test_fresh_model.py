"""The fresh-data check's model after a change of structure: the previous search's own fit."""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

from identification import CampaignSettings, Excitation, Experiment, campaign_fit
from identification.campaign_fit import evaluate_iteration
from identification.structures import fit_structure
from identification.validity import fresh_check

DT = 0.1


def _experiment(seed: int) -> Experiment:
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(1500)
    a = [1.0, -1.8 * np.cos(0.3), 0.81]
    y = signal.lfilter([0.0, 0.1, 0.05], a, u) + 0.01 * rng.standard_normal(1500)
    return Experiment(u, y, DT)


def test_a_changed_structure_is_judged_by_the_previous_searchs_fit_not_a_refit(monkeypatch):
    settings = CampaignSettings(order_selection="auto", na=4, nb=4, nc=4, band_hz=(0.1, 1.0),
                                dt=DT, grid_points=60)
    first, second = _experiment(1), _experiment(2)
    excitation = Excitation(first.u, DT, "white", (0.1, 1.0))
    one = evaluate_iteration(1, excitation, [first], settings)
    two = evaluate_iteration(2, excitation, [first, second], settings, one)
    chosen = two.model
    # Make the previous model another candidate, so the structure "changed" to the chosen one.
    other = next(c.model for c in one.structure.candidates if c.model.orders != chosen.orders)
    previous = dataclasses.replace(one, model=other)
    assert any(c.model.orders == chosen.orders for c in one.structure.candidates)
    refits = []
    monkeypatch.setattr(campaign_fit, "fit_structure",
                        lambda *args: refits.append(args) or fit_structure(*args))
    changed = evaluate_iteration(2, excitation, [first, second], settings, previous)
    assert refits == []  # the previous search fitted this structure to these data already
    reference = fit_structure([first], chosen.STRUCTURE, chosen.orders, chosen.integrator)
    expected = fresh_check(reference if reference.is_stable else other, chosen, second,
                           band_hz=settings.band_hz)
    got = next(c for c in changed.validation.checks if c.name == "fresh")
    assert (got.passed, got.statistic, got.bound) == (expected.passed, expected.statistic,
                                                       expected.bound)
    assert np.array_equal(changed.model.parameters, chosen.parameters)
