"""Validation of a synthesised controller against the truth, which the design never sees.

Two checks (the VALIDATE state of the campaign and ``satid synthesize``):

- linear: the same margins (:func:`acs.loop_margins`, same definitions, same grid) on the truth
  loop ``L = z^-1 C P_true``, ``P_true = G_true / (1 - z^-1)`` with ``G_true`` the exact sampled
  plant through the gyro (:func:`runs.experimenters.truth.sampled_response`); the prediction
  agrees when the gain margins are within 2 dB and the phase margins within 10 deg;
- nonlinear: the closed loop on the Exudyn plant with the gyro (and the study's attitude
  determination) through :func:`runs.experimenters.closed_loop.simulate_closed_loop`: a step of
  the target attitude by ``slew_deg`` about body x at t = 0, flown for ``hold_s``.  Reported:
  settling time (the error stays within 2 % of the slew afterwards), overshoot, peak torque
  command and peak x-wheel momentum change (against the wheel's limits), and over the steady
  hold (after settling and after half the run) the absolute pointing error (APE: largest
  ``|pointing error|``, all axes) and the relative pointing error (RPE: largest change of the
  pointing error over 1 s).  The slew requirements of ``[control]`` (``max_overshoot_percent``,
  ``max_settling_s``) are checked on this slew: a miss is a validation failure, and the
  controller is certified only when the design met every requirement on the model and the
  validation slew meets the slew requirements on the truth.
"""

from __future__ import annotations

import dataclasses
import io
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from acs import (
    DiscreteController,
    LoopMargins,
    SynthesisCertifier,
    SynthesisResult,
    loop_margins,
)
from acs.synthesis import loop_response, settling_time, slew_failures
from runs.experimenters.closed_loop import simulate_closed_loop
from runs.experimenters.truth import sampled_response
from runs.store import RunFolder, atomic_write
from runs.study import StudyConfig
from spacecraft import linear_model, modes

__all__ = ["CampaignValidator", "Slew", "Validation", "certified", "controller_document",
           "save_synthesis", "slew", "truth_loop", "validate", "verdict"]

RPE_WINDOW_S = 1.0
AGREEMENT_DB = 2.0
AGREEMENT_DEG = 10.0


@dataclass(frozen=True, eq=False)
class Slew:
    """The nonlinear slew-and-hold run and its figures of merit.

    Attributes
    ----------
    t : ndarray
        Period start times [s].
    error : ndarray, shape (N, 3)
        Pointing error: rotation vector from the true attitude to the target [rad].
    torque : ndarray
        x-wheel torque command [N m].
    momentum : ndarray
        x-wheel momentum change since t = 0 [N m s].
    settling_s, overshoot_percent, peak_torque, peak_momentum, ape_rad, rpe_rad : float
    attitude_determination : str
    """

    t: np.ndarray
    error: np.ndarray
    torque: np.ndarray
    momentum: np.ndarray
    slew_rad: float
    settling_s: float
    overshoot_percent: float
    peak_torque: float
    peak_momentum: float
    ape_rad: float
    rpe_rad: float
    attitude_determination: str

    def summary(self) -> dict[str, float]:
        """The ``controller.json`` ``validation.slew`` entry."""
        return {"settling_s": self.settling_s, "overshoot_percent": self.overshoot_percent,
                "peak_torque": self.peak_torque, "peak_momentum": self.peak_momentum,
                "ape_rad": self.ape_rad, "rpe_rad": self.rpe_rad,
                "attitude_determination": self.attitude_determination}


@dataclass(frozen=True, eq=False)
class Validation:
    """Truth margins, the truth loop on the design grid, the slew, what disagrees with the
    prediction and which slew requirements the slew misses (``failures``)."""

    truth_margins: LoopMargins
    truth_loop: np.ndarray
    slew: Slew
    disagreements: tuple[str, ...]
    failures: tuple[str, ...] = ()


