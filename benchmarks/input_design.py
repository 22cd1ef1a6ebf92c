"""Heuristic (fixed and adaptive dwells) against least-costly optimal input design.

Runs the full simulated campaign (`satid run` without the report) for each design on the
default study and on a harder one (gyro ARW x 6, x-wheel torque limit 0.004 N m, 12 iterations)
over several seeds, and prints per design and study: reached or not, iterations, total
experiment seconds, final max weighted uncertainty, the largest resonance and anti-resonance
errors against truth, the mean power of the designed experiments (after the white noise and
the chirp) as a fraction of the torque limit squared, and the CPU time of designing one optimal
experiment.

Lower bound (harder study, per seed): the reference model is the study's linear truth in the
campaign's model structure, fitted to the exact noise-free gyro output for the inputs of all
three campaigns of the seed pooled (some 11 000 s) plus a tenth of the measured noise, with
the noise level scaled back (:func:`reference_model`).  At that model and with the study's
noise, :func:`identification.time_bound.experiment_time_bound` gives, to first order, the
least time any input within the torque limit needs to bring the white noise and chirp data
to the threshold with energy in the band (as every design here has); adding their 360 s gives
the least total experiment time of any such design, to compare with a third of the adaptive
heuristic's.  :func:`identification.time_bound.certified_time_bound` then proves, by
Lagrangian duality, a lower bound for *any* input spectrum from 0 to Nyquist (not only on
candidates; the energy coefficient checked at some 1e5 frequencies, the residual printed);
over the band it must coincide with the cutting-plane bound, and per seed it is compared
with a third of the adaptive heuristic's time: below it, no design of any spectrum can meet
the 1/3 target (to first order at the truth).

Targets (issue 13): on the harder study the optimal design reaches -20 dB with at most a third
of the experiment time of the adaptive heuristic and mode errors within 0.5 %; on the default
study it is no slower than the heuristic; one design takes < 2 s.

Run: ``OPENBLAS_NUM_THREADS=1 nice -n 10 .venv/bin/python benchmarks/input_design.py [SEEDS]
[STUDY ...] [DESIGN ...]`` (SEEDS: a count, ``3`` = seeds 0-2, or a range ``1-2``)
(studies: ``default``, ``harder``; designs: ``fixed``, ``adaptive``, ``optimal``; all by
default; the target checks need all three designs).  One BLAS thread: on a shared machine
multithreaded OpenBLAS makes the small (24 x 24) solves of a design some 50 times slower.
"""

from __future__ import annotations

import dataclasses
import sys
import tempfile
import time

import numpy as np

from identification import ArmaxModel, Experiment, campaign_design, campaign_fit
from identification.information import input_information, noise_information_rate
from identification.time_bound import certified_time_bound, experiment_time_bound
from identification.weighting import band_weighting
from runs.campaign import run_study
from runs.experimenters.truth import sampled_output
from runs.store import RunFolder
from runs.study import StudyConfig
from spacecraft import linear_model

DESIGNS = {
    "fixed": {"identification.design": "heuristic", "identification.adaptive_duration": False},
    "adaptive": {"identification.design": "heuristic",
                 "identification.adaptive_duration": True},
    "optimal": {"identification.design": "optimal"},
}


def study(name: str, seed: int, design: str) -> StudyConfig:
    """The named study with one design and seed."""
    config = StudyConfig().with_value("run.seed", seed)
    if name == "harder":
        config = config.with_value("gyro.arw", 6 * 0.09)
        config = config.with_value("spacecraft.wheels[0].torque_limit", 0.004)
        config = config.with_value("identification.max_iterations", 12)
    for path, value in DESIGNS[design].items():
        config = config.with_value(path, value)
    return config


class _DesignTimer:
    """Wraps :func:`identification.input_design.design_experiment` as the campaign calls it
    (:mod:`identification.campaign_design`) to time each call (CPU and wall)."""

    def __init__(self) -> None:
        self.seconds: list[float] = []
        self.wall: list[float] = []
        self.inner = campaign_design.design_experiment

    def __call__(self, *args, **kwargs):
        started, wall = time.process_time(), time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.seconds.append(time.process_time() - started)
            self.wall.append(time.perf_counter() - wall)


def reference_model(config: StudyConfig, pooled: list, scale: float = 0.1) -> ArmaxModel:
    """The truth in the campaign's model structure, with the study's noise.

    The measured output is the study's exact linear truth seen through the gyro
    (:func:`runs.experimenters.truth.sampled_output`) plus the gyro's noise; the model is
    fitted to the truth plus ``scale`` times that noise (the same realisation, so the noise
    model keeps its shape, and the plant part is ``scale`` times closer to the truth), and its
    noise variance and covariance are then scaled back to the study's noise level.
    """
    plant = linear_model(config.spacecraft)
    records = []
    for e in pooled:
        truth = sampled_output(plant, config.gyro, e.dt, e.u)
        records.append(Experiment(e.u, truth + scale * (e.y - truth), e.dt))
    model = campaign_fit.fit_model(records, config.campaign_settings())
    return dataclasses.replace(model, noise_variance=model.noise_variance / scale**2,
                               parameter_covariance=model.parameter_covariance / scale**2)


