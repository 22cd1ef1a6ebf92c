"""The campaign's certification seam: stop = "certified", index-aimed dwells, SYNTHESIZE/VALIDATE.

The certifier here is a stand-in that is independent of ``acs``: it certifies the model when
``|T| k sigma_G / |G| < 1`` with ``|T| = 3`` over the band (0 outside it), so the expected
stop can be computed from the model alone.
"""

from __future__ import annotations

import numpy as np
import pytest
from campaign_fixtures import LinearPlant, band_certifier, campaign_settings

from identification.loop import run_campaign


def test_certified_stop_ends_at_the_first_certified_model_and_aims_dwells_at_the_index():
    certifier = band_certifier()
    settings = campaign_settings(stop="certified", max_iterations=6, threshold_db=-60.0,
                                 confirm_modes=False)
    result = run_campaign(LinearPlant(seed=2, noise=1e-5), settings, certifier=certifier)
    flags = [r.certification.certified for r in result.iterations]
    assert result.stop_reason == "certified" and flags[-1] and not any(flags[:-1])
    assert result.certification is result.iterations[-1].certification
    assert len(certifier.calls) == len(result.iterations)
    # every dwell band holds a point where the previous model's index was above 1
    for before, after in zip(result.iterations[1:], result.iterations[2:], strict=False):
        cert = before.certification
        for lo, hi in before.next_bands:
            inside = (cert.f_hz >= lo) & (cert.f_hz <= hi)
            assert np.max(cert.index[inside]) > 1.0
        assert after.excitation.kind == "dwell_chirp"
    # the threshold (-60 dB) was not reached: the certified stop came first
    assert not result.reached_threshold


def test_certified_campaign_resumes_bit_for_bit():
    settings = campaign_settings(stop="certified", max_iterations=5, threshold_db=-60.0)
    full = run_campaign(LinearPlant(seed=4, noise=1e-5), settings, certifier=band_certifier())
    plant = LinearPlant(seed=4, noise=1e-5)
    resumed = run_campaign(plant, settings, recorded=full.experiments[:2],
                           certifier=band_certifier())
    assert plant.calls == len(full.iterations) - 2
    assert [r.certification.robust_index for r in resumed.iterations] == [
        r.certification.robust_index for r in full.iterations]
    assert np.array_equal(resumed.model.b, full.model.b)
    def decisions(result):  # the EXPERIMENT lines say "ran" or "replayed"; all else must match
        return [t for t in result.transitions if t[0] != "EXPERIMENT"]

    assert decisions(resumed) == decisions(full)


def test_validator_adds_synthesize_and_validate_states():
    seen = []

    def validator(model, certification):
        seen.append((model, certification))
        return "validated: fine"

    result = run_campaign(LinearPlant(seed=1), campaign_settings(max_iterations=2),
                          certifier=band_certifier(), validator=validator)
    states = [(a, b) for a, b, _ in result.transitions]
    assert states[-2:] == [("SYNTHESIZE", "VALIDATE"), ("VALIDATE", "DONE")]
    assert seen[0][0] is result.model and result.validation == "validated: fine"
    assert result.certification is seen[0][1]


def test_certified_stop_without_a_certifier_is_refused():
    with pytest.raises(ValueError, match="needs a certifier"):
        run_campaign(LinearPlant(seed=1), campaign_settings(stop="certified"))
    with pytest.raises(ValueError, match="stop must be 'threshold' or 'certified'"):
        campaign_settings(stop="never")