def truth_loop(study: StudyConfig, result: SynthesisResult):
    """``f_hz -> L_true``: the design's controller on the exact sampled truth plant.

    Examples
    --------
    >>> from acs import synthesize
    >>> from acs.synthesis import rigid_body_model
    >>> model = rigid_body_model(0.5722, 0.05, 0.01)
    >>> loop = truth_loop(StudyConfig(), synthesize(model))
    >>> bool(abs(loop(np.array([0.01]))[0]) > 1)  # well below crossover
    True
    """
    plant = linear_model(study.spacecraft)
    period = study.spacecraft.control_period

    def loop(f_hz: np.ndarray) -> np.ndarray:
        f = np.asarray(f_hz, dtype=float)
        g = sampled_response(plant, study.gyro, period, np.minimum(f, 0.9999 * 0.5 / period))
        return loop_response(result.num, result.den, g, f, result.dt)
    return loop


def validate(study: StudyConfig, result: SynthesisResult) -> Validation:
    """Truth margins and the nonlinear slew of ``result``'s controller (module docstring)."""
    loop = truth_loop(study, result)
    plant_modes = [m for m in modes(linear_model(study.spacecraft)) if m.kind == "pole"]
    band = None
    if plant_modes:
        width = result.requirements.flex_band
        f_mode = plant_modes[0].frequency_hz
        band = (f_mode * (1 - width), f_mode * (1 + width))
    grid_loop = loop(result.f_hz)
    margins = loop_margins(loop, result.f_hz, flex_band_hz=band, response=grid_loop,
                           dt=result.dt)
    flown = slew(study, result)
    failures = tuple(f"validation slew: {line}" for line in slew_failures(
        result.requirements.step_deg, flown.overshoot_percent, flown.settling_s,
        result.requirements))
    return Validation(margins, grid_loop, flown, _disagreements(result.margins, margins),
                      failures)


def certified(result: SynthesisResult, validation: Validation) -> bool:
    """Whether the controller is certified: every requirement met on the identified model by
    the design, and the slew requirements on the validation slew.

    Examples
    --------
    >>> from acs import synthesize
    >>> from acs.synthesis import rigid_body_model
    >>> result = synthesize(rigid_body_model(0.5722, 0.05, 0.01))
    >>> study = StudyConfig.from_dict({"control": {"hold_s": 20.0}})
    >>> certified(result, validate(study, result))
    True
    """
    return result.certified and not validation.failures


