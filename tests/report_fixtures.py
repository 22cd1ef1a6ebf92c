"""A real run folder for the report tests, from a plant whose answer is known in closed form.

The plant is a rigid bus (inertia ``J_BUS``) carrying one flexible appendage (inertia
``J_APPENDAGE``) on a torsional spring-damper, driven by a wheel torque on the bus and read as
the bus delta angle per sample (rate x ``DT``) plus coloured noise.  It is written from its
equations of motion as a continuous state-space model and discretised exactly (zero-order hold),
so the truth frequency response and the truth modes follow from the same matrices:

- zero (appendage clamped at the hinge): ``omega_z = sqrt(k / J_a)``,
  ``zeta_z = c / (2 sqrt(k J_a))``
- pole (free-free): the eigenvalues of the continuous system matrix.

:func:`build_run_folder` runs :func:`identification.loop.run_campaign` on this plant, stores
every experiment and iteration through :class:`runs.store.RunFolder`, and writes the
``summary.json`` (with the ``signals`` :data:`SIGNALS`) and ``truth.json`` the report reads.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from identification import CampaignResult, Experiment, run_campaign
from identification.excitation import Excitation
from identification.settings import CampaignSettings
from runs.console import verdict
from runs.provenance import provenance
from runs.store import RunFolder

__all__ = [
    "DT",
    "SIGNALS",
    "AppendagePlant",
    "build_run_folder",
    "campaign_settings",
    "truth_modes",
    "truth_response",
]

DT = 0.05
J_BUS = 1.0  # [kg m^2]
J_APPENDAGE = 0.8  # [kg m^2]
F_CLAMPED = 0.8  # appendage mode clamped at the hinge [Hz]
ZETA_CLAMPED = 0.02
STIFFNESS = J_APPENDAGE * (2 * np.pi * F_CLAMPED) ** 2  # [N m / rad]
DAMPING = 2 * ZETA_CLAMPED * np.sqrt(STIFFNESS * J_APPENDAGE)  # [N m s / rad]
SIGNALS = {"input_name": "wheel torque", "input_unit": "N m",
           "output_name": "bus delta angle", "output_unit": "rad"}  # summary.json "signals"


def _continuous() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """State x = (bus angle, appendage angle, bus rate, appendage rate); output bus rate."""
    k, c = STIFFNESS, DAMPING
    a = np.array([
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-k / J_BUS, k / J_BUS, -c / J_BUS, c / J_BUS],
        [k / J_APPENDAGE, -k / J_APPENDAGE, c / J_APPENDAGE, -c / J_APPENDAGE],
    ])
    b = np.array([[0.0], [0.0], [1.0 / J_BUS], [0.0]])
    return a, b, np.array([[0.0, 0.0, 1.0, 0.0]]), np.zeros((1, 1))


def _discrete() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    ad, bd, cd, dd, _ = signal.cont2discrete(_continuous(), DT, method="zoh")
    return ad, bd, cd, dd


def truth_response(f_hz: np.ndarray) -> np.ndarray:
    """Exact response [rad per N m] from torque to delta angle (ZOH model x DT) at ``f_hz``.

    Examples
    --------
    >>> g = truth_response(np.array([0.01]))
    >>> bool(abs(abs(g[0]) - DT / ((J_BUS + J_APPENDAGE) * 2 * np.pi * 0.01)) < 1e-3 * abs(g[0]))
    True
    """
    ad, bd, cd, dd = _discrete()
    z = np.exp(2j * np.pi * np.asarray(f_hz, dtype=float) * DT)
    eye = np.eye(ad.shape[0])
    values = [(cd @ np.linalg.solve(zk * eye - ad, bd) + dd)[0, 0] for zk in z]
    return DT * np.array(values)


def truth_modes() -> list[dict[str, float]]:
    """The continuous plant's oscillatory zero and pole, as summary.json ``truth_modes``.

    Examples
    --------
    >>> [(m["kind"], round(m["frequency_hz"], 4)) for m in truth_modes()]
    [('zero', 0.8), ('pole', 1.0733)]
    """
    zero = {"kind": "zero", "frequency_hz": F_CLAMPED, "damping": ZETA_CLAMPED}
    eigenvalues = np.linalg.eigvals(_continuous()[0])
    s = eigenvalues[np.argmax(eigenvalues.imag)]
    pole = {"kind": "pole", "frequency_hz": float(abs(s) / (2 * np.pi)),
            "damping": float(-s.real / abs(s))}
    return [{**m, "frequency_sd_hz": 0.0, "damping_sd": 0.0} for m in (zero, pole)]


class AppendagePlant:
    """Experimenter: the exact discrete plant, delta angle output, plus MA(1) noise [rad].

    Examples
    --------
    >>> from identification.excitation import Excitation
    >>> e = Excitation(np.zeros(8), DT, "white", (0.2, 3.0), {"iteration": 1})
    >>> AppendagePlant(seed=0, noise=0.0).run(e).y.tolist() == [0.0] * 8
    True
    """

    def __init__(self, seed: int, noise: float = 3e-6):
        self.seed = seed
        self.noise = noise

    def run(self, excitation: Excitation) -> Experiment:
        """Apply ``excitation`` and return torque and measured delta angle."""
        ad, bd, cd, dd = _discrete()
        _, rate, _ = signal.dlsim((ad, bd, cd, dd, DT), excitation.u)
        rng = np.random.default_rng([self.seed, excitation.metadata["iteration"]])
        noise = signal.lfilter([1.0, 0.5], [1.0], rng.standard_normal(len(excitation)))
        return Experiment(excitation.u, DT * rate[:, 0] + self.noise * noise, DT,
                          name=excitation.kind)


def campaign_settings(max_iterations: int = 3, **changes: object) -> CampaignSettings:
    """Small, fast campaign settings for the report tests.

    Examples
    --------
    >>> campaign_settings().band_hz
    (0.2, 3.0)
    """
    values: dict[str, object] = dict(
        na=4, nb=4, nc=2, band_hz=(0.2, 3.0), threshold_db=-20.0, white_noise_duration=60.0,
        chirp_duration=90.0, experiment_duration=60.0, max_iterations=max_iterations,
        grid_points=120, seed=7, dt=DT, order_selection="fixed")
    return CampaignSettings(**{**values, **changes})


def _study_toml(settings: CampaignSettings, note: str) -> str:
    lines = [f"# {note}", "[identification]"]
    for name in ("na", "nb", "nc", "nk", "threshold_db", "max_iterations"):
        lines.append(f"{name} = {getattr(settings, name)!r}")
    lines.append(f"band_hz = [{settings.band_hz[0]!r}, {settings.band_hz[1]!r}]")
    lines.append(f"order_selection = {settings.order_selection!r}".replace("'", '"'))
    lines += ["", "[run]", f"seed = {settings.seed}", ""]
    return "\n".join(lines)


def _summary(result: CampaignResult) -> dict:
    modes = [vars(m) for m in result.model.modes()]
    errors = []
    for truth in truth_modes():
        same = [m for m in modes if m["kind"] == truth["kind"]]
        if not same:
            continue
        best = min(same, key=lambda m: abs(m["frequency_hz"] - truth["frequency_hz"]))
        errors.append({
            "kind": truth["kind"], "truth_hz": truth["frequency_hz"],
            "identified_hz": best["frequency_hz"],
            "error_percent": 100 * (best["frequency_hz"] / truth["frequency_hz"] - 1),
            "truth_damping": truth["damping"], "identified_damping": best["damping"],
        })
    last = result.iterations[-1]
    doc = {
        "iterations": len(result.iterations),
        "experiment_seconds": result.experiment_seconds,
        "reached_threshold": result.reached_threshold,
        "max_weighted_uncertainty_db": last.max_weighted_db,
        "threshold_db": result.settings.threshold_db,
        "band_hz": list(result.settings.band_hz),
        "stop_reason": result.stop_reason,
        "modes": modes,
        "truth_modes": truth_modes(),
        "mode_errors": errors,
        "wall_seconds": 1.25,  # a fixed figure so that reports of the same folder compare equal
        "signals": SIGNALS,
        "fit_percent": result.model.fit_percent,
    }
    doc["verdict"] = verdict(doc)
    doc["provenance"] = {**provenance(["satid", "run"]), "created_utc": "2026-01-01T00:00:00Z"}
    return doc


def build_run_folder(path: Path, note: str = "report test study",
                     max_iterations: int = 3, **changes: object) -> RunFolder:
    """Run the campaign on :class:`AppendagePlant` and leave a complete run folder at ``path``.

    ``note`` goes into a comment of ``study.toml`` (so a test can plant hostile text there);
    ``changes`` override campaign settings (e.g. ``design="optimal"``).
    """
    settings = campaign_settings(max_iterations, **changes)
    folder = RunFolder(path)
    folder.claim(_study_toml(settings, note))
    result = run_campaign(AppendagePlant(seed=11), settings,
                          on_experiment=folder.save_experiment,
                          on_iteration=folder.save_iteration)
    folder.write_json("summary.json", _summary(result))
    f_hz = np.geomspace(0.02, 0.5 / DT, 400)
    g = truth_response(f_hz)
    folder.write_json("truth.json", {
        "f_hz": f_hz, "re": g.real, "im": g.imag,
        "description": "exact ZOH model of the bus + appendage plant, delta angle per torque",
    })
    return folder
