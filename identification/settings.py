"""Settings of an automated identification campaign, validated on creation."""

from __future__ import annotations

import math
from dataclasses import dataclass

from identification.armax import MIN_SAMPLES_PER_PARAMETER
from identification.excitation import MIN_PERIODS, ActuatorLimits, SpeedLimits
from identification.sizes import sample_count, size_problem

AUTO_MAX_ORDER = 20
"""The largest order ``max_order = 0`` lets the structure search try."""

_PARAMETERS_PER_ORDER = {"armax": 3, "arx": 2, "bj": 4, "oe": 2}
"""Parameters of each structure with all its orders ``n``, per unit of ``n``."""

__all__ = ["AUTO_MAX_ORDER", "CampaignSettings", "SettingError"]


class SettingError(ValueError):
    """A campaign setting is out of range; ``field`` names it, ``problem`` says what is allowed.

    Examples
    --------
    >>> str(SettingError("threshold_db", "must be < 0, got 3"))
    'threshold_db must be < 0, got 3'
    """

    def __init__(self, field: str, problem: str):
        self.field = field
        self.problem = problem
        super().__init__(f"{field} {problem}")


@dataclass(frozen=True)
class CampaignSettings:
    """What an automated campaign identifies, how hard it excites, and when it stops.

    Parameters
    ----------
    na, nb, nc, nk : int
        Orders (``nb`` counts B coefficients, ``nk`` is the input delay in samples).
    structure : {"armax", "bj", "oe", "arx", "auto"}
        Model structure (:mod:`identification.structures`); ``"auto"`` (with
        ``order_selection = "auto"``) chooses among ``structures``.
    structures : tuple of str
        The structures ``structure = "auto"`` chooses among (``"armax"``, ``"bj"``,
        ``"oe"``, ``"arx"``; ``"oe"``, which has no noise model, is left out with
        ``noise_integrator``).
    nd, nf : int
        Orders of D (BJ) and F (BJ, OE; >= 1).
    noise_integrator : bool
        A fixed integrator ``1 / (1 - q^-1)`` in the noise model (ARMAX, ARX, BJ; OE has no
        noise model): for outputs that integrate their noise, like the testbed's angle.
    order_selection : {"auto", "fixed"}
        ``"auto"`` (default) chooses the orders (and with ``structure = "auto"`` the
        structure) at every refit: with ``criterion = "bic"`` by the structure search of
        :func:`identification.search.search_structure` (the smallest BIC among validated
        candidates near the previous iteration's order, growing when no candidate passes the
        checks, up to ``max_order``); with ``"validation"`` over the grid of
        :func:`identification.order.select_model`.  ``"fixed"`` keeps ``na``, ``nb``, ``nc``
        (``nd``, ``nf``): the paper's ARMAX(8, 8, 8).
    criterion : {"bic", "validation"}
        What ``order_selection = "auto"`` minimises: BIC on all data, or the one-step error
        on held-out data (the last third of each experiment, one-standard-error rule).
    max_order : int
        Largest common order ``n`` the structure search tries (``order_selection =
        "auto"``); the starting order is ``max(na, nb, nc)`` (at most the largest order).
        ``0`` (default): as high as the first experiment supports (``10`` prediction errors
        per parameter), at most ``AUTO_MAX_ORDER`` (20); a value given must be supported by
        the first experiment.
    rescue : bool
        With the BIC search: when no candidate of the searched structures validates, try
        Box-Jenkins around the best failed order (:data:`identification.search.RESCUE`),
        so a ``structure = "armax"`` study can end with a BJ model; ``False`` keeps the
        search to the study's structures.
    band_hz : (float, float)
        Band of interest [Hz]; the stop test looks at this band only.
    threshold_db : float
        Stop when the weighted relative uncertainty 20 log10(sigma_G/|G|) plus the band
        weighting is at or below this everywhere in the band [dB].
    stop : {"threshold", "certified"}
        ``"threshold"``: stop at ``threshold_db``; ``"certified"``: stop as soon as the
        controller synthesised from the current model is certified (needs a certifier, see
        :func:`identification.run_campaign`), and aim the dwell chirps where the robust
        stability index ``|T| k sigma_G / |G|`` is above 1.
    max_iterations : int
        Iteration limit (one experiment per iteration).  Twelve: on population A of
        ``benchmarks/generalization.py`` every campaign still short of the threshold at
        iteration 8 (7 of 60) had every mode right and was at most 2.1 dB above it, falling
        some 1.5 dB per iteration (an experiment is at most ``max_experiment_duration``
        long); with 12, draws 02, 31 and 37 reach at iterations 11, 11 and 9.  The default
        spacecraft stops at iteration 2.
    confirm_modes : bool
        Stop only on a model *confirmed* by its newest experiment: every heuristic designed
        experiment (not an optimal design's) also dwells over its designing model's
        physical in-band modes (each +- 10 %,
        :func:`identification.campaign_design.confirmation_bands`), and a valid model below
        the target stops when each of its own modes lies in those bands
        (:func:`identification.campaign_design.confirms`); else the next experiment is a
        confirmation dwell over its modes.  A white noise and a log chirp put little energy
        near a lightly damped mode; a model that merges two close wing modes into one passes
        every check on them and fails on the dwell.
    white_noise_duration, chirp_duration, experiment_duration : float
        Durations [s] of experiment 1 (white noise), 2 (log chirp) and each later dwell chirp.
    torque_limit : float
        Wheel torque limit [N m].
    momentum_capacity : float
        Wheel momentum capacity [N m s].
    momentum_margin : float
        Fraction of the capacity the excitation may use, in (0, 1].
    bias_momentum : float
        The torque-commanded wheel's momentum at rest (its bias speed) [N m s]: the excitation
        keeps the wheel away from zero speed (:class:`~identification.excitation.ActuatorLimits`).
    rolloff_decades : float
        Width of the band weighting's roll-off outside the band [decades].
    max_bands : int
        How many uncertain bands one dwell experiment may cover (the worst first).
    adaptive_duration : bool
        Size each dwell experiment from the uncertainty still to remove
        (:func:`identification.campaign_design.dwell_duration`), between ``experiment_duration`` and
        ``max_experiment_duration``, instead of always ``experiment_duration`` (the default:
        a fixed length gains some 0.5-1 dB per iteration, so a spacecraft a few dB above the
        threshold ran out of iterations).
    max_experiment_duration : float
        Longest adaptive dwell or designed experiment [s], >= ``experiment_duration``.
    design : {"heuristic", "optimal"}
        How experiments 3, 4, ... are chosen: ``"heuristic"`` (the paper's method) dwells on
        the most uncertain bands; ``"optimal"`` designs the shortest stepped dwell predicted to
        bring the weighted uncertainty below the threshold everywhere in the band
        (:func:`identification.input_design.design_experiment`), at most
        ``max_experiment_duration`` long.
    grid_points : int
        Points of the log-spaced frequency grid on which uncertainty is evaluated.
    reduce : bool
        Reduce the final plant model by balanced truncation, keeping the modes in band.
    input : {"torque", "speed"}
        What the input is: a wheel torque command [N m] shaped by
        :class:`~identification.excitation.ActuatorLimits`, or a wheel speed command [rad/s]
        (a speed-looped wheel, as on the testbed) shaped by
        :class:`~identification.excitation.SpeedLimits`.
    wheel_inertia : float
        Rotor spin inertia [kg m^2]; needed (> 0) for ``input="speed"``, where the speed limit
        is ``momentum_capacity / wheel_inertia``.
    seed : int
        Seed of the excitation's random numbers.
    dt : float
        Sample (control) period of every experiment [s]; the band must end below its Nyquist
        frequency.

    Examples
    --------
    >>> s = CampaignSettings(threshold_db=-25.0)
    >>> s.threshold_db, s.na, s.order_selection, s.largest_order()
    (-25.0, 8, 'auto', 20)
    >>> CampaignSettings(band_hz=(1.0, 0.5))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    identification.settings.SettingError: band_hz must be (low, high) with 0 < low < high, ...
    """

    na: int = 8
    nb: int = 8
    nc: int = 8
    nk: int = 1
    structure: str = "armax"
    nd: int = 8
    nf: int = 8
    noise_integrator: bool = False
    order_selection: str = "auto"
    criterion: str = "bic"
    max_order: int = 0
    structures: tuple[str, ...] = ("armax", "bj", "oe")
    rescue: bool = True
    band_hz: tuple[float, float] = (0.05, 5.0)
    threshold_db: float = -20.0
    stop: str = "threshold"
    max_iterations: int = 12
    confirm_modes: bool = True
    white_noise_duration: float = 120.0
    chirp_duration: float = 240.0
    experiment_duration: float = 120.0
    torque_limit: float = 0.007
    momentum_capacity: float = 0.05
    momentum_margin: float = 0.5
    bias_momentum: float = 0.0
    rolloff_decades: float = 0.5
    max_bands: int = 2
    adaptive_duration: bool = True
    max_experiment_duration: float = 600.0
    design: str = "heuristic"
    grid_points: int = 400
    reduce: bool = False
    seed: int = 0
    input: str = "torque"
    wheel_inertia: float = 0.0
    dt: float = 0.05

    def __post_init__(self) -> None:
        for name, low in (("na", 0), ("nb", 1), ("nc", 0), ("nk", 0), ("nd", 0), ("nf", 1),
                          ("max_iterations", 1),
                          ("max_order", 0), ("max_bands", 1), ("grid_points", 16), ("seed", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < low:
                raise SettingError(name, f"must be a whole number >= {low}, got {value!r}")
        for name in ("confirm_modes", "rescue"):
            if not isinstance(getattr(self, name), bool):
                raise SettingError(name, f"must be true or false, got {getattr(self, name)!r}")
        if self.stop not in ("threshold", "certified"):
            raise SettingError("stop", f"must be 'threshold' or 'certified', got {self.stop!r}")
        if self.order_selection not in ("fixed", "auto"):
            raise SettingError("order_selection",
                               f"must be 'fixed' or 'auto', got {self.order_selection!r}")
        self._check_structure()
        try:
            band = tuple(self.band_hz)
        except TypeError:
            raise SettingError("band_hz",
                               f"must be (low, high) in Hz, got {self.band_hz!r}") from None
        if len(band) != 2 or not all(_finite(b) for b in band) or not 0 < band[0] < band[1]:
            raise SettingError("band_hz", f"must be (low, high) with 0 < low < high, got {band}")
        object.__setattr__(self, "band_hz", (float(band[0]), float(band[1])))
        for name in ("white_noise_duration", "chirp_duration", "experiment_duration",
                     "torque_limit", "momentum_capacity", "rolloff_decades", "dt"):
            value = getattr(self, name)
            if not _finite(value) or value <= 0:
                raise SettingError(name, f"must be a finite number > 0, got {value!r}")
        if not _finite(self.threshold_db) or self.threshold_db >= 0:
            raise SettingError("threshold_db", f"must be a finite number < 0, got "
                               f"{self.threshold_db!r}")
        if self.band_hz[1] >= 0.5 / self.dt:
            raise SettingError("band_hz", f"must end below the Nyquist frequency "
                               f"{0.5 / self.dt:g} Hz of dt = {self.dt:g} s, got {band}")
        for name in ("white_noise_duration", "chirp_duration"):
            shortest = MIN_PERIODS / self.band_hz[0]
            if getattr(self, name) < shortest:
                raise SettingError(name, f"must be >= {MIN_PERIODS:g} periods of the band's "
                                   f"lower edge {self.band_hz[0]:g} Hz ({shortest:g} s), got "
                                   f"{getattr(self, name)!r}")
        if not (_finite(self.max_experiment_duration)
                and self.max_experiment_duration >= self.experiment_duration):
            raise SettingError("max_experiment_duration", "must be >= experiment_duration "
                               f"{self.experiment_duration:g} s, got "
                               f"{self.max_experiment_duration!r}")
        if self.design not in ("heuristic", "optimal"):
            raise SettingError("design", f"must be 'heuristic' or 'optimal', got {self.design!r}")
        if self.input not in ("torque", "speed"):
            raise SettingError("input", f"must be 'torque' or 'speed', got {self.input!r}")
        if self.input == "speed" and not (_finite(self.wheel_inertia) and self.wheel_inertia > 0):
            raise SettingError("wheel_inertia", "must be a finite number > 0 for input 'speed', "
                               f"got {self.wheel_inertia!r}")
        if not _finite(self.momentum_margin) or not 0 < self.momentum_margin <= 1:
            raise SettingError("momentum_margin",
                               f"must be in (0, 1], got {self.momentum_margin!r}")
        if self.input == "torque" and self.bias_momentum:
            try:
                self.limits()
            except ValueError as err:
                raise SettingError("bias_momentum", str(err)) from None
        self._check_sizes()

    def _supported_order(self) -> int:
        """The largest common order the first experiment supports for every structure."""
        per_order = max(_PARAMETERS_PER_ORDER[s] for s in self.search_structures())
        samples = sample_count(self.white_noise_duration, self.dt)
        return max((samples - self.nk) // (MIN_SAMPLES_PER_PARAMETER * per_order + 1), 0)

    def largest_order(self) -> int:
        """The largest order the structure search tries (``max_order``, or for 0 the
        supported order up to ``AUTO_MAX_ORDER``, at least 1).

        Examples
        --------
        >>> CampaignSettings().largest_order(), CampaignSettings(max_order=12).largest_order()
        (20, 12)
        >>> CampaignSettings(white_noise_duration=60.0, dt=0.1, band_hz=(0.05, 4.0)).largest_order()
        19
        """
        if self.max_order:
            return self.max_order
        return max(min(AUTO_MAX_ORDER, self._supported_order()), 1)

    def _check_max_order(self) -> None:
        """Refuse a ``max_order`` the first experiment cannot support (auto orders only)."""
        if self.order_selection != "auto" or not self.max_order:
            return
        largest = self._supported_order()
        if self.max_order > largest:
            raise SettingError("max_order", f"must be at most {largest} for "
                               f"{', '.join(self.search_structures())}: the first experiment "
                               f"({sample_count(self.white_noise_duration, self.dt)} samples) "
                               f"gives {MIN_SAMPLES_PER_PARAMETER} prediction errors per "
                               f"parameter only up to that order (0: as high as supported), "
                               f"got {self.max_order}")

    def _check_sizes(self) -> None:
        """Refuse durations, orders and grids whose arrays would not fit in memory."""
        self._check_max_order()
        parameters = self.na + self.nb + self.nc
        largest = max(("na", "nb", "nc"), key=lambda name: getattr(self, name))
        # the parameter covariance and normal equations: parameters^2 doubles
        problem = size_problem(getattr(self, largest), parameters, 8 * (parameters + 8),
                               "model parameters")
        if problem:
            raise SettingError(largest, problem)
        # a regression row per sample (parameters + a few signals), 8 bytes each
        row = 8 * (parameters + 8)
        durations = ("white_noise_duration", "chirp_duration", "experiment_duration",
                     "max_experiment_duration")
        for name in durations:
            value = getattr(self, name)
            problem = size_problem(value, sample_count(value, self.dt), row,
                                   f"samples at dt = {self.dt:g} s")
            if problem:
                raise SettingError(name, problem)
        # frequency responses, their gradients and uncertainty curves: complex per parameter
        problem = size_problem(self.grid_points, self.grid_points, 64 * (parameters + 8),
                               "frequency points")
        if problem:
            raise SettingError("grid_points", problem)

    def orders(self) -> tuple[int, int, int, int]:
        """Return (na, nb, nc, nk)."""
        return self.na, self.nb, self.nc, self.nk

    def all_orders(self) -> dict[str, int]:
        """Every order by name: na, nb, nc, nd, nf, nk (each structure takes its own).

        Examples
        --------
        >>> CampaignSettings(structure="oe", nf=2).all_orders()["nf"]
        2
        """
        return {name: getattr(self, name) for name in ("na", "nb", "nc", "nd", "nf", "nk")}

    def _check_structure(self) -> None:
        allowed = ("armax", "bj", "oe", "arx", "auto")
        if self.structure not in allowed:
            raise SettingError("structure", f"must be one of {', '.join(allowed)}, got "
                               f"{self.structure!r}")
        if self.structure == "auto" and self.order_selection != "auto":
            raise SettingError("structure", "'auto' chooses among structures and needs "
                               "order_selection = 'auto'")
        if not isinstance(self.noise_integrator, bool):
            raise SettingError("noise_integrator",
                               f"must be true or false, got {self.noise_integrator!r}")
        if self.noise_integrator and self.structure == "oe":
            raise SettingError("noise_integrator", "is not allowed with structure 'oe', which "
                               "has no noise model (use 'bj' or 'armax')")
        self._check_structures()
        if self.criterion not in ("bic", "validation"):
            raise SettingError("criterion",
                               f"must be 'bic' or 'validation', got {self.criterion!r}")

    def _check_structures(self) -> None:
        try:
            names = tuple(self.structures)
        except TypeError:
            raise SettingError("structures", f"must be a list of structure names, got "
                               f"{self.structures!r}") from None
        allowed = ("armax", "bj", "oe", "arx")
        if not names or len(set(names)) != len(names) or any(n not in allowed for n in names):
            raise SettingError("structures", f"must be a non-empty list of distinct names "
                               f"among {', '.join(allowed)}, got {list(names)!r}")
        if self.noise_integrator and names == ("oe",) and self.structure == "auto":
            raise SettingError("structures", "must hold a structure with a noise model for "
                               "noise_integrator (OE has none), got ['oe']")
        object.__setattr__(self, "structures", names)

    def search_structures(self) -> tuple[str, ...]:
        """The structures the structure search tries: ``structures`` for ``structure =
        "auto"``, else the one ``structure``.

        Examples
        --------
        >>> CampaignSettings(structure="auto").search_structures()
        ('armax', 'bj', 'oe')
        >>> CampaignSettings().search_structures()
        ('armax',)
        """
        return self.structures if self.structure == "auto" else (self.structure,)

    def start_order(self) -> int:
        """The order the structure search starts from: ``max(na, nb, nc)``, at most
        ``max_order``.

        Examples
        --------
        >>> CampaignSettings().start_order(), CampaignSettings(max_order=6).start_order()
        (8, 6)
        """
        return min(max(self.na, self.nb, self.nc), self.largest_order())

    def limits(self) -> ActuatorLimits | SpeedLimits:
        """The actuator limits every excitation of the campaign is shaped by.

        Examples
        --------
        >>> CampaignSettings().limits().momentum_limit
        0.025
        >>> CampaignSettings(input="speed", wheel_inertia=7.96e-5).limits().speed_limit
        628.140703517588
        """
        if self.input == "speed":
            return SpeedLimits(self.torque_limit, self.momentum_capacity / self.wheel_inertia,
                               self.wheel_inertia, margin=self.momentum_margin)
        return ActuatorLimits(self.torque_limit, self.momentum_capacity,
                              margin=self.momentum_margin, bias_momentum=self.bias_momentum)


def _finite(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