def slew(study: StudyConfig, result: SynthesisResult) -> Slew:
    """Fly ``result``'s controller through a ``slew_deg`` step about x and ``hold_s`` of hold."""
    angle = math.radians(result.requirements.step_deg)
    c, s = math.cos(angle), math.sin(angle)
    target = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    controller = DiscreteController(result.num, result.den, result.dt)
    run = simulate_closed_loop(study, controller, study.control.hold_s, reference=target)
    error = run.pointing_error
    x = error[:, 0]
    settling = settling_time(run.t, angle - x, angle)  # attitude = target - error about x
    settled = int(np.searchsorted(run.t, settling)) if math.isfinite(settling) else run.t.size
    steady = max(settled, run.t.size // 2)
    hold = error[steady:] if steady < run.t.size else error[-1:]
    window = max(1, round(RPE_WINDOW_S / result.dt))
    changes = np.linalg.norm(hold[window:] - hold[:-window], axis=1) if len(hold) > window \
        else np.zeros(1)
    momentum = run.wheel_momentum[:, 0] - run.wheel_momentum[0, 0]
    return Slew(
        t=run.t, error=error, torque=run.commanded_torque[:, 0], momentum=momentum,
        slew_rad=angle, settling_s=settling,
        overshoot_percent=float(max(0.0, -float(np.min(x))) / angle * 100.0),
        peak_torque=float(np.max(np.abs(run.commanded_torque[:, 0]))),
        peak_momentum=float(np.max(np.abs(momentum))),
        ape_rad=float(np.max(np.linalg.norm(hold, axis=1))),
        rpe_rad=float(np.max(changes)),
        attitude_determination=run.attitude_determination)


def _disagreements(predicted: LoopMargins, truth: LoopMargins) -> tuple[str, ...]:
    found = []
    gap_db = abs(predicted.gain_margin_db - truth.gain_margin_db)
    if not gap_db <= AGREEMENT_DB:
        found.append(f"gain margin {predicted.gain_margin_db:.2f} dB predicted, "
                     f"{truth.gain_margin_db:.2f} dB on the truth (> {AGREEMENT_DB:g} dB apart)")
    gap_deg = abs(predicted.phase_margin_deg - truth.phase_margin_deg)
    if not gap_deg <= AGREEMENT_DEG:
        found.append(f"phase margin {predicted.phase_margin_deg:.2f} deg predicted, "
                     f"{truth.phase_margin_deg:.2f} deg on the truth "
                     f"(> {AGREEMENT_DEG:g} deg apart)")
    return tuple(found)


def verdict(result: SynthesisResult, validation: Validation) -> str:
    """One line: certified or not, truth margins, slew figures of merit.

    Examples
    --------
    >>> from acs import synthesize
    >>> from acs.synthesis import rigid_body_model
    >>> model = rigid_body_model(0.5722, 0.05, 0.01)
    >>> result = synthesize(model)
    >>> study = StudyConfig.from_dict({"control": {"hold_s": 5.0}})
    >>> verdict(result, validate(study, result))  # doctest: +ELLIPSIS
    'certified; truth GM ... dB, PM ... deg; 1 deg slew: settling ... s, overshoot ... %, ...'
    """
    m, s = validation.truth_margins, validation.slew
    head = "certified" if certified(result, validation) else "NOT certified"
    text = (f"{head}; truth GM {m.gain_margin_db:.1f} dB, PM {m.phase_margin_deg:.1f} deg; "
            f"{math.degrees(s.slew_rad):g} deg slew: settling {s.settling_s:.1f} s, overshoot "
            f"{s.overshoot_percent:.0f} %, peak {1e3 * s.peak_torque:.2f} mN m, "
            f"{1e3 * s.peak_momentum:.2f} mN m s")
    if validation.disagreements or validation.failures:
        text += "; " + "; ".join((*validation.failures, *validation.disagreements))
    return text


def controller_document(result: SynthesisResult, validation: Validation) -> dict[str, Any]:
    """``controller.json``: C, its margins and certification, and the validation on the truth.

    ``certified`` is :func:`certified` (design and validation slew), ``failures`` every
    requirement missed (the design's on the model, then the validation slew's on the truth,
    prefixed ``validation slew:``); ``certified_on_model`` is the design's own verdict.
    """
    return {
        "num": result.num.tolist(),
        "den": result.den.tolist(),
        "dt": result.dt,
        "structure": result.structure.name,
        "margins": result.margins.to_dict(),
        "robust_stability_index": result.robust_stability_index,
        "certified": certified(result, validation),
        "certified_on_model": result.certified,
        "failures": [*result.failures, *validation.failures],
        "requirements": dataclasses.asdict(result.requirements),
        "validation": {
            "truth_margins": validation.truth_margins.to_dict(),
            "slew": {**validation.slew.summary(), "torque_limit":
                     result.requirements.torque_limit,
                     "momentum_capacity": result.requirements.momentum_capacity},
            "disagreements": list(validation.disagreements),
            "failures": list(validation.failures),
            "figures": ["synthesis_bode.png", "synthesis_controller.png",
                        "synthesis_nyquist.png", "synthesis_robust.png",
                        "synthesis_sensitivity.png", "synthesis_slew.png"],
        },
    }


class CampaignValidator:
    """The campaign's VALIDATE state: validate the final model's synthesis on the truth.

    Keeps the last synthesis and validation so the caller can write them
    (:func:`save_synthesis`).
    """

    def __init__(self, study: StudyConfig, certifier: SynthesisCertifier):
        self.study = study
        self.certifier = certifier
        self.result: SynthesisResult | None = None
        self.validation: Validation | None = None

    def __call__(self, model: Any, certification: Any) -> str:
        self.result = self.certifier.synthesis(model)
        self.validation = validate(self.study, self.result)
        return verdict(self.result, self.validation)


def save_synthesis(folder: RunFolder, result: SynthesisResult, validation: Validation) -> None:
    """Write ``controller.json`` and the curves the report draws (``synthesis.npz``)."""
    folder.write_json("controller.json", controller_document(result, validation))
    s = validation.slew
    buffer = io.BytesIO()
    np.savez(buffer, f_hz=result.f_hz, loop=result.loop, truth_loop=validation.truth_loop,
             sigma_ratio=result.sigma_ratio, index=result.index, t=s.t, error=s.error,
             torque=s.torque, momentum=s.momentum)
    atomic_write(folder.path / "synthesis.npz", buffer.getvalue())