def time_bound(config: StudyConfig, pooled: list, first: list) -> dict:
    """Least total experiment times [s] to the threshold, to first order, and their reference.

    At :func:`reference_model`, with the information of ``first`` (the white noise and chirp)
    as the prior: the cutting-plane bound for inputs with their energy in the band
    (``"band"``), the Lagrangian certificate for any input spectrum over the band
    (``"band_certified"``, which must coincide with it) and over the whole axis, 0 to
    Nyquist (``"certified"``, the :class:`~identification.time_bound.TimeBoundCertificate`
    in ``"certificate"``).  Each adds the seconds of ``first``.
    """
    settings = dataclasses.replace(config.campaign_settings(), max_experiment_duration=1e5)
    model = reference_model(config, pooled)
    rate = noise_information_rate(model, pooled)
    prior = sum(input_information(model, e.u) + len(e.u) * rate for e in first)
    f = campaign_design.frequency_grid(settings)
    low, high = settings.band_hz
    weight = band_weighting(f, settings.band_hz, settings.rolloff_decades)
    target = np.where((f >= low) & (f <= high), settings.threshold_db - weight, np.nan)
    first_seconds = sum(e.duration for e in first)
    band = experiment_time_bound(model, prior, rate, settings, f, target)
    in_band = certified_time_bound(model, prior, rate, settings, f, target,
                                   span_hz=(low, min(high, 0.95 * 0.5 / settings.dt)))
    anywhere = certified_time_bound(model, prior, rate, settings, f, target)
    zeros = ", ".join(f"{m.frequency_hz:.4f} Hz / {m.damping:.4f}" for m in model.modes()
                      if m.kind == "zero" and low <= m.frequency_hz <= high)
    return {"band": band + first_seconds, "band_certified": in_band.seconds + first_seconds,
            "certified": anywhere.seconds + first_seconds, "certificate": anywhere,
            "reference": f"truth fitted on {sum(e.duration for e in pooled):.0f} s of pooled "
                         f"inputs, in-band zeros {zeros}"}


def _energy_outside(certificate, band: tuple[float, float]) -> str:
    """Where the certificate's tangent point spends its time outside the band."""
    outside = (certificate.energy_hz < band[0]) | (certificate.energy_hz > band[1])
    total = float(np.sum(certificate.energy_seconds))
    spent = float(np.sum(certificate.energy_seconds[outside]))
    top = np.argsort(certificate.energy_seconds * outside)[::-1][:3]
    where = ", ".join(f"{certificate.energy_hz[i]:.3g} Hz {certificate.energy_seconds[i]:.0f} s"
                      for i in top if outside[i])
    return f"{100 * spent / total:.0f} % of its time outside the band ({where})"


