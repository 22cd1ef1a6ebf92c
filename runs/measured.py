"""Identify a model from one measured data file into a run folder: what ``satid identify`` does.

Identifies a model (ARMAX by default; ``--structure bj | oe | arx``, ``--noise-integrator``)
from one measured data file (any CSV :func:`identification.read_csv`
reads: ``u`` and ``y`` columns, a ``# dt`` header line or a time column, else ``--dt``) and
writes a run folder like a campaign's, with one iteration: ``study.toml`` (the options, as
an ``[identification]`` and a ``[data]`` table), ``experiments/01.npz``, ``iterations/01.json``,
``model.json``, ``summary.json`` and, unless ``--no-report``, the report (Bode with
uncertainty band, ETFE, residual tests).  The data's input is stored with the kind ``"measured"``.

Examples
--------
>>> import tempfile, pathlib
>>> import numpy as np
>>> from identification import Experiment, write_csv
>>> folder = pathlib.Path(tempfile.mkdtemp())
>>> rng = np.random.default_rng(0)
>>> u = rng.standard_normal(400)
>>> y = np.convolve(u, [0.0, 0.5, 0.25])[:400] + 0.01 * rng.standard_normal(400)
>>> write_csv(Experiment(u, y, dt=0.1), folder / "d.csv")
>>> record, summary = identify_file(folder / "d.csv", folder / "run", orders=(0, 3, 0, 0),
...                                 report=False)
>>> np.round(record.model.b, 2).tolist(), summary["iterations"]
([0.0, 0.5, 0.25], 1)
"""

from __future__ import annotations

import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from identification import (
    CampaignResult,
    CampaignSettings,
    Experiment,
    IterationRecord,
    SettingError,
    read_csv,
)
from identification.campaign_fit import evaluate_iteration
from identification.etfe import etfe
from identification.excitation import MIN_PERIODS
from identification.search import StructureChoice
from identification.structures import ORDER_NAMES, STRUCTURES
from runs.campaign import finish_summary, summarise, timing
from runs.commands.identify import DEFAULT_ORDERS, DETRENDS
from runs.console import verdict
from runs.provenance import provenance
from runs.report.figures import COHERENCE_MIN
from runs.store import RunFolder, exclusive
from tomlconfig import dumps_toml

__all__ = ["MeasuredInput", "bic_table", "default_band", "identify_file", "parse_orders",
           "search_rows"]


@dataclass(frozen=True)
class MeasuredInput:
    """Stands in for the designed excitation of a campaign iteration: the measured input.

    Examples
    --------
    >>> MeasuredInput((0.1, 2.0), 51.2).kind
    'measured'
    """

    band_hz: tuple[float, float]
    duration: float
    metadata: dict[str, Any] = field(default_factory=dict)
    kind: str = "measured"


def parse_orders(values: list[str], structure: str = "armax") -> dict[str, int] | None:
    """``["auto"]`` -> None (the gated structure search chooses), else the structure's orders
    in MATLAB's order.

    ARMAX ``NA NB NC NK``, ARX ``NA NB NK``, OE ``NB NF NK``, BJ ``NB NC ND NF NK``.

    Examples
    --------
    >>> parse_orders(["8", "8", "8", "1"]), parse_orders(["auto"])
    ({'na': 8, 'nb': 8, 'nc': 8, 'nk': 1}, None)
    >>> parse_orders(["2", "2", "1"], "oe")
    {'nb': 2, 'nf': 2, 'nk': 1}
    >>> parse_orders(["8", "8"])
    Traceback (most recent call last):
    ...
    ValueError: --orders must be 'auto' or 4 whole numbers NA NB NC NK for armax, got ['8', '8']
    """
    if values == ["auto"]:
        return None
    names = ORDER_NAMES[structure]
    problem = (f"--orders must be 'auto' or {len(names)} whole numbers "
               f"{' '.join(n.upper() for n in names)} for {structure}, got {values}")
    if len(values) != len(names):
        raise ValueError(problem)
    try:
        orders = {name: int(v) for name, v in zip(names, values, strict=True)}
    except ValueError:
        raise ValueError(problem) from None
    if any(v < (1 if k in ("nb", "nf") else 0) for k, v in orders.items()):
        raise ValueError(f"--orders needs NB, NF >= 1 and the others >= 0, got {values}")
    return orders