def main(seeds: range, names: list[str], designs: list[str]) -> int:
    timer = _DesignTimer()
    campaign_design.design_experiment = timer
    print(f"{'study':>7} {'design':>8} {'seed':>4} {'reached':>7} {'iter':>4} {'exp. s':>7} "
          f"{'max dB':>7} {'pole err %':>10} {'zero err %':>10} {'power %':>7}")
    totals: dict[tuple[str, str], list[dict]] = {}
    bounds: dict[str, list[float]] = {}
    for name in names:
        for seed in seeds:
            pooled: list = []
            for design in designs:
                config = study(name, seed, design)
                with tempfile.TemporaryDirectory() as folder:
                    _, summary = run_study(config, folder, report=False)
                    experiments = RunFolder(folder).experiments()
                pooled += experiments
                limit = config.campaign_settings().torque_limit
                power = [np.mean(e.u**2) / limit**2 for e in experiments[2:]]
                errors = {row["kind"]: abs(row["error_percent"])
                          for row in summary["mode_errors"]}
                totals.setdefault((name, design), []).append({**summary, "errors": errors})
                print(f"{name:>7} {design:>8} {seed:4d} {summary['reached_threshold']!s:>7} "
                      f"{summary['iterations']:4d} {summary['experiment_seconds']:7.0f} "
                      f"{summary['max_weighted_uncertainty_db']:7.2f} "
                      f"{errors.get('pole', np.nan):10.4f} {errors.get('zero', np.nan):10.4f} "
                      f"{100 * np.mean(power) if power else np.nan:7.1f}", flush=True)
            if name == "harder":
                config = study(name, seed, "optimal")
                band_hz = config.campaign_settings().band_hz
                bound = time_bound(config, pooled, pooled[:2])
                bounds.setdefault(name, []).append(bound)
                certificate = bound["certificate"]
                print(f"{name:>7} {'bound':>8} {seed:4d}: least total experiment time, first "
                      f"order ({bound['reference']}): energy in the band {bound['band']:.0f} s "
                      f"(cutting planes), {bound['band_certified']:.0f} s (certificate); "
                      f"ANY spectrum 0-Nyquist {bound['certified']:.0f} s (certificate: "
                      f"{certificate.checked} frequencies checked, residual "
                      f"{certificate.residual:.1e}, tangent {certificate.tangent_seconds:.0f} "
                      f"s, {_energy_outside(certificate, band_hz)})", flush=True)
                if "adaptive" in designs:
                    third = totals[(name, "adaptive")][-1]["experiment_seconds"] / 3
                    verdict = "below it: infeasible" if third < bound["certified"] else "above it"
                    print(f"{name:>7} {'bound':>8} {seed:4d}: a third of the adaptive time "
                          f"{third:.0f} s is {verdict} (certified / adaptive "
                          f"{bound['certified'] / (3 * third):.3f})", flush=True)
    print("\nmeans over seeds")
    print(f"{'study':>7} {'design':>8} {'reached':>7} {'iter':>5} {'exp. s':>7} {'max dB':>7} "
          f"{'worst mode err %':>16}")
    for (name, design), rows in totals.items():
        worst = max(max(r["errors"].values()) for r in rows)
        print(f"{name:>7} {design:>8} {sum(r['reached_threshold'] for r in rows):>4}/{len(rows)} "
              f"{np.mean([r['iterations'] for r in rows]):5.1f} "
              f"{np.mean([r['experiment_seconds'] for r in rows]):7.0f} "
              f"{np.mean([r['max_weighted_uncertainty_db'] for r in rows]):7.2f} {worst:16.4f}")
    failures = 0
    for name in names if set(designs) == set(DESIGNS) else ():
        adaptive = np.mean([r["experiment_seconds"] for r in totals[(name, "adaptive")]])
        fixed = np.mean([r["experiment_seconds"] for r in totals[(name, "fixed")]])
        optimal = totals[(name, "optimal")]
        seconds = np.mean([r["experiment_seconds"] for r in optimal])
        reached = all(r["reached_threshold"] for r in optimal)
        modes = max(max(r["errors"].values()) for r in optimal) < 0.5
        if name == "harder":
            ok = reached and seconds <= adaptive / 3 and modes
            print(f"harder: optimal reached in all seeds {reached}, time ratio to adaptive "
                  f"{seconds / adaptive:.3f} (target <= 0.333), modes < 0.5 % {modes}"
                  f"{'' if ok else '  MISSED TARGET'}")
            per_seed = [(b["certified"], 3 * b["certified"], r["experiment_seconds"])
                        for b, r in zip(bounds[name], totals[(name, "adaptive")], strict=True)]
            infeasible = all(adaptive_s < triple for _, triple, adaptive_s in per_seed)
            least = float(np.mean([b["certified"] for b in bounds[name]]))
            band = float(np.mean([b["band"] for b in bounds[name]]))
            print(f"harder: certified lower bound for ANY input spectrum {least:.0f} s = "
                  f"{least / adaptive:.3f} of the adaptive time (in-band bound {band:.0f} s); "
                  f"optimal / certified bound {seconds / least:.2f}")
            print("harder: a third of the adaptive time is below the certified bound on "
                  + ("every seed: the target is infeasible for any design, to first order at "
                     "the truth" if infeasible else "not every seed: the target is not excluded"))
        else:
            heuristic = min(fixed, adaptive)
            ok = reached and seconds <= heuristic
            print(f"{name}: optimal reached in all seeds {reached}, time ratio to the faster "
                  f"heuristic {seconds / heuristic:.3f} (target <= 1){'' if ok else '  MISSED'}")
        failures += not ok
    if timer.seconds:
        print(f"design CPU time: mean {np.mean(timer.seconds):.2f} s, max "
              f"{np.max(timer.seconds):.2f} s over {len(timer.seconds)} designs (target < 2 s); "
              f"wall time on this (shared) machine: mean {np.mean(timer.wall):.2f} s, max "
              f"{np.max(timer.wall):.2f} s")
        failures += np.max(timer.seconds) >= 2.0
    return 1 if failures else 0


if __name__ == "__main__":
    first, _, last = (sys.argv[1] if len(sys.argv) > 1 else "3").rpartition("-")
    count = range(int(first or 0), int(last) + (1 if first else 0))
    chosen = [a for a in sys.argv[2:] if a in DESIGNS] or list(DESIGNS)
    studies = [a for a in sys.argv[2:] if a not in DESIGNS] or ["default", "harder"]
    sys.exit(main(count, studies, chosen))