def default_band(experiment: Experiment) -> tuple[float, float]:
    """The band the record can tell about: where its input has power and the output follows.

    From an ETFE of the record (Hann segments of at most a quarter of it): the span of the
    frequencies where the input spectrum is within 20 dB of its peak and the coherence is at
    least :data:`runs.report.figures.COHERENCE_MIN`, kept within ten periods of the record and
    0.8 x Nyquist.  When no frequency qualifies, that outer span itself.

    Examples
    --------
    White noise low-passed at 1 Hz (sixth order, 20 dB down at 1.47 Hz) at dt = 0.05 s: the
    band stops there, not at 8 Hz (0.8 Nyquist) where the input has no power.

    >>> from scipy import signal
    >>> rng = np.random.default_rng(0)
    >>> u = signal.lfilter(*signal.butter(6, 1.0, fs=20.0), rng.standard_normal(8000))
    >>> y = signal.lfilter([0.0, 0.1], [1.0, -0.9], u) + 1e-4 * rng.standard_normal(8000)
    >>> low, high = default_band(Experiment(u, y, dt=0.05))
    >>> bool(low < 0.05), bool(1.3 < high < 1.6)
    (True, True)
    """
    low, high = 10.0 / experiment.duration, 0.8 * 0.5 / experiment.dt
    segment = 2 ** int(np.floor(np.log2(max(len(experiment) / 4, 16))))
    result = etfe(experiment, nperseg=segment)
    excited = result.input_spectrum >= 1e-2 * np.max(result.input_spectrum)
    usable = excited & (np.nan_to_num(result.coherence) >= COHERENCE_MIN)
    usable &= (result.f_hz >= low) & (result.f_hz <= high)
    if not usable.any():
        return low, high
    return max(low, float(result.f_hz[usable][0])), min(high, float(result.f_hz[usable][-1]))


def _settings(band_hz: tuple[float, float] | None, experiment: Experiment,
              orders: dict[str, int] | None, threshold_db: float, structure: str = "armax",
              noise_integrator: bool = False) -> CampaignSettings:
    band = default_band(experiment) if band_hz is None else tuple(band_hz)
    if not (len(band) == 2 and all(math.isfinite(b) for b in band) and 0 < band[0] < band[1]):
        if band_hz is None:  # no --band given: the record's fault
            raise ValueError(f"the record ({len(experiment)} samples, {experiment.duration:g} s) "
                             f"is too short for a default band (got {list(band)} Hz); give a "
                             "longer record or --band")
        raise ValueError(f"--band must be LO HI in Hz with 0 < LO < HI, got {list(band)}")
    nyquist = 0.5 / experiment.dt
    if band[1] >= nyquist:
        raise ValueError(f"--band must end below the Nyquist frequency {nyquist:g} Hz, "
                         f"got {list(band)}")
    chosen = {**DEFAULT_ORDERS, **(orders or {})}
    try:
        # No experiment is designed here: durations only need to satisfy the settings' checks.
        record = max(experiment.duration, MIN_PERIODS / band[0])
        return CampaignSettings(**chosen, structure=structure,
                                noise_integrator=noise_integrator, band_hz=band,
                                threshold_db=threshold_db, max_iterations=1,
                                order_selection="fixed" if orders else "auto",
                                dt=experiment.dt, white_noise_duration=record,
                                chirp_duration=record)
    except SettingError as err:
        if err.field == "band_hz" and band_hz is None:  # no --band given: the record's fault
            raise ValueError(f"the record ({len(experiment)} samples, {experiment.duration:g} s "
                             f"at dt = {experiment.dt:g} s) is too short for its default band "
                             f"{list(band)} Hz ({err.problem}); give a longer record or "
                             "--band") from None
        flag = {"band_hz": "--band", "threshold_db": "--threshold-db",
                "noise_integrator": "--noise-integrator"}.get(err.field, err.field)
        raise ValueError(f"{flag} {err.problem}") from None


def identify_file(
    data: str | Path,
    out: str | Path,
    *,
    dt: float | None = None,
    orders: tuple[int, int, int, int] | dict[str, int] | None = (8, 8, 8, 1),
    band_hz: tuple[float, float] | None = None,
    threshold_db: float = -20.0,
    detrend: str = "constant",
    report: bool = True,
    unit_names: tuple[str, str] | None = None,
    structure: str = "armax",
    noise_integrator: bool = False,
    fresh: bool = False,
) -> tuple[IterationRecord, dict[str, Any]]:
    """Identify a model from a data file into the run folder ``out``.

    Parameters
    ----------
    data : str or Path
        CSV file for :func:`identification.read_csv`.
    out : str or Path
        Run folder to write.
    dt : float, optional
        Sample period [s], required when the file gives none.
    orders : (na, nb, nc, nk), dict or None
        ARMAX orders, the structure's orders by name (:func:`parse_orders`), or None to
        let the campaign's gated structure search choose them (``nk = 1``): the smallest BIC
        among the candidates that pass the whiteness (advisory for an open-loop OE or BJ
        fit), independence and ETFE checks
        (:func:`identification.search.search_structure`).
    band_hz : (float, float), optional
        Band of interest [Hz]; default where the input has power and the coherence is high
        (:func:`default_band`).
    threshold_db : float
        Uncertainty threshold the report draws [dB], < 0.
    detrend : {"none", "constant", "linear"}
        Offset removal from u and y before fitting.
    report : bool
        Write figures and ``report.html``.
    structure : {"armax", "bj", "oe", "arx"}
        Model structure.
    noise_integrator : bool
        A fixed integrator in the noise model (not for OE).
    unit_names : (str, str), optional
        Units of u and y for the report's labels (``--units``); default the CSV's own
        ``# units`` line, else none.
    fresh : bool
        Replace a folder that holds another identification (``--fresh``): the new one is
        built beside it, after the data and options are validated, and renamed into place;
        without it such a folder is refused, naming the first option that differs.

    Returns
    -------
    (IterationRecord, dict)
        The one iteration and the summary written to ``summary.json``.

    Examples
    --------
    A first-order system ``y[k] = 0.9 y[k-1] + u[k-1]``, fitted as ARMAX 1/1/0/1, has its
    pole back; the run folder holds the one iteration:

    >>> import tempfile
    >>> import numpy as np
    >>> from identification import write_csv
    >>> folder = Path(tempfile.mkdtemp())
    >>> rng = np.random.default_rng(1)
    >>> u = rng.standard_normal(500)
    >>> y = np.zeros(500)
    >>> for k in range(1, 500):
    ...     y[k] = 0.9 * y[k - 1] + u[k - 1]
    >>> write_csv(Experiment(u, y + 0.01 * rng.standard_normal(500), dt=0.05), folder / "d.csv")
    >>> record, summary = identify_file(folder / "d.csv", folder / "run", orders=(1, 1, 0, 1),
    ...                                 report=False)
    >>> np.round(record.model.a, 2).tolist(), summary["orders"]
    ([1.0, -0.9], {'na': 1, 'nb': 1, 'nc': 0, 'nk': 1})
    >>> sorted(p.name for p in (folder / "run").iterdir())
    ['.satid.lock', 'experiments', 'iterations', 'model.json', 'study.toml', 'summary.json']
    """
    started = time.perf_counter()
    if detrend not in DETRENDS:
        raise ValueError(f"--detrend must be one of {DETRENDS}, got {detrend!r}")
    if not (isinstance(threshold_db, int | float) and math.isfinite(threshold_db)):
        raise ValueError(f"--threshold-db must be a finite number < 0, got {threshold_db!r}")
    if not Path(data).is_file():
        raise ValueError(f"data file {data} does not exist (or is not a file)")
    experiment = read_csv(data, dt=dt, dt_name="--dt")
    if len(experiment) < MIN_SAMPLES:
        raise ValueError(f"{data}: the record has {len(experiment)} samples; identification "
                         f"needs at least {MIN_SAMPLES}")
    _check_scale(Path(data), experiment)
    if detrend != "none":
        experiment = experiment.detrend(detrend)
    if structure not in STRUCTURES:
        raise ValueError(f"--structure must be one of {', '.join(STRUCTURES)}, got {structure!r}")
    if isinstance(orders, tuple):
        orders = dict(zip(("na", "nb", "nc", "nk"), orders, strict=True))
    settings = _settings(band_hz, experiment, orders, threshold_db, structure, noise_integrator)
    study_text = _study_text(Path(data), experiment.dt, settings, detrend)
    target = Path(out)
    if not fresh:
        return _identify_into(target, study_text, Path(data), experiment, settings, report,
                              unit_names, started)
    with exclusive(target):  # held while the new folder is built beside it and swapped in
        staging = target.with_name(f".{target.name}.fresh")
        shutil.rmtree(staging, ignore_errors=True)
        found = _identify_into(staging, study_text, Path(data), experiment, settings, report,
                               unit_names, started)
        old = target.with_name(f".{target.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        target.rename(old)
        staging.rename(target)
        shutil.rmtree(old, ignore_errors=True)
    return found


def _identify_into(out: Path, study_text: str, data: Path, experiment: Experiment,
                   settings: CampaignSettings, report: bool,
                   unit_names: tuple[str, str] | None, started: float
                   ) -> tuple[IterationRecord, dict[str, Any]]:
    """Fit the validated record and write the run folder ``out`` (see :func:`identify_file`)."""
    folder = RunFolder(out)
    excitation = MeasuredInput(settings.band_hz, experiment.duration, {"source": str(data)})
    with exclusive(folder.path):
        folder.claim(study_text, hint=", pass --fresh to replace it")
        # with order_selection = "auto" the campaign's gated structure search chooses
        record = evaluate_iteration(1, excitation, [experiment], settings)
        folder.save_experiment(1, excitation, experiment)
        folder.save_iteration(record)
        folder.save_model(record.model)
        result = CampaignResult(settings=settings, iterations=(record,),
                                # as a campaign's stop: only a model the gate did not fail
                                # (one record: no fresh data to judge)
                                reached_threshold=(record.max_weighted_db <= settings.threshold_db
                                                   and not record.warnings
                                                   and (record.validation is None
                                                        or record.validation.passed)),
                                stop_reason="measured data", transitions=())
        summary = summarise(result, None, wall_seconds=time.perf_counter() - started)
        units = experiment.metadata.get("units", {})
        given = units if unit_names is None else dict(zip("uy", unit_names, strict=True))
        summary["signals"] = {"input_name": "u", "input_unit": given.get("u", ""),
                              "output_name": "y", "output_unit": given.get("y", "")}
        if record.structure is not None:
            summary["order_selection"] = search_rows(record.structure)
            summary["order_selection_reason"] = record.structure.reason
        summary.update(timing(summary["wall_seconds"], None, resumed=False))
        summary["verdict"] = verdict(summary, threshold=False)
        summary["provenance"] = provenance()
        finish_summary(folder, summary, report)
    return record, summary


MIN_SAMPLES = 32  # the spectral estimate and a first-order fit need this many samples
_SMALLEST_SPREAD = 1e-150  # below, squared deviations underflow to 0 in the fit
_LARGEST_VALUE = 1e150  # above, squares overflow


def _check_scale(path: Path, experiment: Experiment) -> None:
    """Refuse a record the fit cannot square: a constant column, or values near 1e-300 or 1e300.

    Examples
    --------
    >>> _check_scale(Path("d.csv"), Experiment([0.0, 1.0, 0.0], [1e-300, 0.0, 2e-300], 0.1))
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: d.csv: column y varies by only 2e-300, too little to identify (it must vary ...
    """
    for name, values in (("u", experiment.u), ("y", experiment.y)):
        spread = float(np.max(values) - np.min(values))
        largest = float(np.max(np.abs(values)))
        if not spread > _SMALLEST_SPREAD or not largest < _LARGEST_VALUE:
            what = (f"holds values up to {largest:.3g}" if not largest < _LARGEST_VALUE
                    else f"varies by only {spread:.3g}, too little to identify")
            raise ValueError(f"{path}: column {name} {what} (it must vary by more than "
                             f"{_SMALLEST_SPREAD:g} and stay below {_LARGEST_VALUE:g} in "
                             "magnitude: rescale it)")


def search_rows(choice: StructureChoice) -> list[dict[str, Any]]:
    """The candidates of a structure search as ``summary.json`` rows (BIC, checks, chosen).

    Examples
    --------
    >>> from scipy import signal
    >>> from identification.search import search_structure
    >>> rng = np.random.default_rng(0)
    >>> u = rng.standard_normal(2000)
    >>> y = signal.lfilter([0.0, 0.5], [1.0, -0.9], u) + 0.05 * rng.standard_normal(2000)
    >>> rows = search_rows(search_structure([Experiment(u, y, dt=0.1)], ("armax",), 2, 6,
    ...                                     (0.1, 2.0)))
    >>> [(row["orders"]["na"], row["validated"], row["chosen"]) for row in rows]
    [(2, True, False), (4, True, False), (1, True, True), (3, True, False)]
    """
    return [{"structure": c.structure, "orders": dict(c.model.orders),
             "n_parameters": int(c.model.parameters.size), "bic": float(c.bic),
             "stable": bool(c.stable), "converged": bool(c.converged),
             "validated": bool(c.validated),
             "failed": list(c.validation.failed),
             "advisory": list(c.validation.advisory_failures),
             "chosen": k == choice.chosen}
            for k, c in enumerate(choice.candidates)]


def bic_table(rows: list[dict[str, Any]], reason: str = "") -> list[str]:
    """Console lines of the structure search: every candidate's BIC and checks, the chosen
    one marked, and why it was chosen.

    Examples
    --------
    >>> print("\\n".join(bic_table([
    ...     {"structure": "arx", "orders": {"na": 1, "nb": 1, "nk": 1}, "n_parameters": 2,
    ...      "bic": -1234.5, "stable": True, "converged": True, "validated": True,
    ...      "failed": [], "chosen": True},
    ...     {"structure": "arx", "orders": {"na": 2, "nb": 2, "nk": 1}, "n_parameters": 4,
    ...      "bic": -1240.0, "stable": True, "converged": True, "validated": False,
    ...      "failed": ["whiteness"], "chosen": False},
    ...     {"structure": "bj", "orders": {"nb": 1, "nc": 1, "nd": 1, "nf": 1, "nk": 1},
    ...      "n_parameters": 4, "bic": -1230.0, "stable": True, "converged": True,
    ...      "validated": True, "failed": [], "advisory": ["whiteness"], "chosen": False}],
    ...     "arx(1): smallest BIC of 2 validated candidates")))
    structure search: smallest BIC among the candidates that pass the checks (* chosen)
      structure  orders                 params          BIC  checks
    * arx        na=1 nb=1 nk=1              2      -1234.5  pass
      arx        na=2 nb=2 nk=1              4      -1240.0  failed whiteness
      bj         nb=1 nc=1 nd=1 nf=1 nk=1      4      -1230.0  pass (whiteness failed, advisory)
    arx(1): smallest BIC of 2 validated candidates
    """
    lines = ["structure search: smallest BIC among the candidates that pass the checks "
             "(* chosen)",
             f"  {'structure':10} {'orders':22} {'params':>6} {'BIC':>12}  checks"]
    for row in rows:
        orders = " ".join(f"{k}={v}" for k, v in row["orders"].items())
        if not (row["stable"] and row["converged"]):
            checks = "unstable or not converged"
        else:
            checks = "pass" if row["validated"] else "failed " + ", ".join(row["failed"])
            if row.get("advisory"):
                checks += f" ({', '.join(row['advisory'])} failed, advisory)"
        lines.append(f"{'*' if row['chosen'] else ' '} {row['structure']:10} {orders:22} "
                     f"{row['n_parameters']:6d} {row['bic']:12.1f}  {checks}")
    return lines + ([reason] if reason else [])


def _study_text(data: Path, dt: float, settings: CampaignSettings, detrend: str) -> str:
    identification = {**settings.all_orders(), "structure": settings.structure,
                      "noise_integrator": settings.noise_integrator,
                      "order_selection": settings.order_selection,
                      "band_hz": list(settings.band_hz), "threshold_db": settings.threshold_db}
    return dumps_toml({"data": {"source": str(data), "dt": dt, "detrend": detrend},
                       "identification": identification})
